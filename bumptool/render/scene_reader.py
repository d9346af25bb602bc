"""Reading a scene: TOML scene files (data only) and mesh files, into :mod:`bumptool.render.scene`'s model.

A scene file's paths are confined to its folder unless the caller lifts that
(:func:`confine_scene_paths`, the CLI's ``--no-confine``); a mesh file becomes a scene of
every mesh it holds, each with its own material. The viewer writes scene files back (:mod:`bumptool.viewer.scene_file`).
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError
from bumptool.preprocess.choices import CONVENTIONS
from bumptool.preprocess.meshio import MESH_SUFFIXES
from bumptool.render.camera import Camera, OrbitCamera
from bumptool.render.scene import (
    BUILTIN_MESHES,
    DEFAULT_BACKGROUND,
    DEFAULT_RELIEF_DEPTH,
    DEFAULT_RELIEF_MIDLEVEL,
    DEFAULT_TECHNIQUE,
    LIGHTING_PARAMS,
    MAPPED_TECHNIQUE,
    MAX_LIGHTS,
    PRESETS,
    SHADING_MODELS,
    TEXTURE_ROLES,
    Light,
    Lighting,
    Scene,
    SceneObject,
    Transform,
    apply_preset,
    default_lights,
    default_scene,
)
from bumptool.render.technique import DEBUG_VIEWS, TechniqueError


def _toml_load(path: Path) -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"is not valid TOML: {error}", path) from None
    except UnicodeDecodeError:
        raise InputError("is not valid TOML: not UTF-8 text", path) from None
    except RecursionError:
        raise InputError("is nested too deeply to read (arrays or tables inside each other beyond "
                         f"Python's recursion limit of {sys.getrecursionlimit()})", path) from None
    except OSError as error:
        raise InputError(f"cannot be read: {error.strerror or error}", path) from None


class _Reader:
    """Typed access to one TOML table, with errors naming the file and the dotted key."""

    def __init__(self, data: Mapping, path: Path, where: str) -> None:
        if not isinstance(data, Mapping):
            raise InputError(f"{where}: must be a table", path)
        self.data, self.path, self.where = data, path, where

    def key(self, name: str) -> str:
        return f"{self.where}.{name}" if self.where else name

    def fail(self, name: str, problem: str) -> InputError:
        return InputError(f"{self.key(name)}: {problem}", self.path)

    def check_keys(self, known: tuple[str, ...]) -> None:
        for name in self.data:
            if name not in known:
                raise self.fail(name, f"unknown key (known: {', '.join(known)})")

    def number(self, name: str, default: float, minimum: float | None = None) -> float:
        value = self.data.get(name, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(name, f"must be a number, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(name, f"must be >= {minimum}, got {value}")
        return float(value)

    def vector(self, name: str, default, length: int = 3, lo: float | None = None, hi: float | None = None):
        value = self.data.get(name, default)
        if isinstance(value, (int, float)) and not isinstance(value, bool) and length == 3 and name == "scale":
            value = [value] * 3
        if (
            not isinstance(value, (list, tuple))
            or len(value) != length
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
        ):
            raise self.fail(name, f"must be a list of {length} numbers, got {value!r}")
        if (lo is not None and min(value) < lo) or (hi is not None and max(value) > hi):
            raise self.fail(name, f"values must lie in [{lo}, {hi}], got {value!r}")
        return tuple(float(v) for v in value)

    def string(self, name: str, default: str | None) -> str | None:
        value = self.data.get(name, default)
        if value is not None and not isinstance(value, str):
            raise self.fail(name, f"must be a string, got {value!r}")
        return value

    def table(self, name: str) -> _Reader:
        return _Reader(self.data.get(name, {}), self.path, self.key(name))

    def tables(self, name: str) -> list[_Reader]:
        value = self.data.get(name, [])
        if not isinstance(value, list):
            raise self.fail(name, "must be an array of tables ([[" + name + "]])")
        return [_Reader(item, self.path, f"{self.key(name)}[{i}]") for i, item in enumerate(value)]


#: Whether scene files may only name files inside their own folder tree (the default; the
#: CLI's --no-confine turns it off for a trusted scene through :func:`scene_paths_confined`).
_CONFINE: contextvars.ContextVar[bool] = contextvars.ContextVar("bumptool_scene_confine", default=True)


def confine_scene_paths(confined: bool) -> None:
    """From now on (in this context: the thread, or the task), confine the mesh and texture paths
    of scene files to the scene's folder tree, or with False allow any path (a trusted scene)."""
    _CONFINE.set(confined)


@contextlib.contextmanager
def scene_paths_confined(confined: bool) -> Iterator[None]:
    """Within the block, :func:`load_scene` confines (or, with False, does not confine) the
    mesh and texture paths of scene files to the scene's folder tree."""
    token = _CONFINE.set(confined)
    try:
        yield
    finally:
        _CONFINE.reset(token)


def _scene_confined_path(reader: _Reader, key: str, path: Path) -> Path:
    """``path`` resolved (symlinks followed) if that is a regular file inside the folder of the
    scene file (:func:`bumptool.fileio.confined_path`), else InputError naming the key."""
    from bumptool.fileio import confined_path

    try:
        # path.absolute() keeps "dir/../x" as written: confined_path resolves it, symlinks first
        return confined_path(reader.path.parent, str(path.absolute()), reader.path, owner="scene",
                             shown=str(path), absolute_ok=True)
    except InputError as error:
        raise reader.fail(
            key, f"{error.problem} (a scene may only use files in its own folder tree; pass "
            "--no-confine for a scene you trust)") from None


def _resolve_path(reader: _Reader, key: str, value: str) -> Path:
    if "\0" in value:
        raise reader.fail(key, f"contains a NUL character: {value!r}")
    path = Path(value).expanduser()
    if not path.is_absolute():
        path = reader.path.parent / path
    try:
        if not path.exists():
            broken = path.is_symlink()
            raise reader.fail(key, f"is a dangling symbolic link or a symlink loop: {path}" if broken
                              else f"no such file: {path}")
        if path.is_dir():
            raise reader.fail(key, f"is a directory, not a file: {path}")
    except OSError as error:  # a name too long, a permission problem on the way
        raise reader.fail(key, f"cannot be used ({error.strerror or error}): {value[:80]!r}") from None
    if _CONFINE.get():
        return _scene_confined_path(reader, key, path)
    return path


def _read_camera(reader: _Reader) -> OrbitCamera | Camera | None:
    if not reader.data:
        return None
    mode = reader.string("mode", "orbit")
    if mode == "orbit":
        reader.check_keys(("mode", "target", "azimuth", "elevation", "distance", "fov"))
        return OrbitCamera(
            target=reader.vector("target", (0.0, 0.0, 0.0)),
            azimuth=reader.number("azimuth", 0.0),
            elevation=reader.number("elevation", 20.0),
            distance=reader.number("distance", 6.0, minimum=1e-6),
            fov=reader.number("fov", 45.0, minimum=1.0),
        )
    if mode == "free":
        reader.check_keys(("mode", "position", "yaw", "pitch", "fov", "target"))
        fov = reader.number("fov", 45.0, minimum=1.0)
        position = reader.vector("position", (0.0, 1.0, 6.0))
        if "target" in reader.data:
            return Camera.looking_at(position, reader.vector("target", (0.0, 0.0, 0.0)), fov=fov)
        return Camera(position=position, yaw=reader.number("yaw", 0.0), pitch=reader.number("pitch", 0.0), fov=fov)
    raise reader.fail("mode", f"must be \"orbit\" or \"free\", got {mode!r}")


def _colour_keys(reader: _Reader, known: tuple[str, ...], notices: list[str]) -> None:
    """Read a key spelled "color" as bumptool's "colour" (``color`` as ``colour``,
    ``specular_color`` as ``specular_colour``), with a notice; glTF's names (``base_color_factor``)
    are not bumptool's and stay as they are."""
    for name in list(reader.data):
        house = name.replace("color", "colour")
        if house == name or house not in known:
            continue
        if house in reader.data:
            raise reader.fail(name, f"given twice, as {house!r} and {name!r}")
        reader.data = {(house if key == name else key): value for key, value in reader.data.items()}
        notices.append(f"{reader.path.name}: {reader.key(name)} read as {house!r} (bumptool spells it 'colour')")


def _read_light(reader: _Reader, notices: list[str]) -> Light:
    known = ("position", "colour", "intensity", "attenuation")
    _colour_keys(reader, known, notices)
    reader.check_keys(known)
    default = Light()
    return Light(
        position=reader.vector("position", default.position),
        colour=reader.vector("colour", default.colour, lo=0.0),
        intensity=reader.number("intensity", default.intensity, minimum=0.0),
        attenuation=reader.vector("attenuation", default.attenuation, lo=0.0),
    )


MIN_SCALE, MAX_SCALE = 1e-6, 1e6  # |scale| per axis: the model matrix must stay invertible in float32


def _read_scale(reader: _Reader) -> tuple[float, float, float]:
    scale = reader.vector("scale", (1.0, 1.0, 1.0))
    if not all(MIN_SCALE <= abs(v) <= MAX_SCALE for v in scale):
        raise reader.fail(
            "scale", f"every component's size must lie in [{MIN_SCALE:g}, {MAX_SCALE:g}] (a zero scale "
            f"flattens the object and its normals cannot be transformed), got {list(scale)!r}")
    return scale


def _read_relief(reader: _Reader, depth: float, midlevel: float) -> tuple[float, float]:
    """``relief_depth`` (>= 0, world units) and ``relief_midlevel`` (in [0, 1]) of a table."""
    depth = reader.number("relief_depth", depth, minimum=0.0)
    midlevel = reader.number("relief_midlevel", midlevel, minimum=0.0)
    if midlevel > 1.0:
        raise reader.fail("relief_midlevel", f"must lie in [0, 1], got {midlevel}")
    return depth, midlevel


def _read_object(reader: _Reader, index: int, registry, relief=(DEFAULT_RELIEF_DEPTH, DEFAULT_RELIEF_MIDLEVEL)) -> SceneObject:
    reader.check_keys(
        (
            "name", "mesh", "mesh_index", "position", "rotation", "scale", "texture_set", "textures",
            "repetitions", "technique", "params", "debug_view", "normal_strength", "visible",
            "relief_depth", "relief_midlevel", "shading", "normal_convention", "base_color_factor",
            "metallic_factor", "roughness_factor", "occlusion_strength", "emissive_factor",
        )
    )
    mesh_value = reader.string("mesh", None)
    if mesh_value is None:
        raise reader.fail("mesh", f"is required: one of {', '.join(BUILTIN_MESHES)} or a mesh file path")
    mesh: Any = mesh_value if mesh_value in BUILTIN_MESHES else _resolve_path(reader, "mesh", mesh_value)
    mesh_index = reader.data.get("mesh_index", 0)
    if isinstance(mesh_index, bool) or not isinstance(mesh_index, int) or mesh_index < 0:
        raise reader.fail("mesh_index", f"must be a non-negative integer, got {mesh_index!r}")
    texture_set = reader.string("texture_set", None)
    if texture_set is not None:
        from bumptool.preprocess.textures import TEXTURE_SETS

        if texture_set not in TEXTURE_SETS:
            raise reader.fail("texture_set", f"unknown texture set {texture_set!r} (known: {', '.join(TEXTURE_SETS)})")
    textures_reader = reader.table("textures")
    textures_reader.check_keys((*TEXTURE_ROLES, "normal_convention"))
    textures = {
        role: _resolve_path(textures_reader, role, textures_reader.string(role, None))
        for role in TEXTURE_ROLES
        if role in textures_reader.data
    }
    # the normal map's convention: in the textures table (beside the map) or on the object
    convention = _read_choice(textures_reader, "normal_convention", None, CONVENTIONS)
    convention = _read_choice(reader, "normal_convention", convention or "opengl", CONVENTIONS)
    technique = reader.string("technique", DEFAULT_TECHNIQUE)
    params_reader = reader.table("params")
    params = dict(params_reader.data)
    if registry is not None:
        if technique not in registry:
            raise reader.fail("technique", registry.explain(technique))  # which plugin failed or is disabled
        declared = registry.get(technique)
        for name, value in params.items():
            try:
                params[name] = declared.param(name).coerce(value)
            except TechniqueError as error:
                raise params_reader.fail(name, str(error)) from None
    debug_view = reader.string("debug_view", "none")
    own = registry.get(technique).all_debug_views if registry is not None else ()
    if debug_view not in DEBUG_VIEWS and debug_view not in own:
        known = ", ".join(dict.fromkeys((*DEBUG_VIEWS, *own)))
        raise reader.fail("debug_view", f"unknown debug view {debug_view!r} (known: {known})")
    strength = reader.data.get("normal_strength")
    if strength is not None:
        strength = reader.number("normal_strength", 1.0, minimum=0.0)
    visible = reader.data.get("visible", True)
    if not isinstance(visible, bool):
        raise reader.fail("visible", f"must be true or false, got {visible!r}")
    default_name = mesh_value if mesh_value in BUILTIN_MESHES else Path(mesh_value).stem
    relief_depth, relief_midlevel = _read_relief(reader, *relief)
    return SceneObject(
        name=reader.string("name", None) or f"{default_name}" + ("" if index == 0 else f"-{index}"),
        mesh=mesh,
        mesh_index=mesh_index,
        transform=Transform(
            position=reader.vector("position", (0.0, 0.0, 0.0)),
            rotation=reader.vector("rotation", (0.0, 0.0, 0.0)),
            scale=_read_scale(reader),
        ),
        texture_set=texture_set,
        textures=textures,
        repetitions=reader.vector("repetitions", (1.0, 1.0), length=2),
        technique=technique,
        params=params,
        debug_view=debug_view,
        normal_strength=strength,
        visible=visible,
        relief_depth=relief_depth,
        relief_midlevel=relief_midlevel,
        base_color_factor=reader.vector("base_color_factor", (1.0, 1.0, 1.0, 1.0), length=4, lo=0.0, hi=1.0),
        metallic_factor=_read_unit(reader, "metallic_factor", 0.0),
        roughness_factor=_read_unit(reader, "roughness_factor", 0.5),
        occlusion_strength=_read_unit(reader, "occlusion_strength", 1.0),
        emissive_factor=reader.vector("emissive_factor", (0.0, 0.0, 0.0), lo=0.0),
        shading=_read_choice(reader, "shading", None, SHADING_MODELS),
        normal_convention=convention,
    )


def _read_choice(reader: _Reader, key: str, default: str | None, known: tuple[str, ...]) -> str | None:
    value = reader.string(key, default)
    if value is not None and value not in known:
        raise reader.fail(key, f"must be one of {', '.join(repr(k) for k in known)}, got {value!r}")
    return value


def _read_unit(reader: _Reader, key: str, default: float) -> float:
    value = reader.number(key, default, minimum=0.0)
    if value > 1.0:
        raise reader.fail(key, f"must lie in [0, 1], got {value}")
    return value


def load_scene(path: str | Path, registry=None) -> Scene:
    """Read a TOML scene file. Problems raise InputError naming the file and the key.

    Tables: ``[camera]`` (``mode = "orbit"``: target, azimuth, elevation, distance, fov; or
    ``mode = "free"``: position, yaw, pitch or target, fov), ``[lighting]`` (the Blinn-Phong
    constants of :data:`LIGHTING_PARAMS`), ``background = [r, g, b]``, ``[[lights]]`` (position,
    colour, intensity, attenuation) and ``[[objects]]`` (name, mesh, mesh_index, position,
    rotation, scale, texture_set, textures = {diffuse, height, normal}, repetitions, technique,
    params = {...}, debug_view, normal_strength, visible, relief_depth, relief_midlevel, shading,
    normal_convention, base_color_factor, metallic_factor, roughness_factor, occlusion_strength,
    emissive_factor; ``textures`` may also hold ``normal_convention``). Top-level ``shading``
    ("blinn_phong" or "pbr") is every object's default lighting model.
    Top-level ``relief_depth`` / ``relief_midlevel`` are the objects' default relief and
    ``preset = "report"`` applies :data:`PRESETS` under each object's params. Relative paths are
    relative to the scene file; mesh and texture files must lie in the scene's folder tree
    (symlinks resolved) unless :func:`scene_paths_confined` (False) is in effect. With
    ``registry``, techniques and their parameters are checked too.
    """
    from bumptool.fileio import check_input_file

    path = check_input_file(path)
    root = _Reader(_toml_load(path), path, "")
    root.check_keys(("camera", "lighting", "lights", "objects", "background", "relief_depth", "relief_midlevel", "preset",
                     "shading"))
    relief = _read_relief(root, DEFAULT_RELIEF_DEPTH, DEFAULT_RELIEF_MIDLEVEL)
    preset = root.string("preset", None)
    if preset is not None and preset not in PRESETS:
        raise root.fail("preset", f"unknown preset {preset!r} (known: {', '.join(PRESETS)})")
    notices: list[str] = []
    lighting_reader = root.table("lighting")
    _colour_keys(lighting_reader, tuple(p.name for p in LIGHTING_PARAMS), notices)
    lighting_reader.check_keys(tuple(p.name for p in LIGHTING_PARAMS))
    lighting = Lighting()
    for param in LIGHTING_PARAMS:
        if param.name in lighting_reader.data:
            try:
                setattr(lighting, param.name, param.coerce(lighting_reader.data[param.name]))
            except TechniqueError as error:
                raise lighting_reader.fail(param.name, str(error).replace(f"parameter {param.name!r}: ", "")) from None
    lights = [_read_light(r, notices) for r in root.tables("lights")]
    if len(lights) > MAX_LIGHTS:
        raise root.fail("lights", f"at most {MAX_LIGHTS} lights, got {len(lights)}")
    objects = [_read_object(r, i, registry, relief) for i, r in enumerate(root.tables("objects"))]
    if not objects:
        raise root.fail("objects", "the scene has no objects (add [[objects]] tables)")
    names = [o.name for o in objects]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise InputError(f"objects[{i}].name: duplicate object name {name!r}", path)
    scene = Scene(
        objects=objects,
        lights=lights if "lights" in root.data else default_lights(),
        camera=_read_camera(root.table("camera")),
        lighting=lighting,
        background=root.vector("background", DEFAULT_BACKGROUND, lo=0.0, hi=1.0),
        source=path,
        shading=_read_choice(root, "shading", "blinn_phong", SHADING_MODELS),
        notices=notices,
    )
    if preset is not None:
        apply_preset(scene, preset)
    return scene


def scene_from_mesh(path: str | Path, technique: str = MAPPED_TECHNIQUE) -> Scene:
    """A scene showing a mesh file alone: every mesh it holds, with its own glTF material
    (base colour, normal, metallic-roughness, occlusion and emissive textures and their factors;
    a height map where the material has one; a ``KHR_texture_transform`` applied to the UVs), the
    default lights, and a camera that frames it. Tangents come from the file's TANGENT attribute
    (turned with a texture transform's rotation), else from the bake module. Notices (a texture
    transform that cannot be honoured, the loader's) are in ``scene.notices``."""
    from bumptool.fileio import check_input_file
    from bumptool.preprocess import meshio

    path = check_input_file(path)
    notices: list[str] = []
    meshes = meshio.load_meshes(path, notice=notices.append)
    if not meshes:
        raise InputError("holds no triangle meshes", path)
    return scene_from_meshes(meshes, path, technique, notices)


def scene_from_meshes(meshes: list, source: Path | None = None, technique: str = MAPPED_TECHNIQUE,
                      notices: list[str] | None = None) -> Scene:
    """:func:`scene_from_mesh` for meshes already loaded (``MeshData`` with their ``material``);
    ``notices``: the loader's, kept first in ``scene.notices``."""
    objects = []
    notices = list(notices or [])
    where = source.name if source is not None else "mesh"
    for index, mesh in enumerate(meshes):
        name = mesh.name or f"mesh-{index}"
        mesh = _apply_texture_transform(mesh, mesh.material, f"{where}: mesh {name!r}", notices.append)
        obj = object_from_material(name, mesh, mesh.material, technique)
        obj.mesh_index = index
        objects.append(obj)
    return Scene(objects=objects, lights=default_lights(), camera=None, source=source, notices=notices)


def object_from_material(name: str, mesh: Any, material, technique: str = MAPPED_TECHNIQUE) -> SceneObject:
    """A :class:`SceneObject` for ``mesh`` with the maps and factors of its material (a
    :class:`bumptool.preprocess.meshio.Material`, a trimesh material or None)."""
    textures = material_textures(material)
    obj = SceneObject(name=name, mesh=mesh, textures=textures,
                      technique=technique if "normal" in textures else DEFAULT_TECHNIQUE)
    if material is None:
        return obj
    factor = getattr(material, "base_color_factor", None)
    if factor is not None:
        obj.base_color_factor = tuple(float(min(max(v, 0.0), 1.0)) for v in (*tuple(factor)[:4], 1.0, 1.0, 1.0)[:4])
    for field_name in ("metallic_factor", "roughness_factor", "occlusion_strength"):
        value = getattr(material, field_name, None)
        if value is not None:
            setattr(obj, field_name, float(min(max(float(value), 0.0), 1.0)))
    emissive = getattr(material, "emissive_factor", None)
    if emissive is not None:  # KHR_materials_emissive_strength multiplies it, where the reader carries it
        strength = getattr(material, "emissive_strength", None)
        strength = 1.0 if strength is None else max(float(strength), 0.0)
        obj.emissive_factor = tuple(float(max(v, 0.0)) * strength for v in tuple(emissive)[:3])
    normal_scale = getattr(material, "normal_scale", 1.0)
    if "normal" in textures and normal_scale is not None and float(normal_scale) != 1.0:
        # glTF normalTexture.scale multiplies the map's x and y: the techniques' strength override
        obj.params["strength"] = max(float(normal_scale), 0.0)
    return obj


_MATERIAL_TEXTURES = (
    ("diffuse", ("base_color_texture", "baseColorTexture", "image")),
    ("normal", ("normal_texture", "normalTexture")),
    ("height", ("height_texture",)),
    ("metallic_roughness", ("metallic_roughness_texture", "metallicRoughnessTexture")),
    ("occlusion", ("occlusion_texture", "occlusionTexture")),
    ("emissive", ("emissive_texture", "emissiveTexture")),
)


def _material_texture_objects(material) -> dict[str, Any]:
    """Role → the material's texture object (a meshio.Texture, or a trimesh image)."""
    found: dict[str, Any] = {}
    for role, names in _MATERIAL_TEXTURES:
        for name in names:
            value = getattr(material, name, None)
            if value is not None:
                found[role] = value
                break
    return found


def _apply_texture_transform(mesh, material, where: str, notice) -> Any:
    """``mesh`` with its UVs moved by the material's ``KHR_texture_transform`` (the base colour
    texture's, else the first texture's that has one): bumptool draws every map of an object
    with one UV set, so differing transforms and a ``texCoord`` other than 0 are announced."""
    if material is None or getattr(mesh, "uvs", None) is None:
        return mesh
    transforms = {role: getattr(tex, "transform", None) for role, tex in _material_texture_objects(material).items()}
    transforms = {role: t for role, t in transforms.items() if t}
    if not transforms:
        return mesh
    from bumptool.render.assets import texture_transform_matrix, transform_uvs

    role, chosen = next(iter(transforms.items()))
    others = sorted(r for r, t in transforms.items() if t != chosen)
    present = set(_material_texture_objects(material))
    untransformed = sorted(present - set(transforms))
    if others or untransformed:
        notice(f"{where}: the textures have different KHR_texture_transform values; every map is "
               f"drawn with the {role} texture's ({', '.join(others + untransformed)} differ)")
    if int(chosen.get("texCoord", 0) or 0) != 0:
        notice(f"{where}: KHR_texture_transform texCoord {chosen.get('texCoord')} names a second UV set, "
               "which bumptool does not read: TEXCOORD_0 is used")
    try:
        matrix = texture_transform_matrix(chosen)
    except ValueError as error:
        notice(f"{where}: KHR_texture_transform ignored: {error}")
        return mesh
    return transform_uvs(mesh, matrix)


def material_textures(material) -> dict[str, Any]:
    """Role → image array from a mesh's material: a :class:`bumptool.preprocess.meshio.Material`
    (``base_color_texture``, ``normal_texture``, ``metallic_roughness_texture``,
    ``occlusion_texture``, ``emissive_texture``, ``height_texture``, each with a PIL ``image``)
    or a trimesh material (``baseColorTexture`` / ``normalTexture`` / ``image`` ...). A
    two-channel normal map (LA) stays two-channel (z is reconstructed when loaded)."""
    textures: dict[str, Any] = {}
    if material is None:
        return textures
    for role, value in _material_texture_objects(material).items():
        image = getattr(value, "image", value)  # meshio.Texture wraps the PIL image
        if image is None:
            continue
        mode = getattr(image, "mode", None)
        if role == "diffuse":
            wanted = "RGBA"
        elif role == "normal" and mode in ("LA", "La"):
            wanted = "LA"
        elif role == "height" and mode in ("L", "I;16", "I;16B", "I;16L", "I", "F"):
            wanted = mode
        else:
            wanted = "RGB"
        try:
            array = np.asarray(image if mode == wanted else image.convert(wanted))
        except AttributeError:
            array = np.asarray(image)
        if array.ndim >= 2 and array.size:
            textures[role] = array
    return textures


def is_mesh_path(path: str | Path) -> bool:
    return Path(path).suffix.lower() in MESH_SUFFIXES


def load_scene_or_mesh(path: str | Path | None, registry=None) -> Scene:
    """The default scene (None), a TOML scene file, or a mesh file shown alone."""
    if path is None:
        return default_scene()
    path = Path(path)
    if is_mesh_path(path):
        return scene_from_mesh(path)
    if path.suffix.lower() != ".toml":
        from bumptool.fileio import check_input_file

        check_input_file(path)
        raise InputError(
            f"is neither a scene file (.toml) nor a mesh ({', '.join(MESH_SUFFIXES)})", path
        )
    return load_scene(path, registry)


