"""``bumptool view``: the interactive viewer's options parsed and handed to it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from bumptool.cli.options import (
    ConfineOption,
    PluginOption,
    PresetOption,
    ReliefOption,
    ShadingOption,
    TextureOption,
    apply_confine,
    parse_preset,
    parse_relief,
    parse_shading,
    parse_size,
    parse_texture_options,
    use_plugins,
)
from bumptool.errors import BumptoolError, check_number
from bumptool.viewer.keys import key_help_text

view_app = typer.Typer()

VIEW_HELP = f"""Open the interactive viewer on SCENE_OR_MESH (default: the plane, sphere and teapot scene).

move_mode (default): the mouse and keys drive the camera and lights. Hold SPACE for GUI_mode: the cursor is free and drives the panels. The keys (F1 shows them in the window):

{key_help_text()}

Needs a display; without one, use `bumptool render`.
"""


@view_app.command("view", help=VIEW_HELP)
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

    from bumptool.viewer.app import ViewerOptions, run_viewer
    from bumptool.viewer.layout import default_layout_file

    if fixed_dt is not None:
        check_number("--fixed-dt", fixed_dt, at_least=0, what="number of seconds", error=BumptoolError)
    apply_confine(confine)
    use_plugins(plugin)

    width, height = parse_size(size)
    names = [n.strip() for n in compare_techniques.split(",") if n.strip()] if compare_techniques else None
    if names is not None and not 2 <= len(names) <= 6:
        raise typer.BadParameter("give 2 to 6 techniques", param_hint="--compare-techniques")
    if fixed_dt is None and input_script is not None:
        fixed_dt = 1.0 / 60.0
    textures, normal_convention = parse_texture_options(texture or [])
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
            relief=parse_relief(relief),
            preset=parse_preset(preset),
            shading=parse_shading(shading),
            textures=textures,
            normal_convention=normal_convention,
            wipe=wipe_pair,
            hide_gui=hide_gui,
            watch=watch,
            layout_file=layout if layout is not None else (None if input_script is not None else default_layout_file()),
        )
    )
