"""The scene as plain data: objects, lights, camera and the global Blinn-Phong constants.

Everything here is a dataclass the viewer may edit in place between frames; the renderer reads
it on every draw (and caches the GPU resources it derives). Scene files (TOML, data only) and
mesh files are read into this model by :mod:`bumptool.render.scene_reader`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError, check_choice
from bumptool.render.camera import Camera, OrbitCamera
from bumptool.render.technique import Param

MAX_LIGHTS = 8  # the shader library's MAX_LIGHTS
BUILTIN_MESHES = ("plane", "sphere", "teapot")
TEXTURE_ROLES = ("diffuse", "height", "normal", "metallic_roughness", "occlusion", "emissive")
# Lighting models of the shared library (lib/lights.glsl): the report's Blinn-Phong (the
# default) and glTF metallic-roughness PBR (lib/pbr.glsl). The index is the uniform u_shading.
SHADING_MODELS = ("blinn_phong", "pbr")
# The technique of an object that names none (and of a mesh file's object whose material has no
# normal map); a mesh file's object whose material has a normal map gets MAPPED_TECHNIQUE.
DEFAULT_TECHNIQUE = "basic"
DEFAULT_BACKGROUND = (0.08, 0.09, 0.11)  # linear RGB
MAPPED_TECHNIQUE = "normal"
# The relief every technique shows by default (lib/relief.glsl): depth D in world units and the
# midlevel m (1: the mesh is the top of the relief, carved in).
DEFAULT_RELIEF_DEPTH = 0.04
DEFAULT_RELIEF_MIDLEVEL = 1.0


@dataclass
class Light:
    """A point light in world space; attenuation = (constant, linear, quadratic)."""

    position: tuple[float, float, float] = (2.0, 3.0, 3.0)
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    attenuation: tuple[float, float, float] = (1.0, 0.045, 0.0075)

    def copy(self, **changes: Any) -> Light:
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return {
            "position": list(self.position),
            "colour": list(self.colour),
            "intensity": self.intensity,
            "attenuation": list(self.attenuation),
        }


# The scene's "Blinn-Phong parameters", declared like technique parameters so the viewer can
# build the panel from them (uniform u_<name>).
LIGHTING_PARAMS: tuple[Param, ...] = (
    Param("ambient", "float", 0.12, min=0.0, max=1.0, step=0.01, label="Ambient", group="Blinn-Phong"),
    Param("ambient_colour", "colour", (1.0, 1.0, 1.0), label="Ambient colour", group="Blinn-Phong"),
    Param("diffuse", "float", 1.0, min=0.0, max=2.0, step=0.01, label="Diffuse", group="Blinn-Phong"),
    Param("specular", "float", 0.35, min=0.0, max=2.0, step=0.01, label="Specular", group="Blinn-Phong"),
    Param("specular_colour", "colour", (1.0, 1.0, 1.0), label="Specular colour", group="Blinn-Phong"),
    Param("shininess", "float", 32.0, min=1.0, max=512.0, step=1.0, label="Shininess", group="Blinn-Phong"),
    Param("exposure", "float", 1.0, min=0.0, max=8.0, step=0.01, label="Exposure", group="Blinn-Phong",
          help="Multiplies the linear lit colour before the tone map and the sRGB encoding."),
    Param("tone_map", "bool", True, label="Tone map", group="Blinn-Phong",
          help="Roll bright values off towards white (identity below 0.6 linear); off: clip."),
)
_LIGHTING_DEFAULTS: dict[str, Any] = {param.name: param.default for param in LIGHTING_PARAMS}
# Each constant's uniform: u_<name>, but the two colours keep the GLSL host contract's spelling
# (bumptool.render.contract: u_ambient_color, u_specular_color), which plugins may read.
LIGHTING_UNIFORMS: dict[str, str] = {
    **{param.name: param.uniform for param in LIGHTING_PARAMS},
    "ambient_colour": "u_ambient_color",
    "specular_colour": "u_specular_color",
}


@dataclass
class Lighting:
    """Global Blinn-Phong constants; their defaults, ranges and labels are declared once, in :data:`LIGHTING_PARAMS`."""

    ambient: float = _LIGHTING_DEFAULTS["ambient"]
    ambient_colour: tuple[float, float, float] = _LIGHTING_DEFAULTS["ambient_colour"]
    diffuse: float = _LIGHTING_DEFAULTS["diffuse"]
    specular: float = _LIGHTING_DEFAULTS["specular"]
    specular_colour: tuple[float, float, float] = _LIGHTING_DEFAULTS["specular_colour"]
    shininess: float = _LIGHTING_DEFAULTS["shininess"]
    exposure: float = _LIGHTING_DEFAULTS["exposure"]
    tone_map: bool = _LIGHTING_DEFAULTS["tone_map"]

    def to_dict(self) -> dict:
        return {p.name: (list(getattr(self, p.name)) if p.type == "colour" else getattr(self, p.name)) for p in LIGHTING_PARAMS}


@dataclass
class Transform:
    """Translation, rotation (Euler degrees, applied X then Y then Z) and scale (x, y, z)."""

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def matrix(self) -> np.ndarray:
        """(4, 4) float64 model matrix T @ Rz @ Ry @ Rx @ S."""
        rx, ry, rz = (math.radians(a) for a in self.rotation)
        cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
        r_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        r_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        r_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        m = np.identity(4)
        m[:3, :3] = r_z @ r_y @ r_x @ np.diag(self.scale)
        m[:3, 3] = self.position
        return m

    def to_dict(self) -> dict:
        return {"position": list(self.position), "rotation": list(self.rotation), "scale": list(self.scale)}


@dataclass
class SceneObject:
    """One drawable object.

    ``mesh``: a built-in name (``plane``, ``sphere``, ``teapot``), a mesh file path (its first
    mesh, or ``mesh_index``), or a :class:`~bumptool.preprocess.mesh.MeshData`.
    ``texture_set``: a name from ``bumptool.preprocess.textures.TEXTURE_SETS`` giving all three
    maps; ``textures``: role (diffuse/height/normal) → file path or image array, overriding the
    set. A normal map from the set is only used with the set's own height map: an explicit height
    without an explicit normal gets a normal map derived from it (cached).
    ``params``: technique parameter values (names unknown to the current technique are kept, so
    switching technique keeps shared settings such as ``height_scale``, and are ignored).
    """

    name: str
    mesh: Any = "sphere"
    mesh_index: int = 0
    transform: Transform = field(default_factory=Transform)
    texture_set: str | None = None
    textures: dict[str, Any] = field(default_factory=dict)
    repetitions: tuple[float, float] = (1.0, 1.0)
    technique: str = DEFAULT_TECHNIQUE
    params: dict[str, Any] = field(default_factory=dict)
    debug_view: str = "none"
    normal_strength: float | None = None  # bake strength of derived normal maps; None = their steepest slope at 45 degrees
    visible: bool = True
    relief_depth: float = DEFAULT_RELIEF_DEPTH  # D: world units (the surface P + (h - m) D N)
    relief_midlevel: float = DEFAULT_RELIEF_MIDLEVEL  # m in [0, 1]
    # material (lib/material.glsl, lib/pbr.glsl): linear factors multiplying the maps, as glTF
    base_color_factor: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    metallic_factor: float = 0.0
    roughness_factor: float = 0.5
    occlusion_strength: float = 1.0
    emissive_factor: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shading: str | None = None  # a SHADING_MODELS name; None = the scene's
    normal_convention: str = "opengl"  # of a given normal map (derived and texture-set maps are opengl)

    def copy(self, **changes: Any) -> SceneObject:
        return replace(self, **changes)


@dataclass
class Scene:
    """Objects, up to :data:`MAX_LIGHTS` lights, a camera (None = frame everything) and lighting."""

    objects: list[SceneObject] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)
    camera: OrbitCamera | Camera | None = None
    lighting: Lighting = field(default_factory=Lighting)
    background: tuple[float, float, float] = DEFAULT_BACKGROUND
    source: Path | None = None
    shading: str = "blinn_phong"  # the objects' default lighting model (SHADING_MODELS)
    notices: list[str] = field(default_factory=list)  # what loading it had to say (missing maps, ...)

    def copy(self) -> Scene:
        """A copy whose lists, objects and lights can be changed without touching this one."""
        return replace(
            self,
            objects=[o.copy(params=dict(o.params), textures=dict(o.textures)) for o in self.objects],
            lights=[light.copy() for light in self.lights],
            camera=self.camera.copy() if self.camera is not None else None,
            lighting=replace(self.lighting),
        )

    def object(self, name: str) -> SceneObject:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(name)

    def shading_of(self, obj: SceneObject) -> str:
        """The lighting model ``obj`` is drawn with: its own, else the scene's."""
        return obj.shading or self.shading


def set_shading(scene: Scene, shading: str) -> None:
    """Draw every object with the lighting model ``shading`` (``--shading``)."""
    check_choice("shading", shading, SHADING_MODELS)
    scene.shading = shading
    for obj in scene.objects:
        obj.shading = None


def default_lights() -> list[Light]:
    return [
        Light(position=(-3.0, 3.0, 4.0), colour=(1.0, 0.96, 0.9), intensity=1.5),
        Light(position=(3.5, 2.0, 3.0), colour=(0.85, 0.9, 1.0), intensity=1.0),
    ]


def default_scene() -> Scene:
    """The plane, the UV sphere and the Utah teapot side by side, textured, with two lights."""
    return Scene(
        objects=[
            SceneObject(
                name="plane",
                mesh="plane",
                transform=Transform(position=(-2.6, 0.0, 0.0), rotation=(60.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)),
                texture_set="bricks",
                repetitions=(2.0, 2.0),
                technique="parallax",
            ),
            SceneObject(
                name="sphere",
                mesh="sphere",
                transform=Transform(position=(0.0, 0.0, 0.0)),
                texture_set="cobblestones",
                repetitions=(4.0, 2.0),
                technique="normal",
            ),
            SceneObject(
                name="teapot",
                mesh="teapot",
                transform=Transform(position=(2.6, -0.5, 0.0)),
                texture_set="tiles",
                repetitions=(2.0, 2.0),
                technique="blinn_bump",
            ),
        ],
        lights=default_lights(),
        camera=None,
    )


# ---------------------------------------------------------------------------------------------
# Relief and presets


def check_relief(depth: float, midlevel: float) -> tuple[float, float]:
    """(depth, midlevel) checked: a finite depth >= 0 and a midlevel in [0, 1]; ValueError otherwise."""
    depth, midlevel = float(depth), float(midlevel)
    if not math.isfinite(depth) or depth < 0.0:
        raise ValueError(f"the relief depth must be a number >= 0, got {depth:g}")
    if not math.isfinite(midlevel) or not 0.0 <= midlevel <= 1.0:
        raise ValueError(f"the midlevel must lie in [0, 1], got {midlevel:g}")
    return depth, midlevel


def set_relief(scene: Scene, depth: float, midlevel: float | None = None) -> None:
    """Give every object the relief depth (and midlevel, when given)."""
    depth, checked = check_relief(depth, DEFAULT_RELIEF_MIDLEVEL if midlevel is None else midlevel)
    for obj in scene.objects:
        obj.relief_depth = depth
        if midlevel is not None:
            obj.relief_midlevel = checked


# Named sets of technique parameters. "report": the literal values of the source report
# (../shared/seed/bump_mapping_report.txt) and of bumptool before the shared relief: Blinn's
# scale 100 on differences one texel apart ("1 / texture size"), the 5 000 / 500 000 triangle
# budget, and the values bumptool used where the report gives none (POM 8-32 layers, a relief of
# 0.04 world units carved in by parallax and raised out by displacement, normal maps as baked).
# Keys are parameter names; each technique takes those it declares (explicit params win).
PRESETS: dict[str, dict[str, Any]] = {
    "report": {
        "offset": 0.0,
        "scale": 100.0,
        "strength": 1.0,
        "height_scale": 0.04,
        "midlevel": 0.0,
        "min_layers": 8,
        "max_layers": 32,
        "min_triangles": 5000,
        "max_triangles": 500_000,
        "lod_near": 2.0,
        "lod_far": 20.0,
        "lod_mode": "distance",  # the report's LOD: levels by camera distance, every patch drawn
        "cull_patches": False,
    },
}


def apply_preset(scene: Scene, name: str) -> None:
    """Set a preset's parameters on every object, under the object's own explicit params."""
    if name not in PRESETS:
        raise InputError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})")
    for obj in scene.objects:
        obj.params = {**PRESETS[name], **obj.params}
