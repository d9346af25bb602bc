"""Where basic's frame goes on this GL, against the floor, in one process (issue 11 section 3).

    .venv/bin/python benchmarks/bench_basic.py [--size 1280x720] [--frames 3] [--rounds 4]

Interleaved on one context, each frame ending with the pixels read back as ``render`` reads them:
the floor (clear, one full-screen quad with a constant shader, read-back), basic on the default
scene, and basic's parts: its geometry with a constant fragment shader, basic without texture
sampling, without the light loop, and with the light loop bounded by 8 (MAX_LIGHTS) instead of
the scene's light count (the renderer compiles a program per light count). Prints median ms, x floor (goal: basic <= 5 x, and <= 20 ms), the fragments
shaded (samples passing the depth test) against the pixels covered, and the load average.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--frames", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=4)
    args = parser.parse_args()
    from bumptool.cli.options import parse_size

    size = parse_size(args.size)

    import moderngl

    from bumptool.render import glsl
    from bumptool.render.contract import DEFINES, include_search_paths
    from bumptool.render.headless import create_context
    from bumptool.render.registry import default_registry
    from bumptool.render.renderer import make_renderer
    from bumptool.render.scene import MAX_LIGHTS, default_scene

    ctx = create_context()
    renderer = make_renderer(ctx, default_registry())
    scene = default_scene()
    renderer.prepare(scene, "basic")
    fbo = renderer.offscreen(size)

    quad_program = ctx.program(
        vertex_shader="#version 330\nin vec2 p;\nvoid main() { gl_Position = vec4(p, 0.0, 1.0); }",
        fragment_shader="#version 330\nout vec4 c;\nvoid main() { c = vec4(0.3, 0.4, 0.5, 1.0); }")
    quad = ctx.vertex_array(quad_program, [(ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], "f4").tobytes()), "2f", "p")])

    def floor() -> None:
        fbo.use()
        ctx.viewport = (0, 0, *size)
        fbo.clear(*scene.background, 1.0, depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST)
        quad.render(moderngl.TRIANGLE_STRIP)
        renderer.read(fbo)

    technique = renderer.technique("basic")
    stages, search = technique.stages, include_search_paths(technique.shader_dir)
    count = max(1, len(scene.lights))  # the renderer compiles a program per light count

    def source(stage: str, lights: int) -> str:  # as the renderer builds it (the host's vertex stage)
        return glsl.preprocess_file(stages[stage], search, {**DEFINES, "MAX_LIGHTS": lights}).text

    vertex, fragment = source("vertex", count), source("fragment", count)
    keep = " + vec3(u_light_position[0].x + u_light_count) * 1e-20"  # keeps the light uniforms active
    variants = {
        "basic": fragment,
        "  constant fragment": fragment.replace("f_color = surface_output(color, n, v_tangent, n, v_uv);",
                                                "f_color = vec4(n * 0.5 + 0.5, 1.0);"),
        "  no texture": fragment.replace("vec3 albedo = sample_diffuse(v_uv);", "vec3 albedo = vec3(0.5);"),
        "  no light loop": fragment.replace("vec3 color = shade_world(n, n, v_world_pos, albedo);",
                                            "vec3 color = blinn_phong_ambient(albedo)" + keep + ";"),
    }
    programs = {label: ctx.program(vertex_shader=vertex, fragment_shader=text) for label, text in variants.items()}
    programs[f"  loop to {MAX_LIGHTS} lights"] = ctx.program(  # what one program for every light count costs
        vertex_shader=source("vertex", MAX_LIGHTS), fragment_shader=source("fragment", MAX_LIGHTS))
    key = ("basic", count)
    original = renderer.programs.draw_program("basic", count)

    def drawer(label: str):
        def run() -> None:
            renderer.programs._variants[key] = programs[label]  # this script's variants of basic's program
            try:
                renderer.render_image(scene, size, technique="basic", timing=False)
            finally:
                renderer.programs._variants[key] = original
        return run

    runs = {"floor": floor, **{label: drawer(label) for label in programs}}
    for run in runs.values():
        run()
    times: dict[str, list[float]] = {label: [] for label in runs}
    for _ in range(args.rounds):
        for label, run in runs.items():
            for _ in range(args.frames):
                ctx.finish()
                start = time.perf_counter()
                run()
                ctx.finish()
                times[label].append((time.perf_counter() - start) * 1000.0)
    base = statistics.median(times["floor"])
    print(f"default scene, {size[0]}x{size[1]}, {renderer.gl_renderer}, anisotropy {renderer.anisotropy:g}, "
          f"{args.rounds} interleaved rounds of {args.frames} frames; load average "
          + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    print(f"{'':<22}{'ms':>8}{'x floor':>9}")
    for label, values in times.items():
        median = statistics.median(values)
        print(f"{label:<22}{median:>8.1f}{median / base:>9.2f}")
    query = ctx.query(samples=True)
    with query:
        renderer.draw(scene, framebuffer=fbo, technique="basic", timing=False)
    image = renderer.read(fbo)
    covered = int((np.abs(image.astype(float) - np.asarray(scene.background) * 255.0).max(axis=2) > 1).sum())
    print(f"fragments shaded {query.samples}, pixels covered {covered} ({query.samples / max(covered, 1):.2f} per pixel), "
          f"of {size[0] * size[1]}")
    print(f"basic / floor: {statistics.median(times['basic']) / base:.2f} (goal <= 5), "
          f"basic {statistics.median(times['basic']):.1f} ms (goal <= 20 ms)")


if __name__ == "__main__":
    main()
