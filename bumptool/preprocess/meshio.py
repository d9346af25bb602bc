"""Mesh files in: the dispatcher over OBJ (``obj.py``), glTF/GLB (``gltf.py``, with the GLB writer)
and PLY/STL/OFF (through trimesh), and the checks every loaded mesh passes.

``load_meshes(path, notice)`` returns one ``MeshData`` per mesh of the file (a scene's meshes
stay separate, each with its node's transform applied and a name), with normals (from the file,
else angle-weighted), UVs (v up), TANGENT when the file has it, and a ``Material``. What the file
holds that bumptool cannot carry or show (a missing texture, material inputs the renderer does
not use) goes to ``notice`` as one line each.

Why our own OBJ reader: trimesh 5.2.5 with ``maintain_order=True`` keeps one UV per position
(13.9 % and 26.9 % of the triangles of two real characters got wrong UVs; 11 of the 17
triangles of ``tests/test_obj.py``'s Blender-style file) and gives NaN to the vertices a
sub-object does not use; see ``obj.py``.

Every problem with an input file raises ``InputError(problem, path)``.
"""

from __future__ import annotations

import io
import re
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError
from bumptool.fileio import check_input_file, confined_path
from bumptool.preprocess.geometry import vertex_normals
from bumptool.preprocess.gltf import glb_bytes, read_gltf, write_glb
from bumptool.preprocess.mesh import (
    Material,
    MeshData,
    Texture,
    raise_no_mesh,
    read_texture_file,
    texture_from_bytes,
    transform_mesh,
    unit_or_default,
)

#: the mesh files bumptool reads (an FBX is refused with how to convert it: FBX_MESSAGE)
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
#: coordinates beyond this are refused: float32 triple products (volumes, determinants) of
#: coordinates overflow past about 7e12, and xatlas works in float32.
MAX_COORDINATE = 1e12
#: a mesh must span at least this fraction of its largest coordinate, i.e. about
#: 2**23 * 2**-16 = 128 float32 steps at its distance from the origin; below that its faces
#: collapse onto a coarse grid.
MIN_RELATIVE_EXTENT = 2.0**-16


def _check_mesh(mesh: MeshData, path: Path) -> None:
    label = f"mesh '{mesh.name}'"
    if mesh.face_count == 0:
        raise InputError(f"{label} has no faces", path)
    if mesh.faces.max() >= mesh.vertex_count:
        raise InputError(f"{label} has face indices past its {mesh.vertex_count} vertices", path)
    if not np.isfinite(mesh.positions).all():
        bad = int((~np.isfinite(mesh.positions)).any(axis=1).sum())
        noun = "vertex" if bad == 1 else "vertices"
        raise InputError(f"{label} has {bad} {noun} with NaN or infinite coordinates", path)
    used = mesh.positions[np.unique(mesh.faces.reshape(-1))].astype(np.float64)
    largest = float(np.abs(used).max())
    if largest > MAX_COORDINATE:
        raise InputError(
            f"{label} has coordinates up to {largest:.3g}, beyond {MAX_COORDINATE:.0e}: float32 "
            "areas and volumes of such a mesh overflow (rescale it)", path,
        )
    extent = float(np.linalg.norm(np.ptp(used, axis=0)))
    if extent == 0:
        raise InputError(f"{label} has all its vertices at one point (zero extent)", path)
    if extent < largest * MIN_RELATIVE_EXTENT:
        raise InputError(
            f"{label} spans {extent:.3g} at {largest:.3g} from the origin: fewer than "
            f"{1 / MIN_RELATIVE_EXTENT / 2**23:.0f} float32 steps, so its faces collapse "
            "(move it towards the origin)", path,
        )


def _finish(mesh: MeshData, path: Path, had_normals: bool,
            say: Callable[[str], None]) -> MeshData:
    """Check a loaded mesh, fill in normals, record what came from the file."""
    _check_mesh(mesh, path)
    normals = mesh.normals
    if normals is not None and (len(normals) != mesh.vertex_count
                                or not np.isfinite(normals).all()):
        say(f"mesh '{mesh.name}': the file's normals are unusable (NaN, infinite or too few); "
            "computed (angle-weighted)")
        normals, had_normals = None, False
    if normals is None:
        normals = vertex_normals(mesh.positions, mesh.faces)
        had_normals = False
    else:
        normals = unit_or_default(normals, (0.0, 0.0, 1.0))
    uvs = mesh.uvs if mesh.uvs is not None and len(mesh.uvs) == mesh.vertex_count else None
    tangents = mesh.tangents
    if tangents is not None and len(tangents) != mesh.vertex_count:
        tangents = None
    extras = dict(mesh.extras)
    extras.update(
        source=str(path),
        normals_from_file=had_normals,
        uvs_from_file=uvs is not None,
        tangents_from_file=tangents is not None,
    )
    return mesh.copy(normals=normals, uvs=uvs, tangents=tangents, extras=extras)


def _unique_names(meshes: list[MeshData]) -> list[MeshData]:
    seen: dict[str, int] = {}
    out = []
    for mesh in meshes:
        name = mesh.name or "mesh"
        if name in seen:
            seen[name] += 1
            name = f"{name}.{seen[name]}"
        else:
            seen[name] = 0
        out.append(mesh if name == mesh.name else mesh.copy(name=name))
    return out


# --------------------------------------------------------------------------------------------
# Loading


#: Why an FBX is refused, and how to convert it (the README gives Blender's command line too).
FBX_MESSAGE = (
    "is an FBX file, which bumptool does not read (a closed format without a maintained Python "
    "reader); convert it to glTF first, e.g. in Blender: File > Import > FBX (.fbx), then "
    "File > Export > glTF 2.0 (.glb)"
)


def load_meshes(path: str | Path, notice: Callable[[str], None] | None = None) -> list[MeshData]:
    """Load every triangle mesh of a mesh file as separate ``MeshData`` records.

    Formats: OBJ (``obj.py``), glTF 2.0 / GLB (our reader), PLY, STL, OFF (through trimesh).
    Each mesh has its node transform applied, a unique name, normals, v-up UVs where the file
    has them, tangents where the file has TANGENT, and a ``Material`` (or None).
    ``extras`` records ``normals_from_file``, ``uvs_from_file`` and ``tangents_from_file``.
    ``notice`` receives one line per thing the file holds that is missing, dropped or not
    shown (a missing MTL or texture file, material inputs the renderer does not use).
    Paths a file names (glTF URIs, ``mtllib``, MTL maps) are confined to its folder tree.
    """
    path = check_input_file(path)
    suffix = path.suffix.lower()
    if suffix == ".fbx":
        raise InputError(FBX_MESSAGE, path)
    if suffix not in MESH_SUFFIXES:
        raise InputError(
            f"unsupported mesh format '{path.suffix}' (use OBJ, PLY, STL, OFF, GLB or glTF)", path
        )
    say = notice or (lambda message: None)
    if suffix in (".glb", ".gltf"):
        loaded = read_gltf(path, say)
    elif suffix == ".obj":
        from bumptool.preprocess.obj import read_obj

        data = path.read_bytes()
        _check_text(data, path, "OBJ")
        loaded = read_obj(path, data, say)
    else:
        loaded = _load_trimesh(path, suffix[1:], say)
    meshes = [_finish(mesh, path, had, say) for mesh, had in loaded]
    return _unique_names(meshes)


def _check_text(data: bytes, path: Path, kind: str) -> None:
    """InputError unless ``data`` looks like text (no NUL byte in its first 64 KiB)."""
    if b"\0" in data[:65536]:
        raise InputError(f"is not a valid {kind} file (binary data in a text format)", path)


def _decode_text(data: bytes, path: Path, kind: str) -> str:
    _check_text(data, path, kind)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _load_trimesh(path: Path, kind: str, say: Callable[[str], None]) -> list[tuple[MeshData, bool]]:
    data = path.read_bytes()
    label = kind.upper()
    file_obj: Any
    # trimesh gives UV'd meshes a placeholder material (a grey 2x2 image) when the file names
    # none; carry a material only when the file has one.
    has_material = False
    side_files: dict[str, bytes] = {}  # the texture files a PLY names, read and checked here
    if kind == "off":
        file_obj = io.StringIO(_decode_text(data, path, label))
    elif kind == "stl":
        binary = len(data) >= 84 and len(data) == 84 + 50 * struct.unpack("<I", data[80:84])[0]
        if not binary:
            text = _decode_text(data, path, label)
            if not text.lstrip().lower().startswith("solid"):
                raise InputError("is not a valid STL file (neither binary nor ASCII STL)", path)
        file_obj = io.BytesIO(data)
    else:
        if not data.startswith(b"ply"):
            raise InputError("is not a valid PLY file (no 'ply' header)", path)
        header = data[: data.find(b"end_header")].decode("latin-1")
        for name in re.findall(r"^comment TextureFile\s+(.+?)\s*$", header, re.M):
            target = confined_path(path.parent, name, path)
            if target.is_file():
                raw = check_input_file(target).read_bytes()
                texture_from_bytes(raw, f"texture '{name}'", path)  # decodable, within the pixel budget
                side_files[name] = raw
            else:
                say(f"{path.name}: texture file '{name}' not found; no texture")
        has_material = bool(side_files)
        file_obj = io.BytesIO(data)
    import trimesh  # after the cheap checks: importing trimesh takes about a second

    class CheckedFiles(trimesh.resolvers.Resolver):
        """trimesh reads only the side files checked above (confined, regular, decodable)."""

        def __init__(self) -> None:
            pass

        def get(self, key: str) -> bytes:
            return side_files[str(key).strip()]

        def keys(self):
            return iter(side_files)

        def namespaced(self, namespace: str) -> CheckedFiles:
            raise KeyError(namespace)  # a PLY names single files only

        def write(self, name: str, data) -> None:
            raise PermissionError("loading never writes")

    try:
        loaded = trimesh.load(
            file_obj,
            file_type=kind,
            resolver=CheckedFiles(),
            # STL is a triangle soup: merge its vertices. Elsewhere keep the file's vertices
            # (UV and normal seams).
            process=kind == "stl",
        )
    except InputError:
        raise
    except Exception as error:  # noqa: BLE001 - any parser failure is a bad input file
        raise InputError(f"could not be read as {label} ({type(error).__name__}: {error})", path) from None

    items: list[tuple[str, Any, np.ndarray]] = []
    if isinstance(loaded, trimesh.Scene):
        for node in loaded.graph.nodes_geometry:
            matrix, geometry_name = loaded.graph[node]
            geometry = loaded.geometry.get(geometry_name)
            if geometry is not None:
                name = node if isinstance(node, str) else str(geometry_name)
                items.append((name, geometry, matrix))
    else:
        items.append((path.stem, loaded, np.eye(4)))

    meshes: list[tuple[MeshData, bool]] = []
    points = faceless = 0
    for name, geometry, matrix in items:
        if isinstance(geometry, trimesh.PointCloud):
            points += len(geometry.vertices)
            continue
        if not isinstance(geometry, trimesh.Trimesh):
            faceless += 1  # lines, paths
            continue
        if len(geometry.faces) == 0:
            faceless += len(geometry.vertices)
            continue
        had_normals = "vertex_normals" in geometry._cache  # the loader put the file's normals there
        normals = np.asarray(geometry.vertex_normals) if had_normals else None
        uvs = material = None
        visual = geometry.visual
        if getattr(visual, "kind", None) == "texture":
            if getattr(visual, "uv", None) is not None:
                uvs = np.asarray(visual.uv, dtype=np.float64)
            if has_material:
                material = _from_trimesh_material(getattr(visual, "material", None))
                if material is not None and kind == "ply":
                    # A PLY names a texture only: no colour factor (trimesh's default is 0.4 grey).
                    material.base_color_factor = (1.0, 1.0, 1.0, 1.0)
        mesh = MeshData(
            positions=np.asarray(geometry.vertices, dtype=np.float64),
            faces=np.asarray(geometry.faces, dtype=np.int64),
            normals=normals,
            uvs=uvs,
            name=name,
            material=material,
        )
        meshes.append((transform_mesh(mesh, matrix), had_normals))
    if not meshes:
        raise_no_mesh(path, points, faceless, f"no triangles found in the {label} data")
    return meshes


def _from_trimesh_material(material: Any) -> Material | None:
    if material is None:
        return None
    from trimesh.visual import material as tm

    metallic_default = 1.0
    if isinstance(material, tm.SimpleMaterial):
        material = material.to_pbr()
        metallic_default = 0.0  # an OBJ/MTL material is a dielectric
    if not isinstance(material, tm.PBRMaterial):
        return None

    def tex(image: Any) -> Texture | None:
        return Texture(image=image) if image is not None else None

    factor = material.baseColorFactor
    if factor is None:
        base = (1.0, 1.0, 1.0, 1.0)
    else:
        factor = np.asarray(factor, dtype=np.float64).reshape(-1)
        if factor.max() > 1.0 or np.asarray(material.baseColorFactor).dtype == np.uint8:
            factor = factor / 255.0
        base = tuple(float(x) for x in np.r_[factor, [1.0] * 4][:4])
    return Material(
        name=material.name,
        base_color_factor=base,
        base_color_texture=tex(material.baseColorTexture),
        metallic_factor=(
            float(material.metallicFactor) if material.metallicFactor is not None
            else metallic_default
        ),
        roughness_factor=(
            float(material.roughnessFactor) if material.roughnessFactor is not None else 1.0
        ),
        metallic_roughness_texture=tex(material.metallicRoughnessTexture),
        normal_texture=tex(material.normalTexture),
        occlusion_texture=tex(material.occlusionTexture),
        emissive_texture=tex(material.emissiveTexture),
        double_sided=bool(material.doubleSided),
    )


__all__ = [
    "Material", "Texture", "load_meshes", "write_glb", "glb_bytes",
    "read_texture_file", "texture_from_bytes",
    "MESH_SUFFIXES",
]
