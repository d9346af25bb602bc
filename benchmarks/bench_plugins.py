"""What isolated plugin loading costs: each plugin's import and hook run in a worker thread.

Prints, for the installed plugins (the five built-ins, plus the test fixtures with --fixtures):
the median in-process ``load_plugins()`` time (modules already imported, so this is the loader's
own work: the worker thread, pluggy, validation), the cost of one bounded call (a job handed to
the worker thread and waited for) next to a direct call, and the cold wall time of ``bumptool plugins --json --no-compile``.

    .venv/bin/python benchmarks/bench_plugins.py [--runs N] [--fixtures]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "data" / "plugins"


def median_ms(function, runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        function()
        times.append((time.perf_counter() - start) * 1000.0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--fixtures", action="store_true", help="also load the fixture plugins (some fail on purpose)")
    args = parser.parse_args()
    if args.fixtures:
        sys.path.insert(0, str(FIXTURES))
    from bumptool.render import registry as plugin_registry

    registry = plugin_registry.load_plugins()  # first load imports the modules
    print(f"plugins: {len(registry.plugins)}, techniques: {len(registry.techniques)}")
    warm = median_ms(plugin_registry.load_plugins, args.runs)
    print(f"load_plugins() with modules imported: median {warm:.2f} ms ({warm / max(len(registry.plugins), 1):.3f} ms per plugin)")

    record = plugin_registry.PluginRecord(name="probe", module="probe")
    loader = plugin_registry._Loader(plugin_registry.TechniqueRegistry(), False, 10.0, plugin_registry._PluginStdout(sys.stdout, sys.stderr))
    bounded = median_ms(lambda: loader.bounded(record, "import", lambda: None), args.runs * 50)
    loader.close()
    direct = median_ms(lambda: (lambda: None)(), args.runs * 50)
    print(f"one bounded call (a job on the worker thread): median {bounded * 1000:.1f} us; a direct call: {direct * 1000:.2f} us")

    env = dict(os.environ)
    if args.fixtures:
        env["PYTHONPATH"] = str(FIXTURES)
    command = [sys.executable, "-m", "bumptool", "plugins", "--json", "--no-compile"]
    cold = median_ms(lambda: subprocess.run(command, env=env, capture_output=True, check=False), max(3, args.runs // 4))
    print(f"`bumptool plugins --json --no-compile` cold: median {cold:.0f} ms")


if __name__ == "__main__":
    main()
