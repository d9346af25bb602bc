"""Displacement's screen-space tessellation against basic and the dense distance LOD, in one process.

    .venv/bin/python benchmarks/bench_tess.py [--size 1280x720] [--frames 5] [--rounds 3] [--target PX]

On one EGL context and one renderer (anisotropy as `bumptool render` sets it), the default scene
is drawn and read back with basic, displacement (its defaults: screen LOD, target_edge_px,
culling) and displacement with the report's distance LOD and every patch drawn ("dense", what
displacement drew before the screen LOD), interleaved for ``--rounds`` rounds of ``--frames``
frames, and displacement at other target_edge_px (``--also``: the cost/quality trade-off; 64 px
puts every level at the budget's minimum, the cost of tessellating at all). Prints the median
frame ms of each, the ratio to basic (issue 11: <= 2.5), the SSIM of each image against the dense
one at the size (goal: >= 0.98), the primitives per object at the size and at 64 x 64 (goal:
<= 20 000 per object), and the load average,
since timings on a shared machine are only comparable within one run.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--frames", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--target", type=float, default=None, help="target_edge_px (default: the plugin's)")
    parser.add_argument("--also", default="6,12,64", help="more target_edge_px rows, comma-separated ('' for none)")
    args = parser.parse_args()
    from bumptool.cli.options import parse_size

    size = parse_size(args.size)

    from skimage.metrics import structural_similarity

    from bumptool.render.headless import create_context
    from bumptool.render.registry import default_registry
    from bumptool.render.renderer import make_renderer
    from bumptool.render.scene import default_scene

    ctx = create_context()
    renderer = make_renderer(ctx, default_registry())
    scene = default_scene()
    screen = {} if args.target is None else {"target_edge_px": args.target}
    runs = {
        "basic": ("basic", {}),
        "displacement": ("displacement", screen),
        "dense": ("displacement", {"lod_mode": "distance", "cull_patches": False}),
    }
    for value in filter(None, args.also.split(",")):
        runs[f"  {float(value):g} px"] = ("displacement", {"target_edge_px": float(value)})

    def frame(label: str, frame_size) -> tuple[float, object, object]:
        technique, params = runs[label]
        for obj in scene.objects:
            obj.params.clear()
            obj.params.update(params)
        ctx.finish()
        start = time.perf_counter()
        image, stats = renderer.render_image(scene, frame_size, technique=technique, timing=False)
        return (time.perf_counter() - start) * 1000.0, image, stats

    for label in runs:
        renderer.prepare(scene, runs[label][0])
        frame(label, size)  # warm-up: shader variants, texture uploads
    times: dict[str, list[float]] = {label: [] for label in runs}
    for _ in range(args.rounds):
        for label in runs:
            for _ in range(args.frames):
                times[label].append(frame(label, size)[0])

    # Geometry alone: the same viewport (so the same levels) drawn onto a 16 x 16 framebuffer,
    # where almost nothing is rasterised or shaded.
    tiny = renderer.offscreen((16, 16))
    geometry: dict[str, float] = {}
    for label in ("basic", "displacement"):
        technique, params = runs[label]
        for obj in scene.objects:
            obj.params.clear()
            obj.params.update(params)
        samples = []
        for _ in range(args.frames):
            ctx.finish()
            start = time.perf_counter()
            renderer.draw(scene, framebuffer=tiny, viewport=(0, 0, *size), technique=technique, timing=False)
            ctx.finish()
            samples.append((time.perf_counter() - start) * 1000.0)
        geometry[label] = statistics.median(samples)

    images, counts, small = {}, {}, {}
    for label in runs:
        technique, params = runs[label]
        for obj in scene.objects:
            obj.params.clear()
            obj.params.update(params)
        image, stats = renderer.render_image(scene, size, technique=technique)
        images[label], counts[label] = image, [o.primitives for o in stats.objects]
        _, stats = renderer.render_image(scene, (64, 64), technique=technique)
        small[label] = [o.primitives for o in stats.objects]
    ssim = {label: structural_similarity(images[label], images["dense"], channel_axis=2) for label in runs}

    base = statistics.median(times["basic"])
    names = [o.name for o in scene.objects]
    print(f"default scene, {size[0]}x{size[1]}, {renderer.gl_renderer}, anisotropy {renderer.anisotropy:g}, "
          f"{args.rounds} interleaved rounds of {args.frames} frames; load average "
          + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    print(f"{'':<14}{'frame ms':>10}{'x basic':>9}{'SSIM':>8}   primitives per object ({', '.join(names)})   at 64x64")
    for label in runs:
        median = statistics.median(times[label])
        print(f"{label:<14}{median:>10.1f}{median / base:>9.2f}{ssim[label]:>8.4f}   {counts[label]!s:<36}{small[label]}")
    for label, value in geometry.items():
        print(f"{label}: geometry alone (vertex/tessellation stages, same viewport onto 16x16) {value:.1f} ms, "
              f"the rest (rasterising, shading, read-back) {statistics.median(times[label]) - value:.1f} ms")
    print(f"SSIM displacement vs dense at {size[0]}x{size[1]}: {ssim['displacement']:.4f} (goal >= 0.98); "
          f"displacement / basic {statistics.median(times['displacement']) / base:.2f} (goal <= 2.5); "
          f"max per object at 64x64 {max(small['displacement'])} (goal <= 20000)")


if __name__ == "__main__":
    main()
