"""Benchmark every technique through `bumptool render --frames N --json`, each in its own process.

    .venv/bin/python benchmarks/bench_render.py [--size 1280x720] [--frames 60] [--anisotropy A] [scene]

For each registered technique (default scene unless a scene or mesh is given) this runs
``bumptool render --technique NAME --frames N --json --size WxH`` and prints the medians of CPU
ms (issuing the draw calls), GPU ms (GL timer queries) and frame ms (until the pixels are read
back), the primitives of the last frame, and each median's ratio to ``basic``. On llvmpipe the
timer queries do not cover its deferred rasterisation, so GPU ms are not representative there;
compare frame ms.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys


def techniques() -> list[str]:
    from bumptool.render.plugins import default_registry

    return default_registry().names()


def run(name: str, args: argparse.Namespace) -> dict:
    command = [sys.executable, "-m", "bumptool", "render"]
    if args.scene:
        command.append(args.scene)
    command += ["--technique", name, "--frames", str(args.frames), "--size", args.size, "--json"]
    if args.anisotropy is not None:
        command += ["--anisotropy", str(args.anisotropy)]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        lines = result.stderr.strip().splitlines()
        return {"technique": name, "error": lines[-1] if lines else f"exit code {result.returncode}"}
    return json.loads(result.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", help="scene TOML or mesh file (default: the default scene)")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--anisotropy", type=float, default=None, help="passed to render (default: render's own)")
    parser.add_argument("--baseline", default="basic")
    args = parser.parse_args()

    results = [run(name, args) for name in techniques()]
    base = next((r for r in results if r.get("technique") == args.baseline and not r.get("error")), None)
    renderer = next((r["gl_renderer"] for r in results if r.get("gl_renderer")), "?")
    print(f"bumptool render --frames {args.frames} --json, {args.size}, {renderer}")
    print(f"{'technique':<14}{'CPU ms':>9}{'GPU ms':>9}{'frame ms':>10}{'primitives':>12}"
          f"{'CPU x':>8}{'GPU x':>8}{'frame x':>9}")
    for entry in results:
        if entry.get("error"):
            print(f"{entry['technique']:<14} failed: {entry['error']}")
            continue

        def ratio(key: str) -> str:
            if base is None or not base.get(key):
                return "-"
            return f"{entry[key] / base[key]:.2f}"

        print(
            f"{entry['technique']:<14}{entry['cpu_ms_median']:>9.2f}{entry['gpu_ms_median']:>9.2f}"
            f"{entry['frame_ms_median']:>10.2f}{entry['primitives']:>12}"
            f"{ratio('cpu_ms_median'):>8}{ratio('gpu_ms_median'):>8}{ratio('frame_ms_median'):>9}"
        )
    if any(r.get("gpu_ms_representative") is False for r in results):
        print("note: GPU ms from timer queries are not representative on this software renderer; compare frame ms.")


if __name__ == "__main__":
    main()
