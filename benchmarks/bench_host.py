"""The renderer's host (Python) time per frame, apart from the GL calls, for the default scene.

    .venv/bin/python benchmarks/bench_host.py [--size 64x64] [--frames 200] [--technique basic] [--top 12]

Draws the default scene ``--frames`` times into a 64 x 64 offscreen framebuffer (the GPU work is
negligible there), without timer queries, and reports per frame: the wall time of
``Renderer.draw``; under cProfile timing this thread's CPU time, the time spent inside moderngl's
C extension (``mgl.*``: the GL calls and the driver under them) and the rest, the Python side
(issue 11 goal: <= 0.5 ms), with
the functions that cost the most Python time. cProfile slows Python down (its per-call overhead
lands on the Python side), so its Python figure is an upper bound; the figure printed last takes
off that cost, measured in the same process on a loop of tiny calls (calls x cost per call).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import time


def profiler_cost_per_call() -> float:
    """Seconds of thread CPU time cProfile adds per profiled call (a Python function calling a
    builtin), measured here: subtracted from the profiled Python time."""
    table = {1: 2}

    def tiny():
        return table.get(1)

    calls = 50_000
    start = time.thread_time()
    for _ in range(calls):
        tiny()
    plain = time.thread_time() - start
    profile = cProfile.Profile(time.thread_time)
    start = time.thread_time()
    profile.enable()
    for _ in range(calls):
        tiny()
    profile.disable()
    profiled = time.thread_time() - start
    return max(profiled - plain, 0.0) / (2 * calls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="64x64")
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--technique", default=None, help="every object drawn with this technique (default: their own)")
    parser.add_argument("--top", type=int, default=12)
    args = parser.parse_args()
    from bumptool.cli.options import parse_size

    size = parse_size(args.size)

    from bumptool.render.headless import create_context
    from bumptool.render.registry import default_registry
    from bumptool.render.renderer import make_renderer
    from bumptool.render.scene import default_scene

    ctx = create_context()
    renderer = make_renderer(ctx, default_registry())
    scene = default_scene()
    renderer.prepare(scene, args.technique)
    fbo = renderer.offscreen(size)

    def frame() -> None:
        renderer.draw(scene, framebuffer=fbo, technique=args.technique, timing=False)

    for _ in range(10):
        frame()
    ctx.finish()
    walls, cpus = [], []
    for _ in range(args.frames):
        start, cpu = time.perf_counter(), time.thread_time()
        frame()
        cpus.append((time.thread_time() - cpu) * 1000.0)
        walls.append((time.perf_counter() - start) * 1000.0)
        ctx.finish()
    wall, cpu = statistics.median(walls), statistics.median(cpus)

    # Thread CPU time, not wall time: on a shared machine a preempted frame would otherwise be
    # charged to whatever Python line was running. The median of five batches.
    batches = []
    for _ in range(5):
        profile = cProfile.Profile(time.thread_time)
        for _ in range(args.frames // 5):
            profile.enable()
            frame()
            profile.disable()
            ctx.finish()  # as above: each frame starts with the GPU idle
        gl = python = 0.0
        events = 0
        rows = []
        for (filename, _, name), (_, calls, tottime, _, _) in pstats.Stats(profile).stats.items():
            if "mgl." in name:
                gl += tottime
            else:
                python += tottime
                events += calls
                rows.append((tottime, calls, f"{os.path.basename(filename)}:{name}"))
        batches.append((python, gl, events, rows))
    python, gl, events, rows = sorted(batches, key=lambda b: b[0])[2]
    cost = profiler_cost_per_call()
    per = 1000.0 / (args.frames // 5)
    print(f"default scene, technique {args.technique or 'per object'}, {size[0]}x{size[1]}, {renderer.gl_renderer}, "
          f"{args.frames} frames; load average " + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    print(f"draw() per frame, no profiler: wall {wall:.3f} ms, this thread's CPU {cpu:.3f} ms")
    print(f"under cProfile (thread CPU time, median of 5 batches), per frame: GL calls (mgl.*) {gl * per:.3f} ms, "
          f"Python {python * per:.3f} ms (inflated by the profiler's own per-call cost)")
    print(f"Python side, the profiled time less the profiler's own cost ({cost * 1e6:.2f} us x "
          f"{events / (args.frames // 5):.0f} calls): {(python - events * cost) * per:.3f} ms per frame (goal <= 0.5 ms)")
    print("most Python time per frame:")
    for tottime, calls, where in sorted(rows, reverse=True)[: args.top]:
        print(f"  {tottime * per:8.4f} ms  {calls / (args.frames // 5):7.1f} calls  {where}")


if __name__ == "__main__":
    main()
