"""The CLI's options: the choice enums (generated from the library's tuples of names), the
``Annotated`` option declarations more than one command shares, and the option strings parsed
(``--size WxH``, ``--camera``, ``--light``, ``--relief``, ``--param``, ``--texture``,
``--techniques``, ``--preset``, ``--shading``). Every parse error names its flag (an InputError,
which the CLI turns into one line and exit code 2). The library (:mod:`bumptool.render.commands`)
and the viewer take the parsed values; neither imports this module.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from bumptool.render.scene import Light

from bumptool import scaffold
from bumptool.errors import InputError
from bumptool.preprocess import choices


def str_enum(name: str, values: Iterable[object]) -> type[enum.Enum]:
    """A ``str`` Enum named ``name`` whose members are ``values`` (as strings; each member's name
    is its value): Typer's choices for an option, generated from the library's names."""
    return enum.Enum(name, {str(value): str(value) for value in values}, type=str)  # type: ignore[return-value]


# The choices of the bake commands and of new-technique, each the library's own names.
FilterName = str_enum("FilterName", choices.FILTERS)
IntegrationFilter = str_enum("IntegrationFilter", choices.INTEGRATION_FILTERS)  # bake height's --filter
Convention = str_enum("Convention", choices.CONVENTIONS)
Bits = str_enum("Bits", choices.BITS)
HeightChannel = str_enum("HeightChannel", choices.HEIGHT_CHANNELS)
ReliefKind = str_enum("ReliefKind", choices.RELIEF_KINDS)
UnwrapMode = str_enum("UnwrapMode", choices.UNWRAP_MODES)
TangentMode = str_enum("TangentMode", choices.TANGENT_MODES)
OutFormat = str_enum("OutFormat", choices.NORMAL_FORMATS)
TemplateName = str_enum("TemplateName", scaffold.TEMPLATES)


# ------------------------------------------------------------------- shared option declarations
ForceOption = Annotated[bool, typer.Option("--force", help="Overwrite an existing output.")]
ReportJsonOption = Annotated[bool, typer.Option("--json", help="Print the report as one JSON object.")]
# The bake commands' height and normal map readings.
ConventionOption = Annotated[Convention, typer.Option(help="opengl: green = +Y up; directx: green flipped.")]
InvertOption = Annotated[bool, typer.Option("--invert", help="The input is a depth map (white = deep).")]
ChannelOption = Annotated[
    HeightChannel,
    typer.Option(help="Take the height from one channel (heights are often packed in alpha), or the luminance."),
]
JobsOption = Annotated[
    int | None,
    typer.Option("--jobs", "-j", min=1, help="Batches: worker processes (default: the CPU count).", show_default=False),
]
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
# Options shared by `render` and `bench`.
SamplesOption = Annotated[int, typer.Option(help="MSAA samples (0 = off).")]
AnisotropyOption = Annotated[
    float | None,
    typer.Option(
        help="Anisotropic filtering 0-16, 0 = off (default: the driver's maximum; off on software renderers, as in the viewer).",
        show_default=False,
    ),
]


def apply_confine(confine: bool) -> None:
    """Set, for this command, whether scene files are confined to their folder (--confine)."""
    from bumptool.render.scene_reader import confine_scene_paths

    confine_scene_paths(confine)


def use_plugins(paths: list[Path] | None) -> None:
    """Load the --plugin paths (before the registry is first built)."""
    if paths:
        from bumptool.render.registry import add_plugin_paths

        add_plugin_paths(paths)


# ----------------------------------------------------------------------------- option strings
def _numbers(text: str, option: str, counts: Sequence[int], form: str) -> list[float]:
    parts = [part.strip() for part in str(text).split(",")]
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) not in counts or not all(math.isfinite(v) for v in values):
        raise InputError(f"{option}: expected {form}, got {text!r}")
    return values


def parse_size(text: str, option: str = "--size") -> tuple[int, int]:
    """``"WxH"`` → (w, h), each in 1..:data:`bumptool.render.commands.MAX_SIDE`."""
    from bumptool.render.commands import MAX_SIDE

    parts = str(text).strip().lower().split("x")
    try:
        width, height = (int(part) for part in parts)
    except ValueError:
        raise InputError(f"{option}: expected WIDTHxHEIGHT such as 1280x720, got {text!r}") from None
    if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
        raise InputError(f"{option}: width and height must lie in 1..{MAX_SIDE}, got {text!r}")
    return width, height


def parse_camera(text: str) -> tuple[float, float, float]:
    """``"AZ,EL,DIST"`` → (azimuth°, elevation° in [-90, 90], distance > 0)."""
    azimuth, elevation, distance = _numbers(text, "--camera", (3,), "AZIMUTH,ELEVATION,DISTANCE such as 30,20,6")
    if not -90.0 <= elevation <= 90.0:
        raise InputError(f"--camera: elevation must lie in [-90, 90] degrees, got {elevation:g}")
    if distance <= 0.0:
        raise InputError(f"--camera: distance must be > 0, got {distance:g}")
    return azimuth, elevation, distance


def parse_light(text: str) -> Light:
    """``"X,Y,Z[,R,G,B[,INTENSITY]]"`` → a :class:`Light` (colour and intensity >= 0)."""
    from bumptool.render.scene import Light

    values = _numbers(text, "--light", (3, 6, 7), "X,Y,Z or X,Y,Z,R,G,B or X,Y,Z,R,G,B,INTENSITY")
    default = Light()
    colour = tuple(values[3:6]) if len(values) >= 6 else default.colour
    intensity = values[6] if len(values) == 7 else default.intensity
    if min(colour) < 0.0 or intensity < 0.0:
        raise InputError(f"--light: colour and intensity must be >= 0, got {text!r}")
    return Light(position=tuple(values[:3]), colour=colour, intensity=intensity)


def parse_lights(items: Iterable[str]) -> list[Light] | None:
    """Every ``--light`` (None when none was given: keep the scene's lights)."""
    from bumptool.render.scene import MAX_LIGHTS

    lights = [parse_light(item) for item in items]
    if len(lights) > MAX_LIGHTS:
        raise InputError(f"--light: at most {MAX_LIGHTS} lights, got {len(lights)}")
    return lights or None


def parse_relief(text: str | None) -> tuple[float, float | None] | None:
    """``"DEPTH[,MIDLEVEL]"`` → (depth >= 0 in world units, midlevel in [0, 1] or None); None → None."""
    if text is None:
        return None
    from bumptool.render.scene import DEFAULT_RELIEF_MIDLEVEL, check_relief

    values = _numbers(text, "--relief", (1, 2), "DEPTH or DEPTH,MIDLEVEL such as 0.05 or 0.05,0.5")
    try:
        check_relief(values[0], values[1] if len(values) == 2 else DEFAULT_RELIEF_MIDLEVEL)
    except ValueError as error:
        raise InputError(f"--relief: {error}") from None
    return values[0], (values[1] if len(values) == 2 else None)


def parse_assignments(items: Iterable[str], option: str) -> dict[str, str]:
    """``KEY=VALUE`` strings → {key: value} (the last one wins)."""
    result: dict[str, str] = {}
    for item in items:
        key, sep, value = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"{option}: expected KEY=VALUE, got {item!r}")
        result[key] = value.strip()
    return result


def parse_texture_options(items: Iterable[str]) -> tuple[dict[str, Path], str | None]:
    """``ROLE=PATH`` strings → ({role: existing file}, the normal map's convention or None). A
    normal map's path may end in ``:directx`` or ``:opengl``, how it stores green (a path that
    itself ends so and exists is taken as the path)."""
    from bumptool.fileio import check_input_file
    from bumptool.preprocess.choices import CONVENTIONS
    from bumptool.render.scene import TEXTURE_ROLES

    textures: dict[str, Path] = {}
    convention: str | None = None
    for role, value in parse_assignments(items, "--texture").items():
        if role not in TEXTURE_ROLES:
            raise InputError(f"--texture: unknown role {role!r} (known: {', '.join(TEXTURE_ROLES)})")
        head, sep, tail = value.rpartition(":")
        if sep and tail.lower() in CONVENTIONS and not Path(value).expanduser().is_file():
            if role != "normal":
                raise InputError(f"--texture {role}=...:{tail}: a convention is given for normal maps only")
            value, convention = head, tail.lower()
        if not value:
            raise InputError(f"--texture {role}=: no path given")
        textures[role] = check_input_file(Path(value).expanduser())
    return textures, convention


def parse_techniques(text: str | None, registry) -> list[str] | None:
    """``--techniques a,b,...`` → registered names in the given order (None: every one)."""
    if text is None:
        return None
    names = [part.strip() for part in str(text).split(",") if part.strip()]
    if not names:
        raise InputError(f"--techniques: expected NAME,NAME,... (known: {', '.join(registry.names())}), got {text!r}")
    for name in names:
        if name not in registry.names():
            raise InputError(f"--techniques: unknown technique {name!r} (known: {', '.join(registry.names())})")
    return list(dict.fromkeys(names))


def _choice(name: str | None, known: Sequence[str], option: str, what: str) -> str | None:
    from bumptool.errors import check_choice

    if name is None:
        return None
    try:
        check_choice(what, name, tuple(known))
        return name
    except ValueError as error:
        raise InputError(f"{option}: {error}") from None


def parse_preset(name: str | None) -> str | None:
    """``--preset NAME``: a name of :data:`bumptool.render.scene.PRESETS` (None → None)."""
    from bumptool.render.scene import PRESETS

    return _choice(name, tuple(PRESETS), "--preset", "preset")


def parse_shading(name: str | None) -> str | None:
    """``--shading NAME``: a lighting model of :data:`bumptool.render.scene.SHADING_MODELS` (None → None)."""
    from bumptool.render.scene import SHADING_MODELS

    return _choice(name, SHADING_MODELS, "--shading", "lighting model")
