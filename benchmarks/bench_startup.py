"""Cold start of `bumptool --help` and `bumptool --version` (target <= 0.3 s), and what they import.

Runs each command several times in a fresh process and prints the median and best wall time,
then checks (from ``sys.modules`` at exit, and ``python -X importtime``) that neither imports
the GL stack, xatlas, trimesh or scikit-image, and lists the slowest imports.

    .venv/bin/python benchmarks/bench_startup.py [--runs N]

Exit code 1 when a heavy module is imported (a real regression); the timings are figures only.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET_S = 0.3
HEAVY = ("moderngl", "OpenGL", "glfw", "imgui_bundle", "xatlas", "trimesh", "skimage", "scipy")
COMMANDS = {"--help": ["--help"], "--version": ["--version"]}

MODULES_PROBE = r"""
import atexit, json, sys
def _dump():
    sys.__stderr__.write("MODULES " + json.dumps(sorted(sys.modules)) + "\n")
atexit.register(_dump)
sys.argv = ["bumptool", *sys.argv[1:]]
from bumptool.cli import main
main()
"""


def console_script() -> list[str]:
    script = Path(sys.executable).with_name("bumptool")
    if script.exists():
        return [str(script)]
    found = shutil.which("bumptool")
    return [found] if found else [sys.executable, "-m", "bumptool"]


def time_command(cmd: list[str], runs: int) -> list[float]:
    times = []
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="")
    subprocess.run(cmd, capture_output=True, env=env)  # warm the OS file cache and .pyc files
    for _ in range(runs):
        start = time.perf_counter()
        result = subprocess.run(cmd, capture_output=True, env=env)
        times.append(time.perf_counter() - start)
        if result.returncode != 0:
            raise SystemExit(f"{cmd} failed: {result.stderr.decode()}")
    return times


def imported_modules(args: list[str]) -> list[str]:
    result = subprocess.run([sys.executable, "-c", MODULES_PROBE, *args], capture_output=True, text=True)
    line = next(text for text in result.stderr.splitlines() if text.startswith("MODULES "))
    return json.loads(line[len("MODULES "):])


def slowest_imports(args: list[str], count: int = 8) -> list[tuple[int, str]]:
    result = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", MODULES_PROBE, *args], capture_output=True, text=True
    )
    rows = []
    for line in result.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cumulative, name = (part.strip() for part in line[len("import time:"):].split("|"))
            if cumulative.isdigit() and not name.startswith(" "):
                rows.append((int(cumulative), name.strip()))
    top = [r for r in rows if not r[1].startswith(" ")]
    return sorted(top, reverse=True)[:count]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    args = parser.parse_args()
    base = console_script()
    print(f"cold start of {' '.join(base)} ({args.runs} runs each, target <= {TARGET_S:.1f} s)")
    baseline = time_command([sys.executable, "-c", "pass"], args.runs)
    print(f"  python -c pass      median {statistics.median(baseline):.3f} s   best {min(baseline):.3f} s")
    failed = False
    for label, extra in COMMANDS.items():
        times = time_command(base + extra, args.runs)
        median = statistics.median(times)
        verdict = "ok" if median <= TARGET_S else "OVER TARGET"
        print(f"  bumptool {label:<10} median {median:.3f} s   best {min(times):.3f} s   {verdict}")
        modules = imported_modules(extra)
        heavy = sorted({m.split(".")[0] for m in modules if m.split(".")[0] in HEAVY})
        print(f"    {len(modules)} modules imported; heavy ones: {', '.join(heavy) if heavy else 'none'}")
        failed |= bool(heavy)
    print("  slowest top-level imports of --help (cumulative):")
    for micros, name in slowest_imports(["--help"]):
        print(f"    {micros / 1000:7.1f} ms  {name}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
