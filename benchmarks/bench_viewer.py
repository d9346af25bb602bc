"""Viewer frame rate per technique at 1280x720, as the window title shows it (uncapped, no vsync).

Each technique gets its own `bumptool view --technique NAME` run on the default scene under a
private Xvfb (or the current DISPLAY with --use-display); the figure is the median of the
title's FPS readings (one per 0.5 s) after the first second, plus the median GPU ms per frame.

    .venv/bin/python benchmarks/bench_viewer.py [--frames 40] [--size 1280x720] [--only basic,normal] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def techniques() -> list[str]:
    from bumptool.render.registry import default_registry

    return list(default_registry().names())


def run_one(name: str | None, size: str, frames: int, env: dict, folder: Path, compare: bool = False) -> dict:
    state = folder / f"{name or 'compare'}.json"
    command = [
        sys.executable, "-m", "bumptool", "view", "--size", size, "--fps-cap", "0", "--no-vsync",
        "--exit-after", str(frames), "--dump-state", str(state),
    ]
    command += ["--compare"] if compare else ["--technique", name]
    result = subprocess.run(command, env=env, capture_output=True, text=True, timeout=900)
    if result.returncode != 0:
        raise SystemExit(f"{name}: viewer failed: {result.stderr.strip()[-2000:]}")
    return json.loads(state.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40, help="frames per technique")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--use-display", action="store_true", help="use $DISPLAY instead of a private Xvfb")
    parser.add_argument("--only", help="comma-separated techniques")
    args = parser.parse_args()

    from bumptool.viewer.xvfb import start_xvfb, stop_xvfb

    names = args.only.split(",") if args.only else techniques()
    env = dict(os.environ)
    process = None
    if not args.use_display:
        process, env["DISPLAY"] = start_xvfb()
    rows = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for name in names:
                state = run_one(name, args.size, args.frames, env, Path(tmp))
                readings = state["fps_history"][2:] or state["fps_history"]
                rows.append(
                    {
                        "technique": name,
                        "fps_title_median": round(statistics.median(readings), 1) if readings else None,
                        "fps_readings": len(readings),
                        "gpu_ms_median": state.get("gpu_ms_median"),
                        "cpu_ms_median": state.get("cpu_ms_median"),
                        "primitives": state.get("primitives"),
                        "gl_renderer": state["gl_renderer"],
                        "size": args.size,
                    }
                )
    finally:
        if process is not None:
            stop_xvfb(process)
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"viewer FPS at {args.size} (title readings, median; {rows[0]['gl_renderer'] if rows else ''})")
    print(f"{'technique':<14}{'FPS':>8}{'GPU ms':>9}{'CPU ms':>9}{'primitives':>12}")
    for row in rows:
        gpu = row["gpu_ms_median"]
        cpu = row["cpu_ms_median"]
        print(
            f"{row['technique']:<14}{row['fps_title_median'] or float('nan'):>8.1f}"
            f"{gpu if gpu is not None else float('nan'):>9.2f}{cpu if cpu is not None else float('nan'):>9.2f}"
            f"{row['primitives'] if row['primitives'] is not None else 0:>12,}"
        )


if __name__ == "__main__":
    main()
