"""``bumptool render`` (one headless image, or every technique side by side) and ``bumptool
bench`` (every technique's timings compared, as a table, JSON or a chart)."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Annotated

import typer

from bumptool.cli.options import (
    AnisotropyOption,
    ConfineOption,
    ForceOption,
    PluginOption,
    PresetOption,
    ReliefOption,
    SamplesOption,
    ShadingOption,
    TextureOption,
    apply_confine,
    parse_assignments,
    parse_camera,
    parse_lights,
    parse_preset,
    parse_relief,
    parse_shading,
    parse_size,
    parse_techniques,
    parse_texture_options,
    use_plugins,
)
from bumptool.cli.output import notice, stderr_progress, table_console
from bumptool.errors import BumptoolError
from bumptool.render.scene import DEFAULT_TECHNIQUE

render_app = typer.Typer()

RENDER_HELP = """Render SCENE_OR_MESH headless through EGL with the viewer's renderer and save a PNG.

SCENE_OR_MESH is a scene file (.toml) or a mesh (OBJ, PLY, GLB, glTF: shown with its own material textures and the default lights); without it, the default plane/sphere/teapot scene. Without --technique every object keeps its own technique; --technique all puts every registered technique side by side in one labelled image (--size is each panel's size; panels in one row unless --columns, 4 pixels apart).

--frames N --json prints one JSON object: technique, size, frames, cpu_ms_median (issuing the draw calls), gpu_ms_median (GL timer queries), frame_ms_median (until the pixels are read back), primitives (generated in the last frame, GL query), gl_renderer, camera and per-object figures. With --technique all it is one object with technique "all" and a "techniques" list holding one such object per technique. On llvmpipe and other software renderers the timer queries are not representative: gpu_ms_median is null there and gpu_ms_note says "n/a (software renderer)"; compare frame_ms. egl_device names the EGL device used (BUMPTOOL_EGL_DEVICE=N picks one; default: a hardware device before Mesa's software one).
"""


@render_app.command("render", help=RENDER_HELP)
def render_command(
    scene: Annotated[
        Path | None,
        typer.Argument(metavar="SCENE_OR_MESH", help="Scene TOML or mesh file (OBJ, PLY, GLB, glTF).", show_default=False),
    ] = None,
    technique: Annotated[
        str | None,
        typer.Option(help="Draw every object with this technique, or 'all' side by side.", show_default=False),
    ] = None,
    out: Annotated[
        Path | None, typer.Option("-o", "--out", help="Output PNG (optional with --json).", show_default=False)
    ] = None,
    size: Annotated[str, typer.Option(help="Image (or, with 'all', panel) size WIDTHxHEIGHT.")] = "1280x720",
    camera: Annotated[
        str | None,
        typer.Option(
            help="Orbit camera AZIMUTH,ELEVATION,DISTANCE (degrees, scene units) around the scene's centre "
            "(default: the scene's camera, else one framing the whole scene).",
            show_default=False,
        ),
    ] = None,
    light: Annotated[
        list[str] | None,
        typer.Option(help="Point light X,Y,Z[,R,G,B[,INTENSITY]]; repeatable; replaces the scene's lights.", show_default=False),
    ] = None,
    param: Annotated[
        list[str] | None,
        typer.Option(help="Technique parameter KEY=VALUE; repeatable; checked against the technique's declaration.", show_default=False),
    ] = None,
    texture: TextureOption = None,
    frames: Annotated[int, typer.Option(help="Frames to render (timings are medians; the image is the last).")] = 1,
    samples: SamplesOption = 0,
    columns: Annotated[
        int | None, typer.Option(help="With --technique all: panels per row (default: all in one row).", show_default=False)
    ] = None,
    anisotropy: AnisotropyOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the timings as one JSON object.")] = False,
    force: ForceOption = False,
    confine: ConfineOption = True,
    relief: ReliefOption = None,
    preset: PresetOption = None,
    shading: ShadingOption = None,
    plugin: PluginOption = None,
) -> None:
    from bumptool.render import commands
    from bumptool.render.registry import default_registry

    apply_confine(confine)
    use_plugins(plugin)
    textures, normal_convention = parse_texture_options(texture or [])

    request = commands.RenderRequest(
        source=scene,
        technique=technique,
        size=parse_size(size),
        camera=parse_camera(camera) if camera is not None else None,
        lights=parse_lights(light or []),
        params=parse_assignments(param or [], "--param"),
        textures=textures,
        normal_convention=normal_convention,
        frames=frames,
        samples=samples,
        columns=columns,
        anisotropy=anisotropy,
        relief=parse_relief(relief),
        preset=parse_preset(preset),
        shading=parse_shading(shading),
    )
    if out is None and not as_json:
        raise BumptoolError("give --out FILE.png (or --json for the timings alone)")
    prepared = commands.build_scene(request, default_registry())  # every input checked before GL starts
    if out is not None:
        commands.check_out_path(out, commands.scene_inputs(prepared[0], scene), force)
    with stderr_progress() as progress:
        outcome = commands.render(
            request, prepared=prepared, progress=progress if technique == commands.ALL else None
        )
    for message in outcome.notices:
        notice(message)
    if out is not None:
        commands.write_image(out, outcome.image)
    if as_json:
        data = outcome.summary(technique == commands.ALL)
        data["out"] = str(out) if out is not None else None
        typer.echo(json.dumps(data))
    else:
        height, width = outcome.image.shape[:2]
        typer.echo(f"wrote {out} ({width}x{height}, {technique or 'scene techniques'})")


BENCH_HELP = """Render the scene with every registered technique (or --techniques a,b,...) and compare their timings.

Prints each row's median CPU ms (issuing the draws), GPU ms (GL timer queries, read two frames late so they never stall; n/a on software renderers such as llvmpipe, where they are not representative), frame ms (until the pixels are read back) and its 95th percentile, the primitives of the last frame, and the ratios to the baseline technique and to the floor. The "floor" row is a clear, one full-screen quad with a constant shader and the read-back at the same size. --vs-pyrender adds "pyrender" and "pyrender_normal" rows: the same meshes, maps, lights and camera rendered by pyrender in its own venv (`make peers` creates it). --plot FILE.png draws a bar chart of frame ms per row (ratio to the baseline on each bar) and every frame's time. --rounds R repeats every row's frames R times, interleaved, so a change in the machine's load reaches every row alike. --throughput also draws the frames back to back without read-back (FPS unread: what a window without vsync could reach). --json prints a list with one object per row (the keys of `render --json`, plus cpu_ratio, gpu_ratio, frame_ratio, floor_ratio, baseline, rounds, loadavg; frame_ms_min is the least disturbed frame, fps_throughput the FPS unread). --device N (or BUMPTOOL_EGL_DEVICE) picks the EGL device; by default a hardware one is preferred.
"""


@render_app.command("bench", help=BENCH_HELP)
def bench_command(
    scene: Annotated[
        Path | None,
        typer.Argument(metavar="SCENE_OR_MESH", help="Scene TOML or mesh file (OBJ, PLY, GLB, glTF).", show_default=False),
    ] = None,
    size: Annotated[str, typer.Option(help="Frame size WIDTHxHEIGHT.")] = "1280x720",
    frames: Annotated[int, typer.Option(help="Timed frames per technique (after one warm-up frame).")] = 10,
    baseline: Annotated[str, typer.Option(help="Technique the ratios are relative to.")] = DEFAULT_TECHNIQUE,
    techniques: Annotated[
        str | None, typer.Option(help="Comma-separated techniques to bench (default: every registered one).", show_default=False)
    ] = None,
    rounds: Annotated[
        int, typer.Option(help="Interleaved rounds: every row's frames, then again (medians over all rounds).")
    ] = 1,
    samples: SamplesOption = 0,
    anisotropy: AnisotropyOption = None,
    throughput: Annotated[
        bool,
        typer.Option("--throughput", help="Also draw the frames back to back without read-back: FPS a window without vsync could reach."),
    ] = False,
    vs_pyrender: Annotated[
        bool, typer.Option("--vs-pyrender", help="Also time pyrender on the same scene (its venv: `make peers`).")
    ] = False,
    plot: Annotated[
        Path | None, typer.Option(help="Write a PNG chart: frame ms per row and per frame.", show_default=False)
    ] = None,
    device: Annotated[
        int | None, typer.Option(help="EGL device index (default: $BUMPTOOL_EGL_DEVICE, else the first hardware device).", show_default=False)
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --plot file.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list, one object per row.")] = False,
    confine: ConfineOption = True,
    relief: ReliefOption = None,
    preset: PresetOption = None,
    shading: ShadingOption = None,
    texture: TextureOption = None,
    plugin: PluginOption = None,
) -> None:
    from bumptool.render import commands
    from bumptool.render.registry import default_registry

    apply_confine(confine)
    use_plugins(plugin)
    textures, normal_convention = parse_texture_options(texture or [])
    parsed = parse_size(size)
    relief_value, preset = parse_relief(relief), parse_preset(preset)
    names = parse_techniques(techniques, default_registry())
    if plot is not None:
        commands.check_out_path(plot, commands.scene_inputs(commands.load_source(scene, default_registry()), scene), force)
    progress_bar = contextlib.nullcontext(None) if as_json else stderr_progress()
    with progress_bar as progress:
        results = commands.bench(
            scene, parsed, frames, baseline=baseline, techniques=names, rounds=rounds, samples=samples, anisotropy=anisotropy, throughput=throughput,
            vs_pyrender=vs_pyrender, device=device, progress=progress, relief=relief_value, preset=preset,
            shading=parse_shading(shading), textures=textures, normal_convention=normal_convention,
        )
    if plot is not None:
        from bumptool.render.benchplot import write_bench_plot

        write_bench_plot(results, plot, baseline=baseline)
    if as_json:
        typer.echo(json.dumps(results))
        return
    from rich import box
    from rich.table import Table

    from bumptool.render.renderer import is_software

    def ms(value) -> str:
        return "-" if value is None else f"{value:.2f}"

    def ratio(value) -> str:
        return "-" if value is None else f"{value:.2f}x"

    renderer = results[0]["gl_renderer"] if results else "?"
    software = is_software(renderer)
    table = Table(
        title=f"{parsed[0]}x{parsed[1]}, {frames} frame{'s' if frames != 1 else ''}"
        f"{f' x {rounds} interleaved rounds' if rounds > 1 else ''}, {renderer}"
        f"{'; load average ' + ' '.join(map(str, results[0]['loadavg'])) if results and results[0].get('loadavg') else ''}",
        caption=f"medians and 95th percentiles; x: ratio to {baseline}; floor x: ratio to the floor row",
        box=box.SIMPLE_HEAD,
    )
    gpu_x = [] if software else ["GPU x"]  # ratios of GPU ms only where they mean something
    headings = ["technique", "CPU ms", "GPU ms", "frame ms", "frame p95", "primitives", "CPU x", *gpu_x, "frame x", "floor x"]
    for heading in headings + (["FPS unread"] if throughput else []):
        table.add_column(heading, justify="left" if heading == "technique" else "right", no_wrap=True)
    for entry in results:
        if entry.get("error"):
            reason = entry["error"].splitlines()[0]
            reason = reason if len(reason) <= 48 else reason[:47] + "…"  # the whole error is in --json
            table.add_row(entry["technique"], *["-"] * (7 + len(gpu_x)), "failed: " + reason, *(["-"] if throughput else []))
            continue
        gpu = "n/a" if software or entry.get("gpu_ms_note") else ms(entry["gpu_ms_median"])
        primitives = "-" if entry.get("primitives") is None else str(entry["primitives"])
        cells = [
            entry["technique"], ms(entry["cpu_ms_median"]), gpu, ms(entry["frame_ms_median"]), ms(entry["frame_ms_p95"]),
            primitives, ratio(entry["cpu_ratio"]), *[ratio(entry["gpu_ratio"]) for _ in gpu_x],
            ratio(entry["frame_ratio"]), ratio(entry["floor_ratio"]),
        ]
        if throughput:
            cells.append("-" if entry.get("fps_throughput") is None else f"{entry['fps_throughput']:.0f}")
        table.add_row(*cells)
    console = table_console()
    console.print(table)
    note = commands.timing_note(renderer)
    if note:
        console.print(f"note: {note}.", markup=False, highlight=False)
    if any(entry["technique"].startswith("pyrender") for entry in results):
        console.print(
            "note: pyrender rows: its stock OffscreenRenderer.render (fixed 4x MSAA, colour and depth read back), "
            "timed as a whole in its own venv.", markup=False, highlight=False,
        )
    if plot is not None:
        console.print(f"wrote {plot}", markup=False, highlight=False)
