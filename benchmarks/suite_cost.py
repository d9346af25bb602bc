"""Where `make test`'s time goes: CPU per test file (the process and the children it waited for)
and how many bumptool processes each test started, over one run of the whole suite.

    .venv/bin/python benchmarks/suite_cost.py [-n WORKERS] [PYTEST_ARGS ...]

Runs pytest (in xdist workers, as ``make test`` does) with this file as a plugin, then prints
the wall time, the process's user+sys, the files by CPU and the launches: CLI runs started fresh
(``python -m bumptool``), viewer runs started fresh, and runs of either forked from the tests' fork
server (tests/cli_contract.py; the server reports each forked run's CPU, counted under its test).
Figures only; nothing is asserted.
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

_OUT = "BUMPTOOL_SUITE_COST_DIR"


# ------------------------------------------------------------------ the plugin (in each worker)

_rows: dict[str, dict] = {}
_launches = collections.Counter()
_forked_cpu = [0.0]  # cli_contract.forked_cpu once the plugin found it
_commands: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0])  # forked: name -> [runs, CPU s]


def _kind(argv: list[str]) -> str | None:
    if argv[1:3] == ["-m", "bumptool"] or (argv and argv[0].endswith("/bumptool")):
        return "view" if "view" in argv[:5] else "cli"
    return None


def _count_popen() -> None:
    original = subprocess.Popen.__init__

    def counting(self, args, *rest, **options):
        argv = [os.fspath(a) for a in args] if isinstance(args, (list, tuple)) else [os.fspath(args)]
        kind = _kind(argv)
        if kind is not None:
            _launches[f"fresh {kind}"] += 1
        return original(self, args, *rest, **options)

    subprocess.Popen.__init__ = counting  # type: ignore[method-assign]


def pytest_configure(config) -> None:
    if os.environ.get(_OUT):
        _count_popen()
        try:
            import cli_contract  # the tests' fork-server client (tests/ is on sys.path by now)
        except ImportError:
            return
        global _forked_cpu
        _forked_cpu = cli_contract.forked_cpu
        forked = cli_contract._run_forked

        def counting(server, args, *rest, **options):
            _launches["forked view" if args[:1] == ["view"] else "forked cli"] += 1
            before = cli_contract.forked_cpu[0]
            try:
                return forked(server, args, *rest, **options)
            finally:
                words = [a for a in args if not a.startswith("-")][:2]
                name = " ".join(w for w in words if w.isidentifier())[:20] or "(options)"
                _commands[name][0] += 1
                _commands[name][1] += cli_contract.forked_cpu[0] - before

        cli_contract._run_forked = counting
        server_init = cli_contract._ForkServer.__init__

        def counting_servers(self, flavour="cli", *rest, **options):
            _launches[f"{flavour} servers"] += 1
            return server_init(self, flavour, *rest, **options)

        cli_contract._ForkServer.__init__ = counting_servers


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    before, start, counted, forked = os.times(), time.perf_counter(), dict(_launches), _forked_cpu[0]
    yield
    if os.environ.get(_OUT):
        after = os.times()
        cpu = sum(getattr(after, f) - getattr(before, f) for f in ("user", "system", "children_user", "children_system"))
        _rows[item.nodeid] = {"cpu": cpu + _forked_cpu[0] - forked, "forked": _forked_cpu[0] - forked,
                              "wall": time.perf_counter() - start,
                              "launches": {k: v - counted.get(k, 0) for k, v in _launches.items() if v != counted.get(k, 0)}}


def pytest_sessionfinish(session) -> None:
    folder = os.environ.get(_OUT)
    if folder and _rows:
        name = os.environ.get("PYTEST_XDIST_WORKER", "main")
        Path(folder, f"{name}.json").write_text(json.dumps(_rows))
        Path(folder, f"{name}.commands").write_text(json.dumps(_commands))


# ------------------------------------------------------------------ the script

def main() -> None:
    args = sys.argv[1:]
    workers = ["-n", str((os.cpu_count() or 1) + 1)] if "-n" not in args else []
    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory(prefix="suite-cost-") as folder:
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="", **{_OUT: folder})
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(Path(__file__).parent), env.get("PYTHONPATH")]))
        begin, start = os.times(), time.perf_counter()
        result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "suite_cost", *workers,
                                 "--dist", "worksteal", *args], cwd=root, env=env)
        wall, end = time.perf_counter() - start, os.times()
        rows: dict[str, dict] = {}
        commands: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0])
        for path in Path(folder).glob("*.json"):
            rows.update(json.loads(path.read_text()))
        for path in Path(folder).glob("*.commands"):
            for name, (runs, cpu) in json.loads(path.read_text()).items():
                commands[name][0] += runs
                commands[name][1] += cpu
    total = (end.children_user - begin.children_user) + (end.children_system - begin.children_system)
    per_file, tests, launches = collections.Counter(), collections.Counter(), collections.Counter()
    per_file_forked: collections.Counter = collections.Counter()
    for nodeid, row in rows.items():
        name = nodeid.split("::")[0]
        per_file[name] += row["cpu"]
        per_file_forked[name] += row.get("forked", 0.0)
        tests[name] += 1
        launches.update(row["launches"])
    forked = sum(row.get("forked", 0.0) for row in rows.values())
    print(f"\n{len(rows)} tests, exit {result.returncode}: wall {wall:.0f} s, user+sys {total:.0f} s "
          f"(of which {sum(per_file.values()):.0f} s under the tests, {forked:.0f} s of it in forked runs; the rest "
          f"is collection, the workers and the fork servers' imports); load average "
          + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    print("launches: " + ", ".join(f"{k} {v}" for k, v in sorted(launches.items())))
    print(f"{'CPU s':>7} {'forked':>6} {'tests':>5}  file")
    for name, cpu in per_file.most_common(25):
        print(f"{cpu:7.1f} {per_file_forked[name]:6.1f} {tests[name]:5d}  {name}")
    print(f"{'CPU s':>7} {'runs':>5}  forked command (CPU per run)")
    for name, (runs, cpu) in sorted(commands.items(), key=lambda item: -item[1][1])[:12]:
        print(f"{cpu:7.1f} {runs:5d}  {name} ({cpu / max(runs, 1):.2f} s)")
    print(f"{'CPU s':>7} {'wall s':>6}  test (the 20 dearest)")
    for nodeid, row in sorted(rows.items(), key=lambda item: -item[1]["cpu"])[:20]:
        print(f"{row['cpu']:7.1f} {row['wall']:6.1f}  {nodeid}")


if __name__ == "__main__":
    main()
