"""The preprocessing commands: ``bake normal|height|ao|mesh`` (one file or a batch) and
``inspect normal``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from bumptool.cli.options import (
    Bits,
    ChannelOption,
    Convention,
    ConventionOption,
    FilterName,
    ForceOption,
    HeightChannel,
    IntegrationFilter,
    InvertOption,
    JobsOption,
    OutFormat,
    ReliefKind,
    ReportJsonOption,
    TangentMode,
    UnwrapMode,
)
from bumptool.cli.output import batch_progress, echo_data, notice, stderr_progress

bake_app = typer.Typer(
    help="Preprocess assets: height map → normal (or AO, cavity, curvature) map, normal map → height map, mesh → GLB with UVs and tangents.",
    no_args_is_help=True,
)
inspect_app = typer.Typer(help="Inspect assets: guess a normal map's convention.", no_args_is_help=True)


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
    convention: ConventionOption = Convention.opengl,
    invert: InvertOption = False,
    bits: Annotated[Bits, typer.Option(help="Bits per channel of the output PNG.")] = Bits["8"],
    blur: Annotated[
        float,
        typer.Option(
            help="Gaussian pre-filter sigma in texels, applied to the height (wraps when tiling; 0 = off).",
            min=0.0,
        ),
    ] = 0.0,
    force: ForceOption = False,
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
    result = normalmap.bake_normal_file(heights[0], out, notice=notice, **options)
    echo_data(result, as_json, lambda: f"wrote {out} ({result['width']}x{result['height']}, {result['bits']}-bit)")


def _run_batch(plan, work, options: dict, jobs: int | None, as_json: bool, what: str,
               threads: bool = False) -> None:
    """Run a batch plan (bumptool.preprocess.batch): one progress bar unless --json, each
    failure one ``error:`` line on stderr, notices per file, a summary line; exit 2 if any input
    was bad, 1 if any job failed internally."""
    import time

    from bumptool.preprocess import batch

    start = time.perf_counter()
    with batch_progress(not as_json) as progress:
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
    convention: ConventionOption = Convention.opengl,
    clamp: Annotated[
        bool, typer.Option("--clamp", help="The map does not tile: integrate without wrapping.")
    ] = False,
    filter: Annotated[
        IntegrationFilter, typer.Option(help="The derivative the map was baked with (spectral: ideal).")
    ] = IntegrationFilter.spectral,
    bits: Annotated[Bits, typer.Option(help="Bits per sample of the output PNG.")] = Bits["16"],
    force: ForceOption = False,
    as_json: ReportJsonOption = False,
) -> None:
    from bumptool.preprocess import heightfield

    report = heightfield.bake_height_file(
        normal, out, strength=strength, convention=convention.value, wrap=not clamp,
        filter=filter.value, bits=int(bits.value), force=force, notice=notice,
    )
    echo_data(report, as_json, lambda: f"wrote {out} ({report['width']}x{report['height']}, {report['bits']}-bit; "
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
    invert: InvertOption = False,
    bits: Annotated[Bits, typer.Option(help="Bits per sample of the output PNG.")] = Bits["8"],
    force: ForceOption = False,
    as_json: ReportJsonOption = False,
    channel: ChannelOption = HeightChannel.luminance,
) -> None:
    from bumptool.preprocess import occlusion

    with stderr_progress() as progress:
        report = occlusion.bake_relief_file(
            height, out, kind=kind.value, radius=radius, depth=depth, wrap=not clamp,
            directions=directions, invert=invert, bits=int(bits.value), force=force, notice=notice,
            channel=channel.value, progress=progress,
        )
    echo_data(report, as_json, lambda: f"wrote {out} ({report['kind']}, {report['width']}x{report['height']}, "
              f"{report['bits']}-bit; values {report['min']:.3f}..{report['max']:.3f})")


@inspect_app.command("normal")
def inspect_normal(
    normal_map: Annotated[Path, typer.Argument(metavar="MAP", help="Tangent-space normal map.")],
    as_json: ReportJsonOption = False,
) -> None:
    """Guess a normal map's convention (OpenGL or DirectX green) from its curl.

    The slopes of a real height field are curl-free: read with the right convention, a normal
    map's curl is at the rounding-noise level; read with green flipped it is not. Says
    "undecided" when the map is too flat or both readings are equally (non-)integrable.
    """
    from bumptool.preprocess import heightfield

    report = heightfield.inspect_normal_file(normal_map)
    for message in report["notices"]:
        notice(message)
    echo_data(report, as_json, lambda: f"{normal_map}: {report['guess']} (confidence {report['confidence']:.2f}; RMS "
              f"curl {report['curl_opengl']:.3g} as OpenGL, {report['curl_directx']:.3g} as "
              f"DirectX, rounding noise {report['noise']:.2g}): {report['reason']}")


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
    force: ForceOption = False,
    as_json: ReportJsonOption = False,
    jobs: JobsOption = None,
) -> None:
    from bumptool.preprocess import bake, batch

    if batch.is_batch(meshes, out):
        from bumptool.preprocess import meshio  # noqa: F401 - imported once, before the workers fork

        plan = batch.plan_batch(meshes, out, batch.BATCH_MESH_SUFFIXES, batch.mesh_output_name)
        _run_batch(plan, batch.bake_mesh_job, dict(unwrap=unwrap.value, tangents=tangents.value, force=force),
                   jobs, as_json, "meshes")
        return
    with stderr_progress() as progress:
        report = bake.bake_mesh_file(meshes[0], out, unwrap=unwrap.value, tangents=tangents.value,
                                     force=force, progress=progress)
    echo_data(report, as_json, lambda: bake.format_report(report))
