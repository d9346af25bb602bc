"""glTF 2.0 / GLB in and out: our own reader (``read_gltf``) and GLB writer (``write_glb``).

Why our own code: trimesh 5.2.5's glTF loader drops TANGENT, reads TEXCOORD_0 only on primitives
that have a material, and its exporter prefixes custom attributes with "_" and can emit a
bufferView shared by several accessors without ``byteStride``. glTF stores v down (the image's
first row at v = 0); trimesh flips it on load (``uv[:, 1] = 1 - uv[:, 1]``), and so do we:
``MeshData.uvs`` are always v-up, and ``write_glb`` writes glTF v = 1 - v. (The tests check both
readers agree on this.)

Buffer and image URIs are confined to the model's folder tree
(:func:`bumptool.fileio.confined_path`); a missing image is a notice, a missing buffer an error.
Textures keep their PNG/JPEG bytes and their ``KHR_texture_transform``; a height map (from an OBJ
``bump``) is kept in the material's ``extras.bumptool.heightTexture``.
"""

from __future__ import annotations

import base64
import io
import json
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bumptool import __version__
from bumptool.errors import InputError
from bumptool.fileio import atomic_output, confined_path
from bumptool.preprocess.mesh import (
    IMAGE_MIME_TYPES,
    Material,
    MeshData,
    Texture,
    raise_no_mesh,
    texture_from_bytes,
    transform_mesh,
    unit_or_default,
)

# --------------------------------------------------------------------------------------------
# Reader

_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_COMPONENT = {
    5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
    5126: np.float32,
}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_SUPPORTED_REQUIRED = {
    "KHR_mesh_quantization", "KHR_materials_emissive_strength", "KHR_texture_transform",
    "KHR_draco_mesh_compression",
}
_DRACO = "KHR_draco_mesh_compression"
_MESHOPT = ("EXT_meshopt_compression", "KHR_meshopt_compression")
#: How to get an uncompressed copy that bumptool reads (gltfpack >= 0.21 decodes meshopt without
#: -c; glTF-Transform decodes Draco and meshopt when it reads a file and writes plain buffers).
DECOMPRESS_HINT = ("decompress it first, e.g. `npx @gltf-transform/cli copy IN.glb OUT.glb` or "
                   "`gltfpack -noq -i IN.glb -o OUT.glb`")


class _Gltf:
    """Parsed glTF JSON plus its binary buffers; every problem raises InputError(path)."""

    def __init__(self, path: Path, say: Callable[[str], None] | None = None):
        self.path = path
        self.say = say or (lambda message: None)
        data = path.read_bytes()
        bin_chunk: bytes | None = None
        if path.suffix.lower() == ".glb" or data[:4] == _GLB_MAGIC:
            doc_bytes, bin_chunk = self._split_glb(data)
        else:
            doc_bytes = data
        try:
            self.doc = json.loads(doc_bytes.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as error:
            kind = "GLB JSON chunk" if bin_chunk is not None or data[:4] == _GLB_MAGIC else "glTF"
            raise InputError(f"is not valid {kind} JSON ({error})", path) from None
        except RecursionError:
            raise InputError("has JSON nested too deeply to read (no glTF nests so deep)",
                             path) from None
        if not isinstance(self.doc, dict) or "asset" not in self.doc:
            raise InputError("is not a glTF file (no 'asset' in its JSON)", path)
        version = str(self.doc.get("asset", {}).get("version", ""))
        if not version.startswith("2"):
            raise InputError(f"is glTF version '{version}', only 2.x is supported", path)
        required = set(self.doc.get("extensionsRequired", []))
        meshopt = sorted(required.intersection(_MESHOPT))
        if meshopt:
            raise InputError(f"is compressed with {meshopt[0]}, which bumptool does not decode; "
                             f"{DECOMPRESS_HINT}", path)
        unsupported = required - _SUPPORTED_REQUIRED
        if unsupported:
            raise InputError(
                f"requires unsupported glTF extensions: {', '.join(sorted(unsupported))}", path
            )
        self.bin_chunk = bin_chunk
        self._buffers: dict[int, bytes] = {}
        self._images: dict[int, Any] = {}
        self._materials: dict[int, Material] = {}

    def _split_glb(self, data: bytes) -> tuple[bytes, bytes | None]:
        path = self.path
        if len(data) < 12 or data[:4] != _GLB_MAGIC:
            raise InputError("is not a GLB file (no 'glTF' magic at its start)", path)
        version, length = struct.unpack("<II", data[4:12])
        if version != 2:
            raise InputError(f"is GLB version {version}, only version 2 is supported", path)
        if length > len(data):
            raise InputError(
                f"is truncated: its GLB header says {length} bytes, the file has {len(data)}",
                path,
            )
        offset = 12
        doc = binary = None
        while offset + 8 <= length:
            chunk_length, chunk_type = struct.unpack("<II", data[offset : offset + 8])
            start, end = offset + 8, offset + 8 + chunk_length
            if end > length:
                raise InputError("is truncated: a GLB chunk runs past the end of the file", path)
            if chunk_type == _CHUNK_JSON and doc is None:
                doc = data[start:end]
            elif chunk_type == _CHUNK_BIN and binary is None:
                binary = data[start:end]
            offset = end
        if doc is None:
            raise InputError("is not a valid GLB file (no JSON chunk)", path)
        return doc, binary

    def _get(self, kind: str, index: int) -> dict:
        items = self.doc.get(kind, [])
        if not isinstance(index, int) or not 0 <= index < len(items):
            raise InputError(f"refers to {kind}[{index}], which does not exist", self.path)
        return items[index]

    def _read_uri(self, uri: str, what: str) -> bytes:
        if uri.startswith("data:"):
            try:
                return base64.b64decode(uri.split(",", 1)[1], validate=False)
            except (IndexError, ValueError) as error:
                raise InputError(f"has an invalid data URI in {what} ({error})", self.path) from None
        file = self._uri_path(uri)
        if not file.is_file():
            raise InputError(f"refers to {what} file '{uri}', which does not exist", self.path)
        return file.read_bytes()

    def _uri_path(self, uri: str) -> Path:
        """A relative URI confined to the model's folder tree (InputError names the URI)."""
        from urllib.parse import unquote, urlsplit

        if urlsplit(uri).scheme not in ("", "file") or uri.lower().startswith("file:"):
            raise InputError(f"refers to the URI '{uri}'; only relative file paths are read",
                             self.path)
        try:
            return confined_path(self.path.parent, unquote(uri), self.path)
        except InputError as error:
            raise InputError(f"URI '{uri}': {error.problem}", self.path) from None

    def buffer(self, index: int) -> bytes:
        if index not in self._buffers:
            info = self._get("buffers", index)
            if "uri" in info:
                data = self._read_uri(info["uri"], f"buffer {index}")
            elif index == 0 and self.bin_chunk is not None:
                data = self.bin_chunk
            elif set(info.get("extensions") or {}).intersection(_MESHOPT):
                raise InputError(f"buffer {index} is a meshopt fallback without data (the file is "
                                 f"compressed with EXT_meshopt_compression, which bumptool does not "
                                 f"decode); {DECOMPRESS_HINT}", self.path)
            else:
                raise InputError(f"buffer {index} has no data (no uri, no GLB BIN chunk)", self.path)
            if len(data) < int(info.get("byteLength", 0)):
                raise InputError(
                    f"is truncated: buffer {index} has {len(data)} of its "
                    f"{info.get('byteLength')} bytes",
                    self.path,
                )
            self._buffers[index] = data
        return self._buffers[index]

    def buffer_view(self, index: int) -> tuple[bytes, int, int, int | None]:
        view = self._get("bufferViews", index)
        data = self.buffer(view.get("buffer", -1))
        offset = int(view.get("byteOffset", 0))
        length = int(view.get("byteLength", 0))
        if offset + length > len(data):
            raise InputError(f"is truncated: bufferView {index} runs past its buffer", self.path)
        return data, offset, length, view.get("byteStride")

    def accessor(self, index: int) -> np.ndarray:
        """The accessor's values as a (count, components) float64 array (or int64 if integral)."""
        acc = self._get("accessors", index)
        try:
            dtype = np.dtype(_COMPONENT[acc["componentType"]]).newbyteorder("<")
            ncomp = _NCOMP[acc["type"]]
            count = int(acc["count"])
        except KeyError as error:
            raise InputError(f"accessor {index} is malformed (bad {error})", self.path) from None
        if "bufferView" in acc:
            data, view_offset, view_length, stride = self.buffer_view(acc["bufferView"])
            offset = view_offset + int(acc.get("byteOffset", 0))
            element = dtype.itemsize * ncomp
            stride = int(stride or element)
            needed = (count - 1) * stride + element if count else 0
            if int(acc.get("byteOffset", 0)) + needed > view_length:
                raise InputError(
                    f"accessor {index} reads past the end of its bufferView (truncated?)", self.path
                )
            values = np.ndarray(
                shape=(count, ncomp), dtype=dtype, buffer=data, offset=offset,
                strides=(stride, dtype.itemsize),
            ).copy()
        else:
            values = np.zeros((count, ncomp), dtype=dtype)
        sparse = acc.get("sparse")
        if sparse:
            n = int(sparse["count"])
            idx_info, val_info = sparse["indices"], sparse["values"]
            idx_dtype = np.dtype(_COMPONENT[idx_info["componentType"]]).newbyteorder("<")
            data, off, length, _ = self.buffer_view(idx_info["bufferView"])
            off += int(idx_info.get("byteOffset", 0))
            idx = np.frombuffer(data, dtype=idx_dtype, count=n, offset=off).astype(np.int64)
            data, off, length, _ = self.buffer_view(val_info["bufferView"])
            off += int(val_info.get("byteOffset", 0))
            vals = np.frombuffer(data, dtype=dtype, count=n * ncomp, offset=off).reshape(n, ncomp)
            if idx.size and (idx.min() < 0 or idx.max() >= count):
                raise InputError(f"accessor {index} has sparse indices out of range", self.path)
            values = values.copy()
            values[idx] = vals
        if acc.get("normalized") and dtype.kind in "iu":
            scale = float(np.iinfo(dtype).max)
            return np.maximum(values.astype(np.float64) / scale, -1.0)
        if dtype.kind == "f":
            return values.astype(np.float64)
        return values.astype(np.int64)

    def image(self, index: int) -> Any:
        if index not in self._images:
            info = self._get("images", index)
            if "bufferView" in info:
                data, offset, length, _ = self.buffer_view(info["bufferView"])
                raw = data[offset : offset + length]
            elif "uri" in info:
                uri = info["uri"]
                if not uri.startswith("data:") and not self._uri_path(uri).is_file():
                    self.say(f"{self.path.name}: image {index} file '{uri}' not found; "
                             "the material has no such texture")
                    self._images[index] = None
                    return None
                raw = self._read_uri(uri, f"image {index}")
            else:
                raise InputError(f"image {index} has no data", self.path)
            self._images[index] = texture_from_bytes(raw, f"image {index}", self.path)
        return self._images[index]

    def texture(self, ref: dict | None) -> Texture | None:
        if not ref or "index" not in ref:
            return None
        info = self._get("textures", ref["index"])
        source = info.get("source")
        if source is None:
            return None  # an extension-only image source we cannot read (e.g. KTX2)
        sampler = None
        if "sampler" in info:
            sampler = {
                k: v for k, v in self._get("samplers", info["sampler"]).items()
                if k in ("magFilter", "minFilter", "wrapS", "wrapT")
            }
        decoded = self.image(source)
        if decoded is None:
            return None
        transform = (ref.get("extensions") or {}).get("KHR_texture_transform")
        return Texture(image=decoded.image, sampler=sampler, name=info.get("name"),
                       data=decoded.data, mime_type=decoded.mime_type,
                       transform=dict(transform) if isinstance(transform, dict) else None)

    def material(self, index: int) -> Material:
        if index not in self._materials:
            info = self._get("materials", index)
            pbr = info.get("pbrMetallicRoughness", {})
            normal = info.get("normalTexture")
            height = ((info.get("extras") or {}).get("bumptool") or {}).get("heightTexture")
            self._materials[index] = Material(
                name=info.get("name"),
                base_color_factor=tuple(float(x) for x in pbr.get("baseColorFactor", [1] * 4)),
                base_color_texture=self.texture(pbr.get("baseColorTexture")),
                metallic_factor=float(pbr.get("metallicFactor", 1.0)),
                roughness_factor=float(pbr.get("roughnessFactor", 1.0)),
                metallic_roughness_texture=self.texture(pbr.get("metallicRoughnessTexture")),
                normal_texture=self.texture(normal),
                normal_scale=float(normal.get("scale", 1.0)) if normal else 1.0,
                occlusion_texture=self.texture(info.get("occlusionTexture")),
                emissive_texture=self.texture(info.get("emissiveTexture")),
                emissive_factor=tuple(float(x) for x in info.get("emissiveFactor", [0, 0, 0])),
                alpha_mode=str(info.get("alphaMode", "OPAQUE")),
                alpha_cutoff=info.get("alphaCutoff"),
                double_sided=bool(info.get("doubleSided", False)),
                height_texture=self.texture(height),
                height_scale=float(height.get("scale", 1.0)) if height else 1.0,
            )
        return self._materials[index]

    def unused_inputs(self) -> tuple[list[str], list[str]]:
        """What the file's materials and primitives hold that the renderer does not use, and
        what it uses only with ``shading = "pbr"`` (metallic-roughness, occlusion, emissive)."""
        found: dict[str, list[str]] = {}
        pbr_only: dict[str, list[str]] = {}
        for i, info in enumerate(self.doc.get("materials", [])):
            name = str(info.get("name") or f"material {i}")
            pbr = info.get("pbrMetallicRoughness", {})
            for label, present in (
                ("metallic-roughness texture", "metallicRoughnessTexture" in pbr),
                ("occlusion texture", "occlusionTexture" in info),
                ("emissive", "emissiveTexture" in info or any(info.get("emissiveFactor", [0]))),
            ):
                if present:
                    pbr_only.setdefault(label, []).append(name)
            checks = {
                f"alpha mode {info.get('alphaMode')}": info.get("alphaMode", "OPAQUE") != "OPAQUE",
            }
            for ext in info.get("extensions", {}):
                checks[ext] = True
            refs = [pbr.get("baseColorTexture"), info.get("normalTexture")]
            checks["a second UV set (texCoord 1+)"] = any(
                isinstance(r, dict) and int(r.get("texCoord", 0)) > 0 for r in refs
            )
            for label, present in checks.items():
                if present:
                    found.setdefault(label, []).append(name)
        attributes = {a for m in self.doc.get("meshes", []) for p in m.get("primitives", [])
                      for a in p.get("attributes", {})}
        for attribute in sorted(attributes):
            if attribute.split("_")[0] in ("TEXCOORD", "COLOR", "JOINTS", "WEIGHTS") and \
                    attribute != "TEXCOORD_0":
                found.setdefault(f"vertex attribute {attribute}", [])
        if self.doc.get("animations"):
            found.setdefault("animations", [])
        def listed(items: dict[str, list[str]]) -> list[str]:
            return [f"{label} ({', '.join(names)})" if names else label for label, names in items.items()]

        return listed(found), listed(pbr_only)


def _node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T  # column-major
    t = np.asarray(node.get("translation", [0, 0, 0]), dtype=np.float64)
    x, y, z, w = np.asarray(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
    s = np.asarray(node.get("scale", [1, 1, 1]), dtype=np.float64)
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = r * s
    m[:3, 3] = t
    return m


def _primitive_faces(gltf: _Gltf, prim: dict, count: int) -> np.ndarray | None:
    mode = prim.get("mode", 4)
    if "indices" in prim:
        idx = gltf.accessor(prim["indices"]).reshape(-1).astype(np.int64)
    else:
        idx = np.arange(count, dtype=np.int64)
    if mode == 4:
        return idx[: len(idx) // 3 * 3].reshape(-1, 3)
    if mode == 5:  # strip: alternate winding
        if len(idx) < 3:
            return np.zeros((0, 3), dtype=np.int64)
        i = np.arange(len(idx) - 2)
        even = (i % 2) == 0
        a, b, c = idx[i], idx[i + 1], idx[i + 2]
        return np.stack([a, np.where(even, b, c), np.where(even, c, b)], axis=1)
    if mode == 6:  # fan
        if len(idx) < 3:
            return np.zeros((0, 3), dtype=np.int64)
        return np.stack([np.full(len(idx) - 2, idx[0]), idx[1:-1], idx[2:]], axis=1)
    return None  # points (0) or lines (1, 2, 3)


def read_gltf(path: Path, say: Callable[[str], None]) -> list[tuple[MeshData, bool]]:
    """The triangle meshes of a glTF/GLB file as ``(MeshData, normals_from_file)`` pairs, each
    with its node transform applied; every problem is an ``InputError`` naming ``path``."""
    try:
        gltf = _Gltf(path, say)
        meshes = _read_gltf_meshes(gltf)
        unused, pbr_only = gltf.unused_inputs()
        parts = [f"inputs the renderer does not use: {'; '.join(unused)}"] if unused else []
        if pbr_only:
            parts.append(f'used only with shading = "pbr": {"; ".join(pbr_only)}')
        if parts:
            say(f"{path.name}: {'; '.join(parts)}")
        return meshes
    except InputError:
        raise
    except RecursionError:
        raise InputError("is nested too deeply to read", path) from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, struct.error) as error:
        raise InputError(
            f"is a malformed glTF file ({type(error).__name__}: {error})", path
        ) from None


def _draco_primitive(gltf: _Gltf, draco: dict, prim: dict, what: str) -> tuple[dict, np.ndarray | None]:
    """A KHR_draco_mesh_compression primitive decoded with DracoPy: its attributes (POSITION,
    NORMAL, TEXCOORD_0, TANGENT, float64, by the extension's attribute ids) and faces (None for
    point clouds). Draco dequantises; what the accessors declare (count) is checked."""
    try:
        import DracoPy
    except ImportError:  # pragma: no cover - a dependency
        raise InputError(f"{what} is compressed with {_DRACO} and DracoPy is not installed; "
                         f"{DECOMPRESS_HINT}", gltf.path) from None
    data, offset, length, _ = gltf.buffer_view(draco.get("bufferView", -1))
    try:
        decoded = DracoPy.decode(bytes(data[offset : offset + length]))
    except Exception as error:  # noqa: BLE001 - DracoPy raises its own and RuntimeErrors
        raise InputError(f"{what}: its {_DRACO} data cannot be decoded ({error or type(error).__name__}); "
                         f"{DECOMPRESS_HINT}", gltf.path) from None
    ids = draco.get("attributes") or {}
    values: dict[str, np.ndarray] = {}
    for name in ("POSITION", "NORMAL", "TEXCOORD_0", "TANGENT"):
        if name not in ids:
            continue
        attribute = decoded.get_attribute_by_unique_id(int(ids[name]))
        if attribute is None:
            raise InputError(f"{what}: its {_DRACO} data has no attribute {ids[name]} ({name})", gltf.path)
        values[name] = np.asarray(attribute["data"], dtype=np.float64).reshape(len(attribute["data"]), -1)
    if "POSITION" not in values:
        raise InputError(f"{what}: its {_DRACO} data names no POSITION attribute", gltf.path)
    count = len(values["POSITION"])
    declared = gltf._get("accessors", prim["attributes"]["POSITION"]).get("count")
    if declared is not None and int(declared) != count:
        raise InputError(f"{what}: its {_DRACO} data has {count} vertices, its accessor says "
                         f"{declared}", gltf.path)
    faces = getattr(decoded, "faces", None)
    if faces is None or prim.get("mode", 4) != 4:
        return values, None
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    return values, faces


def _check_no_cycle(parent_of: dict[int, int], count: int, path: Path) -> None:
    """Refuse a node hierarchy with a loop (each node has at most one parent here): pointer
    jumping, ancestors 2**k up, until 2**k >= count; a node still with an ancestor is in a loop."""
    parent = np.full(count, -1, dtype=np.int64)
    for child, node in parent_of.items():
        if not isinstance(child, int) or not 0 <= child < count:
            raise InputError(f"refers to nodes[{child}], which does not exist", path)
        parent[child] = node
    ancestor = parent
    for _ in range(max(count, 1).bit_length() + 1):
        ancestor = np.where(ancestor >= 0, ancestor[np.maximum(ancestor, 0)], -1)
    looped = np.flatnonzero(ancestor >= 0)
    if looped.size:
        raise InputError(f"has a cycle in its node hierarchy (node {int(looped[0])})", path)


def _read_gltf_meshes(gltf: _Gltf) -> list[tuple[MeshData, bool]]:
    path = gltf.path
    doc = gltf.doc
    nodes = doc.get("nodes", [])
    scenes = doc.get("scenes", [])
    if scenes:
        roots = scenes[int(doc.get("scene", 0)) if int(doc.get("scene", 0)) < len(scenes) else 0]
        roots = list(roots.get("nodes", []))
    else:
        children = {c for n in nodes for c in n.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    meshes: list[tuple[MeshData, bool]] = []
    points = faceless = 0
    parent_of: dict[int, int] = {}
    for i, node in enumerate(nodes):
        for child in node.get("children", []):
            if child in parent_of and parent_of[child] != i:
                raise InputError(
                    f"node {child} has two parents (nodes {parent_of[child]} and {i}); glTF "
                    "nodes must form trees", path,
                )
            parent_of[child] = i
    _check_no_cycle(parent_of, len(nodes), path)
    stack = [(int(r), np.eye(4)) for r in reversed(roots)]
    visited: set[int] = set()
    while stack:  # a loop over scene nodes, not vertices
        index, parent = stack.pop()
        if index in visited:
            raise InputError(
                f"reaches node {index} twice from its scene (a root listed twice, or a root "
                "that is also a child)", path,
            )
        visited.add(index)
        node = gltf._get("nodes", index)
        world = parent @ _node_matrix(node)
        for child in reversed(node.get("children", [])):
            stack.append((int(child), world))
        if "mesh" not in node:
            continue
        mesh_info = gltf._get("meshes", node["mesh"])
        base = node.get("name") or mesh_info.get("name") or f"mesh{node['mesh']}"
        prims = mesh_info.get("primitives", [])
        for p_index, prim in enumerate(prims):
            attrs = prim.get("attributes", {})
            if "POSITION" not in attrs:
                continue
            draco = (prim.get("extensions") or {}).get(_DRACO)
            if draco is not None:
                values, faces = _draco_primitive(gltf, draco, prim, f"mesh {node['mesh']} primitive {p_index}")
                positions = values["POSITION"]
            else:
                positions = gltf.accessor(attrs["POSITION"])
                faces = _primitive_faces(gltf, prim, len(positions))
            if faces is None:
                if prim.get("mode", 4) == 0:
                    points += len(positions)
                else:
                    faceless += 1
                continue
            if draco is None:
                values = {name: gltf.accessor(attrs[name]) for name in ("NORMAL", "TEXCOORD_0", "TANGENT")
                          if name in attrs}
            normals = values.get("NORMAL")
            uvs = None
            if "TEXCOORD_0" in values:
                uvs = values["TEXCOORD_0"][:, :2].copy()
                uvs[:, 1] = 1.0 - uvs[:, 1]  # glTF v runs down; MeshData v runs up
            tangents = values.get("TANGENT")
            material = gltf.material(prim["material"]) if "material" in prim else None
            name = base if len(prims) == 1 else f"{base}.{p_index}"
            mesh = MeshData(
                positions=positions, faces=faces, normals=normals, uvs=uvs, tangents=tangents,
                name=name, material=material,
            )
            meshes.append((transform_mesh(mesh, world), normals is not None))
    if not meshes:
        raise_no_mesh(path, points, faceless, "no node of its scene has a triangle mesh")
    return meshes


# --------------------------------------------------------------------------------------------
# GLB writer

_ARRAY_BUFFER = 34962
_ELEMENT_ARRAY_BUFFER = 34963
_DEFAULT_SAMPLER = {"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}


class _GlbBuilder:
    def __init__(self) -> None:
        self.chunks: list[bytes] = []
        self.size = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []
        self.images: list[dict] = []
        self.textures: list[dict] = []
        self.samplers: list[dict] = []
        self.materials: list[dict] = []
        self._image_ids: dict[int, int] = {}
        self._sampler_ids: dict[str, int] = {}
        self._material_ids: dict[int, int] = {}
        self.extensions: set[str] = set()

    def view(self, data: bytes, target: int | None) -> int:
        pad = (-self.size) % 4
        if pad:
            self.chunks.append(b"\0" * pad)
            self.size += pad
        view = {"buffer": 0, "byteOffset": self.size, "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self.chunks.append(data)
        self.size += len(data)
        self.views.append(view)
        return len(self.views) - 1

    def accessor(self, array: np.ndarray, kind: str, target: int, minmax: bool = False) -> int:
        array = np.ascontiguousarray(array)
        component = {np.dtype(np.float32): 5126, np.dtype(np.uint32): 5125,
                     np.dtype(np.uint16): 5123}[array.dtype]
        acc = {
            "bufferView": self.view(array.astype(array.dtype.newbyteorder("<")).tobytes(), target),
            "componentType": component,
            "count": int(len(array) if kind != "SCALAR" else array.size),
            "type": kind,
        }
        if minmax:
            acc["min"] = [float(x) for x in array.min(axis=0)]
            acc["max"] = [float(x) for x in array.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def texture_info(self, tex: Texture, **fields: Any) -> dict:
        """A textureInfo: the texture's index, ``fields`` (scale, strength), its transform."""
        info: dict[str, Any] = {"index": self.texture(tex), **fields}
        if tex.transform:
            info["extensions"] = {"KHR_texture_transform": dict(tex.transform)}
            self.extensions.add("KHR_texture_transform")
        return info

    def texture(self, tex: Texture) -> int:
        key = id(tex.data) if tex.data is not None else id(tex.image)
        if key not in self._image_ids:
            if tex.data is not None and tex.mime_type in IMAGE_MIME_TYPES.values():
                data, mime = tex.data, tex.mime_type  # the file's own PNG/JPEG bytes
            else:
                image = tex.image
                if image.mode not in ("L", "LA", "RGB", "RGBA"):
                    image = image.convert("RGBA" if "A" in image.getbands() else "RGB")
                buf = io.BytesIO()
                image.save(buf, format="PNG")
                data, mime = buf.getvalue(), "image/png"
            self.images.append({"bufferView": self.view(data, None), "mimeType": mime})
            self._image_ids[key] = len(self.images) - 1
        sampler = dict(_DEFAULT_SAMPLER, **(tex.sampler or {}))
        skey = json.dumps(sampler, sort_keys=True)
        if skey not in self._sampler_ids:
            self.samplers.append(sampler)
            self._sampler_ids[skey] = len(self.samplers) - 1
        self.textures.append({"source": self._image_ids[key], "sampler": self._sampler_ids[skey]})
        return len(self.textures) - 1

    def material(self, mat: Material) -> int:
        if id(mat) in self._material_ids:
            return self._material_ids[id(mat)]
        pbr: dict[str, Any] = {
            "baseColorFactor": [float(x) for x in mat.base_color_factor],
            "metallicFactor": float(mat.metallic_factor),
            "roughnessFactor": float(mat.roughness_factor),
        }
        if mat.base_color_texture is not None:
            pbr["baseColorTexture"] = self.texture_info(mat.base_color_texture)
        if mat.metallic_roughness_texture is not None:
            pbr["metallicRoughnessTexture"] = self.texture_info(mat.metallic_roughness_texture)
        out: dict[str, Any] = {"pbrMetallicRoughness": pbr}
        if mat.name:
            out["name"] = str(mat.name)
        if mat.normal_texture is not None:
            scale = {"scale": float(mat.normal_scale)} if mat.normal_scale != 1.0 else {}
            out["normalTexture"] = self.texture_info(mat.normal_texture, **scale)
        if mat.occlusion_texture is not None:
            out["occlusionTexture"] = self.texture_info(mat.occlusion_texture)
        if mat.emissive_texture is not None:
            out["emissiveTexture"] = self.texture_info(mat.emissive_texture)
        if mat.height_texture is not None:
            out["extras"] = {"bumptool": {"heightTexture": self.texture_info(
                mat.height_texture, scale=float(mat.height_scale))}}
        if any(mat.emissive_factor):
            out["emissiveFactor"] = [float(x) for x in mat.emissive_factor]
        if mat.alpha_mode and mat.alpha_mode != "OPAQUE":
            out["alphaMode"] = mat.alpha_mode
            if mat.alpha_mode == "MASK" and mat.alpha_cutoff is not None:
                out["alphaCutoff"] = float(mat.alpha_cutoff)
        if mat.double_sided:
            out["doubleSided"] = True
        self.materials.append(out)
        self._material_ids[id(mat)] = len(self.materials) - 1
        return len(self.materials) - 1


def _tangents_for_file(tangents: np.ndarray, normals: np.ndarray | None) -> np.ndarray:
    """Unit xyz and w exactly ±1, as the glTF spec (and its validator) requires."""
    xyz = tangents[:, :3].astype(np.float64)
    length = np.linalg.norm(xyz, axis=1)
    bad = ~np.isfinite(length) | (length < 1e-12)
    if bad.any():
        # Any unit vector orthogonal to the normal keeps the file valid for such vertices.
        n = normals[bad].astype(np.float64) if normals is not None else np.tile([0, 0, 1.0], (
            int(bad.sum()), 1))
        helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
        xyz[bad] = np.cross(n, helper)
    w = np.where(tangents[:, 3] < 0, -1.0, 1.0)
    return np.concatenate([unit_or_default(xyz, (1.0, 0.0, 0.0)), w[:, None]], axis=1).astype(
        np.float32
    )


def glb_bytes(meshes: list[MeshData]) -> bytes:
    """The GLB file for ``meshes``: one mesh and one node each, one binary buffer."""
    if not meshes:
        raise ValueError("write_glb needs at least one mesh")
    builder = _GlbBuilder()
    gltf_meshes, nodes = [], []
    for mesh in meshes:
        if mesh.face_count == 0:
            raise ValueError(f"mesh '{mesh.name}' has no faces")
        attributes = {
            "POSITION": builder.accessor(mesh.positions.astype(np.float32), "VEC3", _ARRAY_BUFFER,
                                         minmax=True),
        }
        normals = None
        if mesh.normals is not None:
            normals = unit_or_default(mesh.normals, (0.0, 0.0, 1.0))
            attributes["NORMAL"] = builder.accessor(normals, "VEC3", _ARRAY_BUFFER)
        if mesh.uvs is not None:
            uv = mesh.uvs.astype(np.float32).copy()
            uv[:, 1] = 1.0 - uv[:, 1]  # MeshData v runs up; glTF v runs down
            attributes["TEXCOORD_0"] = builder.accessor(uv, "VEC2", _ARRAY_BUFFER)
        if mesh.tangents is not None:
            attributes["TANGENT"] = builder.accessor(
                _tangents_for_file(mesh.tangents, normals), "VEC4", _ARRAY_BUFFER
            )
        # uint16 indices while every index stays below 65535 (the primitive-restart value).
        index_type = np.uint16 if mesh.vertex_count <= 65535 else np.uint32
        primitive: dict[str, Any] = {
            "attributes": attributes,
            "indices": builder.accessor(mesh.faces.reshape(-1).astype(index_type), "SCALAR",
                                        _ELEMENT_ARRAY_BUFFER),
            "mode": 4,
        }
        if isinstance(mesh.material, Material):
            primitive["material"] = builder.material(mesh.material)
        gltf_meshes.append({"name": mesh.name, "primitives": [primitive]})
        nodes.append({"name": mesh.name, "mesh": len(gltf_meshes) - 1})

    doc: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": f"bumptool {__version__}"},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": gltf_meshes,
        "accessors": builder.accessors,
        "bufferViews": builder.views,
        "buffers": [{"byteLength": builder.size}],
    }
    for key, items in (("materials", builder.materials), ("textures", builder.textures),
                       ("images", builder.images), ("samplers", builder.samplers)):
        if items:
            doc[key] = items
    if builder.extensions:
        doc["extensionsUsed"] = sorted(builder.extensions)
    binary = b"".join(builder.chunks)
    binary += b"\0" * ((-len(binary)) % 4)
    json_bytes = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    json_bytes += b" " * ((-len(json_bytes)) % 4)
    total = 12 + 8 + len(json_bytes) + 8 + len(binary)
    return b"".join([
        struct.pack("<4sII", _GLB_MAGIC, 2, total),
        struct.pack("<II", len(json_bytes), _CHUNK_JSON), json_bytes,
        struct.pack("<II", len(binary), _CHUNK_BIN), binary,
    ])


def write_glb(path: str | Path, meshes: list[MeshData]) -> Path:
    """Write ``meshes`` as a glTF 2.0 GLB, atomically (temporary file, then rename).

    Per mesh: POSITION (with min/max), NORMAL, TEXCOORD_0 (glTF v = 1 - v), TANGENT (float
    VEC4, w = ±1) where present, uint16/uint32 indices; materials, textures (the input's own
    PNG/JPEG bytes, other images as PNG), KHR_texture_transform, samplers, carried over from
    ``MeshData.material`` (a ``Material``); a height map in the material's
    ``extras.bumptool.heightTexture``.
    """
    data = glb_bytes(meshes)
    path = Path(path)
    with atomic_output(path) as tmp:
        tmp.write_bytes(data)
    return path
