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
from typing import Annotated, Optional

import typer

from bumptool import __version__
from bumptool.errors import BumptoolError

app = typer.Typer(
    name="bumptool",
    help="Preprocess 3D assets for bump mapping and compare the classic techniques side by side.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
bake_app = typer.Typer(
    help="Preprocess assets: height map → normal map, mesh → GLB with UVs and tangents.",
    no_args_is_help=True,
)
app.add_typer(bake_app, name="bake")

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


class UnwrapMode(str, enum.Enum):
    auto = "auto"
    always = "always"
    never = "never"


def _notice(message: str) -> None:
    typer.echo(f"notice: {message}", err=True)


NORMAL_HELP = """Bake a tangent-space normal map from a height map.

h in [0, 1] is read from HEIGHT (8- or 16-bit grayscale, or a float TIFF; RGB/RGBA is converted
to luminance with a notice). x runs right along the columns and y runs UP the image (decreasing
row index); derivatives are in height units per texel. The normal is

    n = normalize(-S·∂h/∂x, -S·∂h/∂y, 1),   S = --strength

stored as RGB = n·0.5 + 0.5: the OpenGL / glTF convention (green = +Y up). --convention directx
flips green. Derivatives wrap around the edges (tileable) unless --clamp.
"""


@bake_app.command("normal", help=NORMAL_HELP)
def bake_normal(
    height: Annotated[Path, typer.Argument(help="Height map image (PNG, TIFF, ...).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output normal map PNG.")],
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
) -> None:
    from bumptool.preprocess import normalmap

    result = normalmap.bake_normal_file(
        height,
        out,
        strength=strength,
        filter=filter.value,
        wrap=not clamp,
        convention=convention.value,
        invert=invert,
        bits=int(bits.value),
        blur=blur,
        force=force,
        notice=_notice,
    )
    typer.echo(f"wrote {out} ({result['width']}x{result['height']}, {result['bits']}-bit)")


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
    "else computed (angle-weighted). Materials and textures are carried over."
    "\n\n"
    "xatlas runs in a worker process: a crash, or a batch slower than BUMPTOOL_UNWRAP_TIMEOUT "
    "seconds (default 120), is retried on a finer cut of the mesh."
)


@bake_app.command("mesh", help=MESH_HELP)
def bake_mesh(
    mesh: Annotated[Path, typer.Argument(help="Input mesh: OBJ, PLY, STL, OFF, GLB or glTF.")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output GLB file.")],
    unwrap: Annotated[
        UnwrapMode,
        typer.Option(help="auto: unwrap only when UVs are missing or unusable; always; never."),
    ] = UnwrapMode.auto,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the report as one JSON object.")] = False,
) -> None:
    from bumptool.preprocess import bake

    with _stderr_progress() as progress:
        report = bake.bake_mesh_file(mesh, out, unwrap=unwrap.value, force=force, progress=progress)
    if as_json:
        typer.echo(json.dumps(report))
    else:
        typer.echo(bake.format_report(report))


VIEW_HELP = """Open the interactive viewer on SCENE_OR_MESH (default: the plane, sphere and teapot scene).

move_mode (default): the mouse looks around, W/A/S/D/Q/E move, the scroll wheel zooms, the arrow keys and PAGE_UP/PAGE_DOWN move the selected light, R resets the camera.

Hold SPACE for GUI_mode: the cursor is free and drives the panels. F1 key help, F12 screenshot PNG, ESCAPE quits.

Needs a display; without one, use `bumptool render`.
"""


def _view_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise typer.BadParameter(f"expected WIDTHxHEIGHT such as 1280x720, got {text!r}") from None
    from bumptool.viewer.events import MAX_WINDOW_SIDE

    if not (1 <= width <= MAX_WINDOW_SIDE and 1 <= height <= MAX_WINDOW_SIDE):
        raise typer.BadParameter(f"size out of range: {text!r}")
    return width, height


@app.command("view", help=VIEW_HELP)
def view(
    scene: Annotated[
        Optional[Path], typer.Argument(help="Scene TOML or mesh file (OBJ, PLY, GLB, glTF).")
    ] = None,
    size: Annotated[str, typer.Option(help="Window size WIDTHxHEIGHT.")] = "1280x720",
    fps_cap: Annotated[int, typer.Option(help="Frame rate cap (0 = uncapped).", min=0)] = 480,
    vsync: Annotated[bool, typer.Option("--vsync/--no-vsync", help="Wait for vertical sync.")] = False,
    technique: Annotated[
        Optional[str], typer.Option(help="Draw every object with this technique.")
    ] = None,
    compare: Annotated[
        bool, typer.Option("--compare", help="Start in compare mode (2-6 viewports, one camera).")
    ] = False,
    compare_techniques: Annotated[
        Optional[str],
        typer.Option(help="Comma-separated techniques for the compare viewports (2-6).", show_default=False),
    ] = None,
    wipe: Annotated[
        Optional[str],
        typer.Option(help="Start with an A/B wipe: technique A left of a draggable divider, B right of it (A,B).", show_default=False),
    ] = None,
    exit_after: Annotated[
        Optional[int], typer.Option(help="Quit after N frames.", min=1, show_default=False)
    ] = None,
    screenshot: Annotated[
        Optional[Path], typer.Option(help="Save the last frame (GUI included) to this PNG (a .png path).")
    ] = None,
    screenshot_dir: Annotated[Path, typer.Option(help="Folder for F12 screenshots.")] = Path("."),
    input_script: Annotated[
        Optional[Path],
        typer.Option(help="JSON lines of input events, each applied at its frame (see the docs)."),
    ] = None,
    fixed_dt: Annotated[
        Optional[float],
        typer.Option(
            help="Seconds of simulated time per frame, finite and >= 0 (default 1/60 with --input-script, else real time).",
            show_default=False,
        ),
    ] = None,
    dump_state: Annotated[
        Optional[Path], typer.Option(help="Write the final viewer state as JSON (panels, camera, lights).")
    ] = None,
    show_help: Annotated[bool, typer.Option("--show-help", help="Start with the F1 key help shown.")] = False,
    hide_gui: Annotated[
        bool, typer.Option("--hide-gui", help="Start with all GUI hidden (panels, overlay, labels); H toggles it.")
    ] = False,
    layout: Annotated[
        Optional[Path],
        typer.Option(
            help="The panel layout file (Dear ImGui's imgui.ini). Default: imgui.ini in the user's config folder (bumptool/ under XDG_CONFIG_HOME or ~/.config); none with --input-script.",
            show_default=False,
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Let --screenshot and --dump-state replace existing files.")
    ] = False,
) -> None:
    import math

    from bumptool.viewer import ViewerOptions, run_viewer
    from bumptool.viewer.layout import default_layout_file

    if fixed_dt is not None and not (math.isfinite(fixed_dt) and fixed_dt >= 0):
        raise BumptoolError(f"--fixed-dt must be a finite number of seconds >= 0, not {fixed_dt}")

    width, height = _view_size(size)
    names = [n.strip() for n in compare_techniques.split(",") if n.strip()] if compare_techniques else None
    if names is not None and not 2 <= len(names) <= 6:
        raise typer.BadParameter("give 2 to 6 techniques", param_hint="--compare-techniques")
    if fixed_dt is None and input_script is not None:
        fixed_dt = 1.0 / 60.0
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
            wipe=wipe_pair,
            hide_gui=hide_gui,
            layout_file=layout if layout is not None else (None if input_script is not None else default_layout_file()),
        )
    )


# --- render / bench / plugins (issue 3) ---

# Options shared by `render` and `bench`.
SamplesOption = Annotated[int, typer.Option(help="MSAA samples (0 = off).")]
AnisotropyOption = Annotated[
    Optional[float],
    typer.Option(
        help="Anisotropic filtering 0-16, 0 = off (default: the driver's maximum; off on software renderers, as in the viewer).",
        show_default=False,
    ),
]
RENDER_HELP = """Render SCENE_OR_MESH headless through EGL with the viewer's renderer and save a PNG.

SCENE_OR_MESH is a scene file (.toml) or a mesh (OBJ, PLY, GLB, glTF: shown with its own material textures and the default lights); without it, the default plane/sphere/teapot scene. Without --technique every object keeps its own technique; --technique all puts every registered technique side by side in one labelled image (--size is each panel's size; panels in one row unless --columns, 4 pixels apart).

--frames N --json prints one JSON object: technique, size, frames, cpu_ms_median (issuing the draw calls), gpu_ms_median (GL timer queries), frame_ms_median (until the pixels are read back), primitives (generated in the last frame, GL query), gl_renderer, camera and per-object figures. With --technique all it is one object with technique "all" and a "techniques" list holding one such object per technique. On llvmpipe and other software renderers the timer queries are not representative: compare frame_ms there.
"""


@app.command("render", help=RENDER_HELP)
def render_command(
    scene: Annotated[
        Optional[Path],
        typer.Argument(metavar="SCENE_OR_MESH", help="Scene TOML or mesh file (OBJ, PLY, GLB, glTF).", show_default=False),
    ] = None,
    technique: Annotated[
        Optional[str],
        typer.Option(help="Draw every object with this technique, or 'all' side by side.", show_default=False),
    ] = None,
    out: Annotated[
        Optional[Path], typer.Option("-o", "--out", help="Output PNG (optional with --json).", show_default=False)
    ] = None,
    size: Annotated[str, typer.Option(help="Image (or, with 'all', panel) size WIDTHxHEIGHT.")] = "1280x720",
    camera: Annotated[
        Optional[str],
        typer.Option(
            help="Orbit camera AZIMUTH,ELEVATION,DISTANCE (degrees, scene units) around the scene's centre "
            "(default: the scene's camera, else one framing the whole scene).",
            show_default=False,
        ),
    ] = None,
    light: Annotated[
        Optional[list[str]],
        typer.Option(help="Point light X,Y,Z[,R,G,B[,INTENSITY]]; repeatable; replaces the scene's lights.", show_default=False),
    ] = None,
    param: Annotated[
        Optional[list[str]],
        typer.Option(help="Technique parameter KEY=VALUE; repeatable; checked against the technique's declaration.", show_default=False),
    ] = None,
    texture: Annotated[
        Optional[list[str]],
        typer.Option(
            help="ROLE=PATH (diffuse, height, normal) overriding every object's map; a height map without "
            "a normal map gets a normal map derived from it (cached).",
            show_default=False,
        ),
    ] = None,
    frames: Annotated[int, typer.Option(help="Frames to render (timings are medians; the image is the last).")] = 1,
    samples: SamplesOption = 0,
    columns: Annotated[
        Optional[int], typer.Option(help="With --technique all: panels per row (default: all in one row).", show_default=False)
    ] = None,
    anisotropy: AnisotropyOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the timings as one JSON object.")] = False,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")] = False,
) -> None:
    from bumptool.render import commands
    from bumptool.render.plugins import default_registry

    request = commands.RenderRequest(
        source=scene,
        technique=technique,
        size=commands.parse_size(size),
        camera=commands.parse_camera(camera) if camera is not None else None,
        lights=commands.parse_lights(light or []),
        params=commands.parse_assignments(param or [], "--param"),
        textures=commands.parse_textures(texture or []),
        frames=frames,
        samples=samples,
        columns=columns,
        anisotropy=anisotropy,
    )
    if out is None and not as_json:
        raise BumptoolError("give --out FILE.png (or --json for the timings alone)")
    prepared = commands.build_scene(request, default_registry())  # every input checked before GL starts
    if out is not None:
        commands.check_out_path(out, [scene, *request.textures.values()], force)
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


BENCH_HELP = """Render the scene with every registered technique and compare their timings.

Prints each technique's median CPU ms (issuing the draws), GPU ms (GL timer queries), frame ms (until the pixels are read back), the primitives of the last frame, and each median's ratio to the baseline technique. On llvmpipe and other software renderers the timer queries are not representative: compare frame ms there. --json prints a list with one object per technique (the keys of `render --json`, plus cpu_ratio, gpu_ratio, frame_ratio, baseline).
"""


@app.command("bench", help=BENCH_HELP)
def bench_command(
    scene: Annotated[
        Optional[Path],
        typer.Argument(metavar="SCENE_OR_MESH", help="Scene TOML or mesh file (OBJ, PLY, GLB, glTF).", show_default=False),
    ] = None,
    size: Annotated[str, typer.Option(help="Frame size WIDTHxHEIGHT.")] = "1280x720",
    frames: Annotated[int, typer.Option(help="Timed frames per technique (after one warm-up frame).")] = 10,
    baseline: Annotated[str, typer.Option(help="Technique the ratios are relative to.")] = "basic",
    samples: SamplesOption = 0,
    anisotropy: AnisotropyOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list, one object per technique.")] = False,
) -> None:
    from bumptool.render import commands

    parsed = commands.parse_size(size)
    with _stderr_progress() as progress:
        results = commands.bench(
            scene, parsed, frames, baseline=baseline, samples=samples, anisotropy=anisotropy, progress=progress
        )
    if as_json:
        typer.echo(json.dumps(results))
        return
    from rich.table import Table

    def ms(value) -> str:
        return "-" if value is None else f"{value:.2f}"

    def ratio(value) -> str:
        return "-" if value is None else f"{value:.2f}x"

    from rich import box

    renderer = results[0]["gl_renderer"] if results else "?"
    table = Table(
        title=f"{parsed[0]}x{parsed[1]}, {frames} frame{'s' if frames != 1 else ''}, {renderer}",
        caption=f"medians; x: ratio to {baseline}",
        box=box.SIMPLE_HEAD,
    )
    for heading in ("technique", "CPU ms", "GPU ms", "frame ms", "primitives", "CPU x", "GPU x", "frame x"):
        table.add_column(heading, justify="left" if heading == "technique" else "right", no_wrap=True)
    for entry in results:
        if entry.get("error"):
            table.add_row(entry["technique"], "-", "-", "-", "-", "-", "-", "failed: " + entry["error"].splitlines()[0])
            continue
        table.add_row(
            entry["technique"], ms(entry["cpu_ms_median"]), ms(entry["gpu_ms_median"]), ms(entry["frame_ms_median"]),
            str(entry["primitives"]), ratio(entry["cpu_ratio"]), ratio(entry["gpu_ratio"]), ratio(entry["frame_ratio"]),
        )
    console = _table_console()
    console.print(table)
    note = commands.timing_note(renderer)
    if note:
        console.print(f"note: {note}.")


@app.command("plugins")
def plugins_command(
    as_json: Annotated[bool, typer.Option("--json", help="Print a JSON list, one object per plugin.")] = False,
    compile_shaders: Annotated[
        bool,
        typer.Option(
            "--compile/--no-compile",
            help="Also compile every technique's shaders on a headless context (shader errors show as failures).",
        ),
    ] = True,
) -> None:
    """List the technique plugins: distribution, version, the techniques each registered, status and errors."""
    from bumptool.render import commands

    records, notices = commands.plugin_report(compile_shaders)
    for notice in notices:
        _notice(notice)
    if as_json:
        typer.echo(json.dumps(records))
        return
    from rich.table import Table

    table = Table()
    for heading in ("plugin", "distribution", "version", "techniques", "status"):
        table.add_column(heading)
    for record in records:
        table.add_row(
            record["name"], record["distribution"] or "-", record["version"] or "-",
            ", ".join(record["techniques"]) or "-", record["status"],
        )
    console = _table_console()
    console.print(table)
    for record in records:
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
        if signum is not None and exit.code == 130:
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
