"""The ``bumptool`` command line: thin Typer commands over the library functions.

Heavy modules (GL, xatlas, trimesh, scikit-image) are imported inside the commands that need
them, so ``bumptool --help`` and ``bumptool --version`` start instantly.
"""

from __future__ import annotations

import contextlib
import enum
import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from bumptool import __version__
from bumptool.errors import BumptoolError
from bumptool.viewer.keys import key_help_text

app = typer.Typer(
    name="bumptool",
    help="Preprocess 3D assets for bump mapping and compare the classic techniques side by side.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
bake_app = typer.Typer(
    help="Preprocess assets: height map → normal (or AO, cavity, curvature) map, normal map → height map, mesh → GLB with UVs and tangents.",
    no_args_is_help=True,
)
app.add_typer(bake_app, name="bake")
inspect_app = typer.Typer(help="Inspect assets: guess a normal map's convention.", no_args_is_help=True)
app.add_typer(inspect_app, name="inspect")

_state = {"debug": False}


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"bumptool {__version__}")
        raise typer.Exit()


@app.callback()
def _main_options(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show full tracebacks for errors.")
    ] = False,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    _state["debug"] = debug


class FilterName(str, enum.Enum):
    central = "central"
    sobel = "sobel"
    scharr = "scharr"
    prewitt = "prewitt"


class Convention(str, enum.Enum):
    opengl = "opengl"
    directx = "directx"


class Bits(str, enum.Enum):
    b8 = "8"
    b16 = "16"


class HeightChannel(str, enum.Enum):
    luminance = "luminance"
    r = "r"
    g = "g"
    b = "b"
    a = "a"


ChannelOption = Annotated[
    HeightChannel,
    typer.Option(help="Take the height from one channel (heights are often packed in alpha), or the luminance."),
]
class TemplateName(str, enum.Enum):
    basic = "basic"
    normal = "normal"
    parallax = "parallax"


class UnwrapMode(str, enum.Enum):
    auto = "auto"
    always = "always"
    never = "never"


class TangentMode(str, enum.Enum):
    keep = "keep"
    regenerate = "regenerate"


class OutFormat(str, enum.Enum):
    png = "png"
    exr = "exr"


JobsOption = Annotated[
    int | None,
    typer.Option("--jobs", "-j", min=1, help="Batches: worker processes (default: the CPU count).", show_default=False),
]


def _notice(message: str) -> None:
    typer.echo(f"notice: {message}", err=True)


NORMAL_HELP = """Bake a tangent-space normal map from a height map.

h in [0, 1] is read from HEIGHT (8- or 16-bit grayscale, a float TIFF or OpenEXR; RGB/RGBA is
converted to luminance with a notice). x runs right along the columns and y runs UP the image
(decreasing row index); derivatives are in height units per texel. The normal is

    n = normalize(-S·∂h/∂x, -S·∂h/∂y, 1),   S = --strength

stored as RGB = n·0.5 + 0.5: the OpenGL / glTF convention (green = +Y up). --convention directx
flips green. Derivatives wrap around the edges (tileable) unless --clamp. A .exr output holds
float RGB = n·0.5 + 0.5, unquantised.

Batches: several HEIGHTs, folders or quoted globs, with -o OUTDIR, write OUTDIR/<stem>_normal.png
(--format exr: .exr) each, over --jobs worker processes; two inputs with one output name are
refused; a bad file is listed and the others go on (exit 2 if any input was bad, 1 if internal).
"""


@bake_app.command("normal", help=NORMAL_HELP)
def bake_normal(
    heights: Annotated[
        list[Path],
        typer.Argument(metavar="HEIGHT", help="Height map images (PNG, TIFF, EXR, ...), folders or quoted globs.",
                       show_default=False),
    ],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output normal map (PNG, or EXR for float normals); with several inputs, the output folder.")],
    strength: Annotated[float, typer.Option(help="S: slope multiplier.")] = 1.0,
    filter: Annotated[
        FilterName, typer.Option(help="Derivative filter, each scaled to the same slope on a ramp.")
    ] = FilterName.central,
    clamp: Annotated[
        bool,
        typer.Option(
            "--clamp", help="Clamp samples to the edge texel instead of wrapping (maps that do not tile)."
        ),
    ] = False,
    convention: Annotated[
        Convention, typer.Option(help="opengl: green = +Y up; directx: green flipped.")
    ] = Convention.opengl,
    invert: Annotated[
        bool, typer.Option("--invert", help="The input is a depth map (white = deep).")
    ] = False,
    bits: Annotated[Bits, typer.Option(help="Bits per channel of the output PNG.")] = Bits.b8,
    blur: Annotated[
        float,
        typer.Option(
            help="Gaussian pre-filter sigma in texels, applied to the height (wraps when tiling; 0 = off).",
            min=0.0,
        ),
    ] = 0.0,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")] = False,
    channel: ChannelOption = HeightChannel.luminance,
    jobs: JobsOption = None,
    fmt: Annotated[
        OutFormat, typer.Option("--format", help="Batches: the outputs' format (OUTDIR/<stem>_normal.png or .exr).")
    ] = OutFormat.png,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report (a batch: results and errors) as one JSON object.")] = False,
) -> None:
    from bumptool.preprocess import batch, normalmap

    options = dict(strength=strength, filter=filter.value, wrap=not clamp, convention=convention.value,
                   invert=invert, bits=int(bits.value), blur=blur, force=force, channel=channel.value)
    if batch.is_batch(heights, out):
        from bumptool.preprocess import imageio  # noqa: F401 - imported once, before the workers fork

        plan = batch.plan_batch(heights, out, batch.IMAGE_SUFFIXES, batch.normal_output_name(fmt.value))
        _run_batch(plan, batch.bake_normal_job, options, jobs, as_json, "normal maps", threads=True)
        return
    if fmt is not OutFormat.png and out.suffix.lower() != f".{fmt.value}":
        raise typer.BadParameter("is for batches; a single output's suffix chooses its format "
                                 f"(-o {out.with_suffix('.' + fmt.value)})", param_hint="--format")
    result = normalmap.bake_normal_file(heights[0], out, notice=_notice, **options)
    if as_json:
        typer.echo(json.dumps(result))
        return
    typer.echo(f"wrote {out} ({result['width']}x{result['height']}, {result['bits']}-bit)")


def _run_batch(plan, work, options: dict, jobs: int | None, as_json: bool, what: str,
               threads: bool = False) -> None:
    """Run a batch plan (bumptool.preprocess.batch): one progress bar unless --json, each
    failure one ``error:`` line on stderr, notices per file, a summary line; exit 2 if any input
    was bad, 1 if any job failed internally."""
    import time

    from bumptool.preprocess import batch

    start = time.perf_counter()
    with _batch_progress(not as_json) as progress:
        results = batch.run_batch(plan, work, options, jobs=jobs, progress=progress, threads=threads)
    report = batch.batch_report(results, plan, what, time.perf_counter() - start)
    if as_json:
        typer.echo(json.dumps(report))
    else:
        for result in results:
            if result["ok"]:
                for message in result["report"].get("notices", []) + result["report"].get("notes", []):
                    typer.echo(f"notice: {result['input']}: {message}", err=True)
            else:
                typer.echo(f"error: {result['error']}", err=True)
        typer.echo(report["summary"])
    if report["exit_code"]:
        raise typer.Exit(report["exit_code"])


@contextlib.contextmanager
def _batch_progress(enabled: bool):
    """Yield a ``progress(done, total, message)`` callback for a batch: one rich bar on stderr
    (terminals only), started at the first update, i.e. after the worker processes were forked,
    so no drawing thread exists when they are."""
    from rich.console import Console

    console = Console(stderr=True)
    if not enabled or not console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    state: dict = {}

    def update(done: int, total: int, message: str) -> None:
        if "bar" not in state:
            state["bar"] = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                    TimeElapsedColumn(), console=console, transient=True)
            state["bar"].start()
            state["task"] = state["bar"].add_task("baking", total=total)
        state["bar"].update(state["task"], completed=done, total=total, description=message)

    try:
        yield update
    finally:
        if "bar" in state:
            state["bar"].stop()


#: bake height's --filter: the ideal derivative, then bake normal's filters.
IntegrationFilter = enum.Enum(  # type: ignore[misc]
    "IntegrationFilter", {name: name for name in ("spectral", *FilterName.__members__)}, type=str
)


class ReliefKind(str, enum.Enum):
    ao = "ao"
    cavity = "cavity"
    curvature = "curvature"


HEIGHT_HELP = """Integrate a tangent-space normal map back to a height map (the inverse of bake normal).

The slopes are dh/dx = -nx / (S·nz), dh/dy = -ny / (S·nz) (S = --strength, y up the image,
--convention as in bake normal), and the height is their least-squares integral: Frankot–Chellappa
in the Fourier domain for maps that tile (the default), or on the mirrored map with --clamp (no
wrapping assumed). --filter spectral (the default) assumes ideal derivatives, right for maps from
any baker; central|sobel|scharr|prewitt invert bake normal's filter of that name exactly. The
output is normalised to [0, 1]; the report gives the scale: height = value·range + minimum.
"""


@bake_app.command("height", help=HEIGHT_HELP)
def bake_height(
    normal: Annotated[Path, typer.Argument(help="Tangent-space normal map (RGB PNG, TIFF, ...).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output height map: grayscale PNG, or float EXR for a .exr path.")],
    strength: Annotated[float, typer.Option(help="S: the strength the map was baked with.")] = 1.0,
    convention: Annotated[
        Convention, typer.Option(help="opengl: green = +Y up; directx: green flipped.")
    ] = Convention.opengl,
    clamp: Annotated[
        bool, typer.Option("--clamp", help="The map does not tile: integrate without wrapping.")
    ] = False,
    filter: Annotated[
        IntegrationFilter, typer.Option(help="The derivative the map was baked with (spectral: ideal).")
    ] = IntegrationFilter.spectral,  # type: ignore[attr-defined]
    bits: Annotated[Bits, typer.Option(help="Bits per sample of the output PNG.")] = Bits.b16,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as one JSON object.")] = False,
) -> None:
    from bumptool.preprocess import heightfield

    report = heightfield.bake_height_file(
        normal, out, strength=strength, convention=convention.value, wrap=not clamp,
        filter=filter.value, bits=int(bits.value), force=force, notice=_notice,
    )
    if as_json:
        typer.echo(json.dumps(report))
    else:
        typer.echo(f"wrote {out} ({report['width']}x{report['height']}, {report['bits']}-bit; "
                   f"height = value * {report['range']:.6g} + {report['minimum']:.6g})")


AO_HELP = """Bake an ambient-occlusion, cavity or curvature map from a height map.

The height is read as in bake normal (h in [0, 1], y up); --depth says how many texels tall a
height of 1 is (the --strength you bake normals with). ao: the cosine-weighted open fraction of
the hemisphere around the normal, from horizons searched --radius texels out along --directions
directions (1 = open; flat and sloped planes give 1). cavity: height minus its surroundings
(Gaussian, sigma = radius / 2), curvature: divergence of the normals after that blur; both signed
and mapped to [0, 1] with 0.5 = flat (tanh), dark = concave. Edges wrap unless --clamp.
"""


@bake_app.command("ao", help=AO_HELP)
def bake_ao(
    height: Annotated[Path, typer.Argument(help="Height map image (PNG, TIFF, ...).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output map PNG (grayscale).")],
    radius: Annotated[float, typer.Option(help="Search radius (ao) or scale (cavity, curvature), texels.")],
    depth: Annotated[float, typer.Option(help="Texels per height unit (height 1 = DEPTH texels).")] = 1.0,
    kind: Annotated[ReliefKind, typer.Option(help="Which map to bake.")] = ReliefKind.ao,
    clamp: Annotated[
        bool, typer.Option("--clamp", help="Clamp samples to the edge texel instead of wrapping.")
    ] = False,
    directions: Annotated[int, typer.Option(help="ao: horizon directions (even, >= 4).")] = 16,
    invert: Annotated[
        bool, typer.Option("--invert", help="The input is a depth map (white = deep).")
    ] = False,
    bits: Annotated[Bits, typer.Option(help="Bits per sample of the output PNG.")] = Bits.b8,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as one JSON object.")] = False,
    channel: ChannelOption = HeightChannel.luminance,
) -> None:
    from bumptool.preprocess import occlusion

    with _stderr_progress() as progress:
        report = occlusion.bake_relief_file(
            height, out, kind=kind.value, radius=radius, depth=depth, wrap=not clamp,
            directions=directions, invert=invert, bits=int(bits.value), force=force, notice=_notice,
            channel=channel.value, progress=progress,
        )
    if as_json:
        typer.echo(json.dumps(report))
    else:
        typer.echo(f"wrote {out} ({report['kind']}, {report['width']}x{report['height']}, "
                   f"{report['bits']}-bit; values {report['min']:.3f}..{report['max']:.3f})")


@inspect_app.command("normal")
def inspect_normal(
    normal_map: Annotated[Path, typer.Argument(metavar="MAP", help="Tangent-space normal map.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as one JSON object.")] = False,
) -> None:
    """Guess a normal map's convention (OpenGL or DirectX green) from its curl.

    The slopes of a real height field are curl-free: read with the right convention, a normal
    map's curl is at the rounding-noise level; read with green flipped it is not. Says
    "undecided" when the map is too flat or both readings are equally (non-)integrable.
    """
    from bumptool.preprocess import heightfield

    report = heightfield.inspect_normal_file(normal_map)
    for message in report["notices"]:
        _notice(message)
    if as_json:
        typer.echo(json.dumps(report))
    else:
        typer.echo(f"{normal_map}: {report['guess']} (confidence {report['confidence']:.2f}; RMS "
                   f"curl {report['curl_opengl']:.3g} as OpenGL, {report['curl_directx']:.3g} as "
                   f"DirectX, rounding noise {report['noise']:.2g}): {report['reason']}")


@contextlib.contextmanager
def _stderr_progress():
    """Yield a ``progress(done, total, message)`` callback drawing a rich bar on stderr.

    The bar appears only when stderr is a terminal (never in pipes, logs or ``--json``
    captures), and is removed when the work is done.
    """
    from rich.console import Console

    console = Console(stderr=True)
    if not console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(), TimeElapsedColumn(),
        console=console, transient=True,
    ) as bar:
        task = bar.add_task("working", total=None)

        def update(done: int, total: int, message: str) -> None:
            # Updates come per stage or xatlas batch (a handful): draw each one.
            bar.update(task, completed=done, total=total, description=message, refresh=True)

        yield update


MESH_HELP = (
    "Unwrap UVs (xatlas) where needed, compute MikkTSpace tangents and write a glTF 2.0 GLB."
    "\n\n"
    "Each mesh of a scene stays a separate mesh, with its node transform applied. UVs are "
    "unusable when they are NaN/Inf, all equal, or when 10 % or more of the surface lies on "
    "zero-area UV triangles; fewer degenerate UV triangles are only counted. Normals are kept, "
    "else computed (angle-weighted). Materials and textures are carried over (JPEG stays JPEG); "
    "a TANGENT in the file is kept unless --tangents regenerate or the UVs are unwrapped anew; "
    "a missing texture and material inputs the renderer does not use are listed as notes."
    "\n\n"
    "xatlas runs in a worker process: a crash, or a batch slower than BUMPTOOL_UNWRAP_TIMEOUT "
    "seconds (default 120), is retried on a finer cut of the mesh; BUMPTOOL_UNWRAP_TOTAL_TIMEOUT "
    "(default 600) bounds the whole unwrap. Zero-area faces are left out of xatlas, with a note."
    "\n\n"
    "Draco-compressed GLBs are decoded; meshopt ones and FBX files are refused with how to convert them. "
    "Batches: several MESHes, folders or quoted globs, with -o OUTDIR, write OUTDIR/<stem>.glb each over "
    "--jobs worker processes; a bad file is listed and the others go on (exit 2 if any input was bad)."
)


@bake_app.command("mesh", help=MESH_HELP)
def bake_mesh(
    meshes: Annotated[
        list[Path],
        typer.Argument(metavar="MESH", help="Input meshes: OBJ, PLY, STL, OFF, GLB or glTF; folders or quoted globs.",
                       show_default=False),
    ],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output GLB file; with several inputs, the output folder (OUTDIR/<stem>.glb).")],
    unwrap: Annotated[
        UnwrapMode,
        typer.Option(help="auto: unwrap only when UVs are missing or unusable; always; never."),
    ] = UnwrapMode.auto,
    tangents: Annotated[
        TangentMode,
        typer.Option(help="keep: a TANGENT in the file is used as is (new UVs get MikkTSpace); "
                          "regenerate: always MikkTSpace."),
    ] = TangentMode.keep,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as one JSON object.")] = False,
    jobs: JobsOption = None,
) -> None:
    from bumptool.preprocess import bake, batch

    if batch.is_batch(meshes, out):
        from bumptool.preprocess import meshio  # noqa: F401 - imported once, before the workers fork

        plan = batch.plan_batch(meshes, out, batch.BATCH_MESH_SUFFIXES, batch.mesh_output_name)
        _run_batch(plan, batch.bake_mesh_job, dict(unwrap=unwrap.value, tangents=tangents.value, force=force),
                   jobs, as_json, "meshes")
        return
    with _stderr_progress() as progress:
        report = bake.bake_mesh_file(meshes[0], out, unwrap=unwrap.value, tangents=tangents.value,
                                     force=force, progress=progress)
    if as_json:
        typer.echo(json.dumps(report))
    else:
        typer.echo(bake.format_report(report))


ConfineOption = Annotated[
    bool,
    typer.Option(
        "--confine/--no-confine",
        help="Scene files may only use mesh and texture files inside their own folder tree (the default, "
        "so an untrusted scene cannot render arbitrary files); --no-confine lifts that for a scene you trust.",
    ),
]


# --plugin PATH on render, bench, view and plugins: a plugin module file or package folder
# loaded without packaging (as BUMPTOOL_PLUGIN_PATH does).
PluginOption = Annotated[
    list[Path] | None,
    typer.Option(
        "--plugin",
        help="A technique plugin to load without installing it: a module file or package folder; repeatable (also BUMPTOOL_PLUGIN_PATH).",
        show_default=False,
    ),
]


def _apply_confine(confine: bool) -> None:
    """Set, for this command, whether scene files are confined to their folder (--confine)."""
    from bumptool.render.scene_reader import confine_scene_paths

    confine_scene_paths(confine)


def _use_plugins(paths: list[Path] | None) -> None:
    if paths:
        from bumptool.render.registry import add_plugin_paths

        add_plugin_paths(paths)


VIEW_HELP = f"""Open the interactive viewer on SCENE_OR_MESH (default: the plane, sphere and teapot scene).

move_mode (default): the mouse and keys drive the camera and lights. Hold SPACE for GUI_mode: the cursor is free and drives the panels. The keys (F1 shows them in the window):

{key_help_text()}

Needs a display; without one, use `bumptool render`.
"""


# Options shared by `view`, `render` and `bench`: the relief every object gets, and presets.
ReliefOption = Annotated[
    str | None,
    typer.Option(
        help="DEPTH[,MIDLEVEL]: every object's relief, the surface P + (h - MIDLEVEL) x DEPTH x N "
        "(DEPTH in world units; MIDLEVEL 1 = carved in, 0 = raised out; default: the scene's).",
        show_default=False,
    ),
]
PresetOption = Annotated[
    str | None,
    typer.Option(help="Named technique parameters: 'report' = the source report's literal values.", show_default=False),
]
TextureOption = Annotated[
    list[str] | None,
    typer.Option(
        help="ROLE=PATH (diffuse, height, normal, metallic_roughness, occlusion, emissive) overriding every "
        "object's map; a height map without a normal map gets a normal map derived from it (cached); "
        "normal=PATH:directx for a DirectX-convention (green down) normal map.",
        show_default=False,
    ),
]
ShadingOption = Annotated[
    str | None,
    typer.Option(help="Every object's lighting model: blinn_phong (the report's) or pbr (glTF metallic-roughness: "
                 "GGX, Smith, Schlick); default: the scene's.", show_default=False),
]


@app.command("view", help=VIEW_HELP)
def view(
    scene: Annotated[
        Path | None, typer.Argument(help="Scene TOML or mesh file (OBJ, PLY, GLB, glTF).")
    ] = None,
    size: Annotated[str, typer.Option(help="Window size WIDTHxHEIGHT.")] = "1280x720",
    fps_cap: Annotated[int, typer.Option(help="Frame rate cap (0 = uncapped).", min=0)] = 480,
    vsync: Annotated[bool, typer.Option("--vsync/--no-vsync", help="Wait for vertical sync.")] = False,
    technique: Annotated[
        str | None, typer.Option(help="Draw every object with this technique.")
    ] = None,
    compare: Annotated[
        bool, typer.Option("--compare", help="Start in compare mode (2-6 viewports, one camera).")
    ] = False,
    compare_techniques: Annotated[
        str | None,
        typer.Option(help="Comma-separated techniques for the compare viewports (2-6).", show_default=False),
    ] = None,
    wipe: Annotated[
        str | None,
        typer.Option(help="Start with an A/B wipe: technique A left of a draggable divider, B right of it (A,B).", show_default=False),
    ] = None,
    exit_after: Annotated[
        int | None, typer.Option(help="Quit after N frames.", min=1, show_default=False)
    ] = None,
    screenshot: Annotated[
        Path | None, typer.Option(help="Save the last frame (GUI included) to this PNG (a .png path).")
    ] = None,
    screenshot_dir: Annotated[Path, typer.Option(help="Folder for F12 screenshots.")] = Path("."),
    input_script: Annotated[
        Path | None,
        typer.Option(help="JSON lines of input events, each applied at its frame (see the docs)."),
    ] = None,
    fixed_dt: Annotated[
        float | None,
        typer.Option(
            help="Seconds of simulated time per frame, finite and >= 0 (default 1/60 with --input-script, else real time).",
            show_default=False,
        ),
    ] = None,
    dump_state: Annotated[
        Path | None, typer.Option(help="Write the final viewer state as JSON (panels, camera, lights).")
    ] = None,
    show_help: Annotated[bool, typer.Option("--show-help", help="Start with the F1 key help shown.")] = False,
    hide_gui: Annotated[
        bool, typer.Option("--hide-gui", help="Start with all GUI hidden (panels, overlay, labels); H toggles it.")
    ] = False,
    layout: Annotated[
        Path | None,
        typer.Option(
            help="The panel layout file (Dear ImGui's imgui.ini). Default: imgui.ini in the user's config folder (bumptool/ under XDG_CONFIG_HOME or ~/.config); none with --input-script.",
            show_default=False,
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Let --screenshot and --dump-state replace existing files.")
    ] = False,
    watch: Annotated[
        bool,
        typer.Option(
            "--watch/--no-watch",
            help="Watch the techniques' shader files (and their includes) and recompile on change; F5 recompiles by hand.",
        ),
    ] = True,
    confine: ConfineOption = True,
    relief: ReliefOption = None,
    preset: PresetOption = None,
    shading: ShadingOption = None,
    texture: TextureOption = None,
    plugin: PluginOption = None,
) -> None:
    import math

    from bumptool.cli import options as cli_options
    from bumptool.render import commands
    from bumptool.viewer.app import ViewerOptions, run_viewer
    from bumptool.viewer.layout import default_layout_file

    if fixed_dt is not None and not (math.isfinite(fixed_dt) and fixed_dt >= 0):
        raise BumptoolError(f"--fixed-dt must be a finite number of seconds >= 0, not {fixed_dt}")
    _apply_confine(confine)
    _use_plugins(plugin)

    width, height = cli_options.parse_size(size)
    names = [n.strip() for n in compare_techniques.split(",") if n.strip()] if compare_techniques else None
    if names is not None and not 2 <= len(names) <= 6:
        raise typer.BadParameter("give 2 to 6 techniques", param_hint="--compare-techniques")
    if fixed_dt is None and input_script is not None:
        fixed_dt = 1.0 / 60.0
    textures, normal_convention = cli_options.parse_texture_options(texture or [])
    wipe_pair = None
    if wipe is not None:
        from bumptool.viewer.compare import parse_wipe

        try:
            wipe_pair = parse_wipe(wipe)
        except ValueError as error:
            raise BumptoolError(f"--wipe: {error}") from None
    run_viewer(
        ViewerOptions(
            scene=scene,
            width=width,
            height=height,
            fps_cap=fps_cap,
            vsync=vsync,
            exit_after=exit_after,
            screenshot=screenshot,
            input_script=input_script,
            dump_state=dump_state,
            screenshot_dir=screenshot_dir,
            technique=technique,
            compare=names if names is not None else ([] if compare else None),
            fixed_dt=fixed_dt,
            show_help=show_help,
            force=force,
            relief=cli_options.parse_relief(relief),
            preset=commands.parse_preset(preset),
            shading=commands.parse_shading(shading),
            textures=textures,
            normal_convention=normal_convention,
            wipe=wipe_pair,
            hide_gui=hide_gui,
            watch=watch,
            layout_file=layout if layout is not None else (None if input_script is not None else default_layout_file()),
        )
    )


# --- render / bench / plugins (issue 3) ---


# Options shared by `render` and `bench`.
SamplesOption = Annotated[int, typer.Option(help="MSAA samples (0 = off).")]
AnisotropyOption = Annotated[
    float | None,
    typer.Option(
        help="Anisotropic filtering 0-16, 0 = off (default: the driver's maximum; off on software renderers, as in the viewer).",
        show_default=False,
    ),
]
RENDER_HELP = """Render SCENE_OR_MESH headless through EGL with the viewer's renderer and save a PNG.

SCENE_OR_MESH is a scene file (.toml) or a mesh (OBJ, PLY, GLB, glTF: shown with its own material textures and the default lights); without it, the default plane/sphere/teapot scene. Without --technique every object keeps its own technique; --technique all puts every registered technique side by side in one labelled image (--size is each panel's size; panels in one row unless --columns, 4 pixels apart).

--frames N --json prints one JSON object: technique, size, frames, cpu_ms_median (issuing the draw calls), gpu_ms_median (GL timer queries), frame_ms_median (until the pixels are read back), primitives (generated in the last frame, GL query), gl_renderer, camera and per-object figures. With --technique all it is one object with technique "all" and a "techniques" list holding one such object per technique. On llvmpipe and other software renderers the timer queries are not representative: gpu_ms_median is null there and gpu_ms_note says "n/a (software renderer)"; compare frame_ms. egl_device names the EGL device used (BUMPTOOL_EGL_DEVICE=N picks one; default: a hardware device before Mesa's software one).
"""


@app.command("render", help=RENDER_HELP)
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
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")] = False,
    confine: ConfineOption = True,
    relief: ReliefOption = None,
    preset: PresetOption = None,
    shading: ShadingOption = None,
    plugin: PluginOption = None,
) -> None:
    from bumptool.cli import options as cli_options
    from bumptool.render import commands
    from bumptool.render.registry import default_registry

    _apply_confine(confine)
    _use_plugins(plugin)
    textures, normal_convention = cli_options.parse_texture_options(texture or [])

    request = commands.RenderRequest(
        source=scene,
        technique=technique,
        size=cli_options.parse_size(size),
        camera=cli_options.parse_camera(camera) if camera is not None else None,
        lights=cli_options.parse_lights(light or []),
        params=cli_options.parse_assignments(param or [], "--param"),
        textures=textures,
        normal_convention=normal_convention,
        frames=frames,
        samples=samples,
        columns=columns,
        anisotropy=anisotropy,
        relief=cli_options.parse_relief(relief),
        preset=commands.parse_preset(preset),
        shading=commands.parse_shading(shading),
    )
    if out is None and not as_json:
        raise BumptoolError("give --out FILE.png (or --json for the timings alone)")
    prepared = commands.build_scene(request, default_registry())  # every input checked before GL starts
    if out is not None:
        commands.check_out_path(out, commands.scene_inputs(prepared[0], scene), force)
    with _stderr_progress() as progress:
        outcome = commands.render(
            request, prepared=prepared, progress=progress if technique == commands.ALL else None
        )
    for notice in outcome.notices:
        _notice(notice)
    if out is not None:
        commands.write_image(out, outcome.image)
    if as_json:
        data = outcome.summary(technique == commands.ALL)
        data["out"] = str(out) if out is not None else None
        typer.echo(json.dumps(data))
    else:
        height, width = outcome.image.shape[:2]
        typer.echo(f"wrote {out} ({width}x{height}, {technique or 'scene techniques'})")


def _table_console():
    """A rich console for stdout tables: the terminal's width, or 120 columns in pipes and logs."""
    from rich.console import Console

    console = Console()
    return console if console.is_terminal else Console(width=120)


BENCH_HELP = """Render the scene with every registered technique (or --techniques a,b,...) and compare their timings.

Prints each row's median CPU ms (issuing the draws), GPU ms (GL timer queries, read two frames late so they never stall; n/a on software renderers such as llvmpipe, where they are not representative), frame ms (until the pixels are read back) and its 95th percentile, the primitives of the last frame, and the ratios to the baseline technique and to the floor. The "floor" row is a clear, one full-screen quad with a constant shader and the read-back at the same size. --vs-pyrender adds "pyrender" and "pyrender_normal" rows: the same meshes, maps, lights and camera rendered by pyrender in its own venv (`make peers` creates it). --plot FILE.png draws a bar chart of frame ms per row (ratio to the baseline on each bar) and every frame's time. --rounds R repeats every row's frames R times, interleaved, so a change in the machine's load reaches every row alike. --throughput also draws the frames back to back without read-back (FPS unread: what a window without vsync could reach). --json prints a list with one object per row (the keys of `render --json`, plus cpu_ratio, gpu_ratio, frame_ratio, floor_ratio, baseline, rounds, loadavg; frame_ms_min is the least disturbed frame, fps_throughput the FPS unread). --device N (or BUMPTOOL_EGL_DEVICE) picks the EGL device; by default a hardware one is preferred.
"""


@app.command("bench", help=BENCH_HELP)
def bench_command(
    scene: Annotated[
        Path | None,
        typer.Argument(metavar="SCENE_OR_MESH", help="Scene TOML or mesh file (OBJ, PLY, GLB, glTF).", show_default=False),
    ] = None,
    size: Annotated[str, typer.Option(help="Frame size WIDTHxHEIGHT.")] = "1280x720",
    frames: Annotated[int, typer.Option(help="Timed frames per technique (after one warm-up frame).")] = 10,
    baseline: Annotated[str, typer.Option(help="Technique the ratios are relative to.")] = "basic",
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
    from bumptool.cli import options as cli_options
    from bumptool.render import commands
    from bumptool.render.registry import default_registry

    _apply_confine(confine)
    _use_plugins(plugin)
    textures, normal_convention = cli_options.parse_texture_options(texture or [])
    parsed = cli_options.parse_size(size)
    relief_value, preset = cli_options.parse_relief(relief), commands.parse_preset(preset)
    names = cli_options.parse_techniques(techniques, default_registry())
    if plot is not None:
        commands.check_out_path(plot, commands.scene_inputs(commands.load_source(scene, default_registry()), scene), force)
    progress_bar = contextlib.nullcontext(None) if as_json else _stderr_progress()
    with progress_bar as progress:
        results = commands.bench(
            scene, parsed, frames, baseline=baseline, techniques=names, rounds=rounds, samples=samples, anisotropy=anisotropy, throughput=throughput,
            vs_pyrender=vs_pyrender, device=device, progress=progress, relief=relief_value, preset=preset,
            shading=commands.parse_shading(shading), textures=textures, normal_convention=normal_convention,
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
    console = _table_console()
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


PLUGINS_HELP = """List the technique plugins: distribution, version, the techniques each registered, status, warnings and errors.

--check [NAME...] also compiles and links every technique's program (or only those of the techniques or plugins NAMEd), renders one frame of the default scene with each, warns about parameters whose uniform is not active in the linked program, and exits 2 when anything failed. --json then prints one object: ok, techniques (one result each), plugins.
"""


@app.command("plugins", help=PLUGINS_HELP)
def plugins_command(
    names: Annotated[
        list[str] | None,
        typer.Argument(metavar="NAME", help="With --check: the techniques or plugins to check (default: all).", show_default=False),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list, one object per plugin.")] = False,
    compile_shaders: Annotated[
        bool,
        typer.Option(
            "--compile/--no-compile",
            help="Also compile every technique's shaders on a headless context (shader errors show as failures).",
        ),
    ] = True,
    check: Annotated[
        bool, typer.Option("--check", help="Validate, compile, link and render one frame per technique; exit 2 on any failure.")
    ] = False,
    plugin: PluginOption = None,
) -> None:
    from bumptool.render import commands

    _use_plugins(plugin)
    if names and not check:
        raise typer.BadParameter("NAMEs are for --check", param_hint="NAME")
    if check:
        _plugins_check(names or [], as_json)
        return
    records, notices = commands.plugin_report(compile_shaders)
    for notice in notices:
        _notice(notice)
    if as_json:
        typer.echo(json.dumps(records))
        return
    _print_plugin_table(records)


def _print_plugin_table(records: list[dict]) -> None:
    from rich.table import Table

    table = Table()
    for heading in ("plugin", "distribution", "version", "techniques", "status"):
        table.add_column(heading)
    for record in records:
        status = record["status"] + (f" ({record['disabled_by']})" if record.get("disabled_by") else "")
        table.add_row(
            record["name"], record["distribution"] or "-", record["version"] or "-",
            ", ".join(record["techniques"]) or "-", status,
        )
    console = _table_console()
    console.print(table)
    for record in records:
        for warning in record.get("warnings", []):
            console.print(f"{record['name']}: warning: {warning}", markup=False, highlight=False)
        for error in record["errors"]:
            where = f" at {error['location']}" if error.get("location") else ""
            what = f" (technique {error['technique']})" if error.get("technique") else ""
            console.print(f"{record['name']}{what}: {error['phase']} failed{where}: {error['message']}", markup=False, highlight=False)


def _warning_notice(message, category, filename, lineno, file=None, line=None) -> None:
    """warnings.showwarning for the CLI: a library warning (numpy, Pillow, ...) becomes one
    ``notice:`` line on stderr, without the source file and line Python shows by default."""
    text = " ".join(str(message).split())
    origin = (getattr(category, "__module__", "") or "").split(".")[0]
    where = f" ({category.__name__} from {origin})" if origin and origin != "builtins" else f" ({category.__name__})"
    typer.echo(f"notice: {text}{where}", err=True)


def _interrupted_line() -> str:
    from bumptool.fileio import finished_outputs

    done = finished_outputs()
    if not done:
        return "interrupted; nothing written"
    return f"interrupted; nothing more written (finished before: {', '.join(map(str, done))})"


cache_app = typer.Typer(
    help="The derived-normals cache (normal maps baked from height maps): its size, or clear it.",
    no_args_is_help=True,
)
app.add_typer(cache_app, name="cache")


@cache_app.command("info")
def cache_info(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Show the cache folder, its entries, their size and the cap (BUMPTOOL_CACHE_MAX_MB)."""
    from bumptool.render import cache

    data = cache.info()
    if as_json:
        typer.echo(json.dumps(data))
        return
    typer.echo(f"path: {data['path']}\nentries: {data['entries']}\n"
               f"size: {data['bytes'] / 2**20:.1f} MB ({data['bytes']} bytes)\n"
               f"cap: {data['cap_bytes'] / 2**20:.1f} MB (least recently used entries are removed above it; "
               f"{cache.CAP_ENV} sets it)")


@cache_app.command("clear")
def cache_clear(
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Remove every derived normal map from the cache (they are rebuilt when needed)."""
    from bumptool.render import cache

    data = cache.clear()
    if as_json:
        typer.echo(json.dumps(data))
        return
    typer.echo(f"removed {data['removed']} entries ({data['bytes']} bytes) from {data['path']}")


def _plugins_check(names: list[str], as_json: bool) -> None:
    from bumptool.render import headless
    from bumptool.render.check import check_techniques
    from bumptool.render.registry import default_registry
    from bumptool.render.renderer import make_renderer

    registry = default_registry()
    ctx = headless.create_context()
    renderer = make_renderer(ctx, registry)
    try:
        results = check_techniques(renderer, names)
    finally:
        renderer.release()
        ctx.release()
    failed = [r for r in results if not r.ok]
    if as_json:
        typer.echo(json.dumps({"ok": not failed, "techniques": [r.to_dict() for r in results], "plugins": registry.to_list()}))
    else:
        for result in results:
            head = "ok  " if result.ok else "FAIL"
            detail = f"{result.primitives} primitives" if result.ok else f"{result.phase}: {result.error}"
            typer.echo(f"{head} {result.name} ({result.plugin or 'no plugin'}): {detail}")
            for warning in result.warnings:
                typer.echo(f"     warning: {warning}")
    if failed:
        raise BumptoolError(
            f"plugins --check: {len(failed)} of {len(results)} failed: " + ", ".join(r.name for r in failed)
        )


@app.command("new-technique")
def new_technique_command(
    name: Annotated[
        str,
        typer.Argument(metavar="NAME", help="Technique name (lowercase letters, digits and _, starting with a letter): also the entry point and the package name's tail.", show_default=False),
    ],
    directory: Annotated[
        Path | None, typer.Option("--dir", help="Folder to create the distribution in (default: ./bumptool-NAME).", show_default=False)
    ] = None,
    template: Annotated[
        TemplateName, typer.Option("--from", help="Start from: basic (Blinn-Phong), normal (normal mapping) or parallax (parallax occlusion mapping).")
    ] = TemplateName.basic,
    force: Annotated[bool, typer.Option("--force", help="Write into an existing non-empty folder.")] = False,
) -> None:
    """Write a complete plugin distribution: pyproject (entry point, package-data), module, shaders, a test, a README."""
    from bumptool.scaffold import new_technique

    target = directory if directory is not None else Path(f"bumptool-{name.replace('_', '-')}")
    files = new_technique(name, target, template=template.value, force=force)
    typer.echo(f"wrote {target} ({len(files)} files); try: bumptool render --plugin {files['package']} --technique {name} --out {name}.png")


def main() -> None:
    """Console entry point: run the app, mapping errors to exit codes 2 (user) and 1 (internal).

    Usage errors are Typer's own (exit 2). Without ``--debug`` no traceback is shown, and
    library warnings are one ``notice:`` line each. SIGINT and SIGTERM are alike: temporary
    files are removed, one line says so, and the exit code is 128 + the signal (130, 143).
    """
    from bumptool import interrupts

    interrupts.install()
    debug = "--debug" in sys.argv[1:]
    if not debug:
        import warnings

        warnings.showwarning = _warning_notice
    try:
        app()
    except SystemExit as exit:
        # Typer turns a KeyboardInterrupt (our Interrupted included) into exit code 130.
        signum = interrupts.received()
        # 130: Typer's code for our Interrupted; 0: a signal some library swallowed on the way
        if signum is not None and exit.code in (0, None, 130):
            typer.echo(_interrupted_line(), err=True)
            sys.exit(128 + signum)
        raise
    except interrupts.Interrupted as interrupted:  # one that arrived outside Typer's own handling
        typer.echo(_interrupted_line(), err=True)
        sys.exit(interrupted.exit_code)
    except BumptoolError as error:
        if debug:
            raise
        typer.echo(f"error: {error}", err=True)
        sys.exit(error.exit_code)
    except Exception as error:  # noqa: BLE001 - the last line of defence
        if debug:
            raise
        typer.echo(
            f"internal error: {type(error).__name__}: {error} (run with --debug for the traceback)",
            err=True,
        )
        sys.exit(1)
