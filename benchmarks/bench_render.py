"""Frame times of every technique, the floor and pyrender in one run, against the goals of issue 11.

    .venv/bin/python benchmarks/bench_render.py [--size 1280x720] [--frames 10] [--rounds 3]
        [--no-pyrender] [--small 64x64] [--json] [scene]

Runs ``bumptool bench`` in this process (``commands.bench``: interleaved rounds, so a change in
the machine's load reaches every row alike) at ``--size``, with the pyrender peer when its venv
exists (``make peers``), then once more at ``--small`` for the primitives per object of
displacement and the CPU ms per frame. Prints the table, then each goal: measured, target, met
or not. GPU ms are n/a on software renderers (llvmpipe): every ratio here is of frame ms (until
the pixels are read back), from each row's median and, beside it, from its fastest frame (on a
loaded machine the least disturbed estimate). ``--json`` prints {"rows": [...], "small":
[...], "goals": [...], "goals_min": [...], "loadavg": [...]}.
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def goals(rows: dict[str, dict], small: dict[str, dict], size: tuple[int, int], small_size: tuple[int, int] = (64, 64),
          stat: str = "median") -> list[dict]:
    """Each goal of issue 11 that a bench run measures: name, measured, target, met; frame
    times are each row's ``frame_ms_<stat>`` (median, or min: the least disturbed frame)."""

    def frame(name: str, table=rows):
        entry = table.get(name)
        return None if entry is None or entry.get("error") else entry.get(f"frame_ms_{stat}")

    def ratio(a: str, b: str, table=rows):
        x, y = frame(a, table), frame(b, table)
        return x / y if x is not None and y else None

    out = []

    def goal(name: str, value, target: float, unit: str = "x") -> None:
        out.append({"goal": name, "measured": value, "target": target, "unit": unit,
                    "met": None if value is None else value <= target})

    at, little = f"{size[0]}x{size[1]}", f"{small_size[0]}x{small_size[1]}"
    goal(f"§1 displacement <= 2.5 x basic ({at})", ratio("displacement", "basic"), 2.5)
    displaced = small.get("displacement")
    if displaced is not None and not displaced.get("error"):
        worst = max((o["primitives"] for o in displaced["objects"]), default=None)
        goal(f"§1 displacement primitives per object at {little} <= 20000 (largest object)", worst, 20000, "primitives")
    goal(f"§2 basic <= 0.5 x pyrender ({at})", ratio("basic", "pyrender"), 0.5)
    goal(f"§2 normal <= 0.5 x pyrender_normal ({at})", ratio("normal", "pyrender_normal"), 0.5)
    goal(f"§2 blinn_bump <= 1.3 x basic ({at})", ratio("blinn_bump", "basic"), 1.3)
    goal(f"§2 normal <= 1.3 x basic ({at})", ratio("normal", "basic"), 1.3)
    goal(f"§2 parallax <= 3 x basic ({at})", ratio("parallax", "basic"), 3.0)
    goal(f"§3 basic frame <= 20 ms ({at})", frame("basic"), 20.0, "ms")
    goal(f"§3 basic <= 5 x floor ({at})", ratio("basic", "floor"), 5.0)
    basic_small = small.get("basic")
    if basic_small is not None and not basic_small.get("error"):
        goal(f"§4 basic CPU ms per frame at {little} <= 0.5 (an upper bound: driver included)",
             basic_small["cpu_ms_median"], 0.5, "ms")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", help="scene TOML or mesh file (default: the default scene)")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--small", default="64x64", help="the small size for primitives and CPU ms")
    parser.add_argument("--frames", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-pyrender", action="store_true", help="leave the pyrender peer out")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from pathlib import Path

    from bumptool.cli.options import parse_size
    from bumptool.render import commands, peer_pyrender

    size = parse_size(args.size)
    peer = not args.no_pyrender and peer_pyrender.find_python() is not None
    scene = Path(args.scene) if args.scene else None
    rows = commands.bench(scene, size, args.frames, rounds=args.rounds, vs_pyrender=peer)
    small_size = parse_size(args.small)
    small = commands.bench(scene, small_size, args.frames, rounds=1)
    by_name = {r["technique"]: r for r in rows}
    small_rows = {r["technique"]: r for r in small}
    result = goals(by_name, small_rows, size, small_size)
    fastest = {item["goal"]: item for item in goals(by_name, small_rows, size, small_size, "min")}
    load = os.getloadavg()
    if args.json:
        print(json.dumps({"rows": rows, "small": small, "goals": result, "goals_min": list(fastest.values()), "loadavg": load}))
        return
    renderer = rows[0]["gl_renderer"] if rows else "?"
    print(f"bumptool bench {args.size}, {args.frames} frames x {args.rounds} interleaved rounds, {renderer}"
          f"{'' if peer else ' (no pyrender peer: make peers)'}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"{'row':<16}{'frame ms':>10}{'p95':>9}{'min':>9}{'CPU ms':>9}{'x basic':>9}{'x floor':>9}{'primitives':>12}")
    for entry in rows:
        if entry.get("error"):
            print(f"{entry['technique']:<16} failed: {entry['error'].splitlines()[0]}")
            continue

        def f(value, digits=2):
            return "-" if value is None else f"{value:.{digits}f}"

        print(f"{entry['technique']:<16}{f(entry['frame_ms_median']):>10}{f(entry['frame_ms_p95']):>9}{f(entry['frame_ms_min']):>9}"
              f"{f(entry['cpu_ms_median']):>9}{f(entry['frame_ratio']):>9}{f(entry['floor_ratio']):>9}"
              f"{'-' if entry['primitives'] is None else entry['primitives']:>12}")
    print("goals (issue 11), from the medians and (last columns) from the fastest frames:")

    def shown(item) -> str:
        value = item["measured"]
        if value is None:
            return "-"
        return f"{value:.0f}" if item["unit"] == "primitives" else f"{value:.2f}{item['unit']}"

    def verdict(item) -> str:
        return "not measured" if item["met"] is None else ("met" if item["met"] else "NOT met")

    for item in result:
        other = fastest[item["goal"]]
        print(f"  {item['goal']:<72} {shown(item):>10} {verdict(item):<8} {shown(other):>10} {verdict(other)}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
