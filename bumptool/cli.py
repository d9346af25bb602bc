"""The ``bumptool`` command line: thin Typer commands over the library functions.

Heavy modules (GL, xatlas, trimesh, scikit-image) are imported inside the commands that need
them, so ``bumptool --help`` and ``bumptool --version`` start instantly.
"""

from __future__ import annotations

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
        bool, typer.Option("--clamp", help="Clamp at the edges instead of wrapping (not tileable).")
    ] = False,
    convention: Annotated[
        Convention, typer.Option(help="opengl: green = +Y up; directx: green flipped.")
    ] = Convention.opengl,
    invert: Annotated[
        bool, typer.Option("--invert", help="The input is a depth map (white = deep).")
    ] = False,
    bits: Annotated[Bits, typer.Option(help="Bits per channel of the output PNG.")] = Bits.b8,
    blur: Annotated[
        float, typer.Option(help="Gaussian pre-filter sigma in texels (0 = off).", min=0.0)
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


@bake_app.command("mesh")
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
    """Unwrap UVs (xatlas) where needed, compute MikkTSpace tangents and write a glTF 2.0 GLB."""
    from bumptool.preprocess import bake

    report = bake.bake_mesh_file(mesh, out, unwrap=unwrap.value, force=force, progress=not as_json)
    if as_json:
        typer.echo(json.dumps(report))
    else:
        typer.echo(bake.format_report(report))


def main() -> None:
    """Console entry point: run the app, mapping errors to exit codes 2 (user) and 1 (internal).

    Usage errors are Typer's own (exit 2). Without ``--debug`` no traceback is shown.
    """
    debug = "--debug" in sys.argv[1:]
    try:
        app()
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
