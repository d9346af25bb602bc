"""Saving what the viewer shows as a TOML scene file that ``bumptool render`` and ``bumptool view`` read back.

The file holds the scene's objects (with their technique, parameters, maps, transform and debug
view), lights, Blinn-Phong constants, background and the viewer's camera in its mode (orbit:
target, azimuth, elevation, distance, fov; fly: position, yaw, pitch, fov). File paths are
written absolute, so the file can be moved. What a scene file cannot hold is reported, not
silently dropped: the headlight (a viewer setting) and maps embedded in a glTF file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from bumptool.errors import InputError


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise InputError(f"cannot write {value!r} to a scene file")
        return repr(float(value))
    if isinstance(value, (str, Path)):
        text = str(value)
        return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    if hasattr(value, "item"):  # numpy scalars
        return _value(value.item())
    raise InputError(f"cannot write a {type(value).__name__} to a scene file")


def _key(name: str) -> str:
    return name if name.replace("_", "").isalnum() else _value(name)


def _table(lines: list[str], header: str, fields: dict[str, Any]) -> None:
    lines.append(header)
    lines.extend(f"{_key(k)} = {_value(v)}" for k, v in fields.items() if v is not None)
    lines.append("")


def camera_fields(mode: str, orbit, free) -> dict[str, Any]:
    """The ``[camera]`` table for the viewer's camera in ``mode`` ("orbit" or "fly")."""
    if mode == "orbit":
        return {
            "mode": "orbit", "target": [float(c) for c in orbit.target], "azimuth": float(orbit.azimuth),
            "elevation": float(orbit.elevation), "distance": float(orbit.distance), "fov": float(orbit.fov),
        }
    return {
        "mode": "free", "position": [float(c) for c in free.position], "yaw": float(free.yaw),
        "pitch": float(free.pitch), "fov": float(free.fov),
    }


def scene_toml(scene, camera: dict[str, Any], registry=None) -> tuple[str, list[str]]:
    """(TOML text, notices about what it could not hold) for ``scene`` seen by ``camera``
    (:func:`camera_fields`); with ``registry``, only the parameters each object's technique declares."""
    from bumptool.render.scene import BUILTIN_MESHES

    notices: list[str] = []
    lines = ["# saved by bumptool view", f"background = {_value([float(c) for c in scene.background])}", ""]
    _table(lines, "[camera]", camera)
    _table(lines, "[lighting]", scene.lighting.to_dict())
    for light in scene.lights:
        _table(lines, "[[lights]]", light.to_dict())
    for obj in scene.objects:
        if isinstance(obj.mesh, str) and obj.mesh in BUILTIN_MESHES:
            mesh = obj.mesh
        elif isinstance(obj.mesh, (str, Path)):
            mesh = str(Path(obj.mesh).resolve())
        elif scene.source is not None:  # a mesh read from the file the scene came from
            mesh = str(Path(scene.source).resolve())
        else:
            notices.append(f"object {obj.name!r}: its mesh has no file; not saved")
            continue
        textures = {}
        for role, value in obj.textures.items():
            if isinstance(value, (str, Path)):
                textures[role] = str(Path(value).resolve())
            else:
                notices.append(f"object {obj.name!r}: its {role} map is embedded in the mesh file; not saved")
        fields: dict[str, Any] = {
            "name": obj.name, "mesh": mesh, "mesh_index": int(obj.mesh_index) or None,
            "position": list(obj.transform.position), "rotation": list(obj.transform.rotation),
            "scale": list(obj.transform.scale), "texture_set": obj.texture_set,
            "textures": textures or None, "repetitions": list(obj.repetitions), "technique": obj.technique,
            "params": _declared(obj, registry) or None, "debug_view": obj.debug_view,
            "normal_strength": obj.normal_strength, "visible": obj.visible,
        }
        _table(lines, "[[objects]]", fields)
    return "\n".join(lines), notices


def _declared(obj, registry) -> dict[str, Any]:
    if registry is None or obj.technique not in registry:
        return dict(obj.params)
    names = {p.name for p in registry.get(obj.technique).params}
    return {k: v for k, v in obj.params.items() if k in names}
