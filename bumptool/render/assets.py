"""CPU-side resolution of scene objects: meshes ready to draw, texture images, derived normal maps.

No GL here. Meshes get normals (``geometry.vertex_normals`` when missing, as ``bake``) and
tangents (the file's TANGENT when present, else MikkTSpace from
:mod:`bumptool.preprocess.tangents`). Texture images come
back as numpy arrays with row 0 at the top of the image (flip them for GL). A normal map a
technique needs but no file provides is derived from the height map with the bake module and
cached by content hash in the derived cache (:mod:`bumptool.render.cache`).
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError
from bumptool.preprocess.geometry import NORMAL_WEIGHTING, SEAM_TOLERANCE, Weighting, face_areas
from bumptool.preprocess.mesh import MeshData
from bumptool.render.scene import BUILTIN_MESHES, Scene, SceneObject

# The classic derived normal map: baked at strength DERIVED_RELIEF x the width (a slope of
# 0.01 dh/du per UV unit), what a technique's `strength` override of 1 shows on a derived map.
DERIVED_RELIEF = 0.01
BUILTIN_PLANE_SUBDIVISIONS = 8


@dataclass(frozen=True)
class TextureSource:
    """A resolved texture: a file path or an in-memory array, and the key the caches use.
    ``convention``: how a normal map stores green ("directx": flipped to OpenGL's when loaded)."""

    key: str
    path: Path | None = None
    array: np.ndarray | None = None
    convention: str = "opengl"

    def with_convention(self, convention: str) -> TextureSource:
        if convention == self.convention:
            return self
        base = self.key.removesuffix(f"|{self.convention}")
        key = base if convention == "opengl" else f"{base}|{convention}"
        return TextureSource(key=key, path=self.path, array=self.array, convention=convention)


def _builtin(name: str) -> MeshData:
    if name == "plane":
        from bumptool.preprocess.primitives import plane

        # 8 x 8 quads (128 triangles) rather than 2: the same flat square for every technique,
        # but enough patches for displacement to reach its triangle budget (GL caps a patch at
        # level 64, which leaves a 2-triangle plane at 12 288 triangles).
        return plane(subdivisions=BUILTIN_PLANE_SUBDIVISIONS)
    if name == "sphere":
        from bumptool.preprocess.primitives import uv_sphere

        return uv_sphere()
    if name == "teapot":
        from bumptool.preprocess.teapot import teapot

        return teapot()
    raise InputError(f"unknown built-in mesh {name!r} (known: {', '.join(BUILTIN_MESHES)})")


def prepare_mesh(mesh: MeshData) -> tuple[MeshData, list[str]]:
    """The mesh with normals, UVs and tangents filled in, and notices about what was made up."""
    notices: list[str] = []
    if mesh.face_count == 0:
        raise InputError(f"mesh {mesh.name!r} has no faces")
    if mesh.normals is None:
        from bumptool.preprocess.geometry import vertex_normals

        mesh = mesh.copy(normals=vertex_normals(mesh.positions, mesh.faces))
        notices.append(f"mesh {mesh.name!r}: computed vertex normals")
    if mesh.uvs is None:
        notices.append(f"mesh {mesh.name!r} has no UVs: textures are constant (bake mesh unwraps)")
        zeros = np.zeros((mesh.vertex_count, 2), np.float32)
        tangents = np.tile(np.array([1.0, 0.0, 0.0, 1.0], np.float32), (mesh.vertex_count, 1))
        return mesh.copy(uvs=zeros, tangents=tangents), notices
    if mesh.tangents is None:
        from bumptool.preprocess.tangents import generate_tangents

        mesh, _stats = generate_tangents(mesh)
    return mesh, notices


class AssetCache:
    """Meshes and images resolved for scene objects, each computed once per key."""

    def __init__(self) -> None:
        self._meshes: dict[Any, tuple[MeshData, list[str]]] = {}
        self._bounds: dict[Any, tuple[np.ndarray, np.ndarray]] = {}
        self._sets: dict[str, Any] = {}
        self._files: dict[str, tuple[tuple[int, int], TextureSource]] = {}
        self._derived_slopes: dict[str, tuple[float, float, float, float]] = {}
        self.notices: list[str] = []

    # meshes -------------------------------------------------------------------------------
    def mesh_key(self, obj: SceneObject) -> Any:
        mesh = obj.mesh
        if isinstance(mesh, MeshData):
            return ("data", id(mesh))
        if isinstance(mesh, str) and mesh in BUILTIN_MESHES:
            return ("builtin", mesh)
        path = Path(mesh)
        try:
            stat = path.stat()
        except OSError:
            raise InputError("no such mesh file", path) from None
        return ("file", str(path.resolve()), stat.st_mtime_ns, stat.st_size, obj.mesh_index)

    def mesh(self, obj: SceneObject) -> MeshData:
        """The object's drawable mesh (normals, UVs and tangents present), cached."""
        key = self.mesh_key(obj)
        if key not in self._meshes:
            source = obj.mesh
            if isinstance(source, MeshData):
                raw = source
            elif isinstance(source, str) and source in BUILTIN_MESHES:
                raw = _builtin(source)
            else:
                from bumptool.preprocess import meshio

                meshes = meshio.load_meshes(Path(source), notice=self.notices.append)
                if not 0 <= obj.mesh_index < len(meshes):
                    raise InputError(
                        f"mesh_index {obj.mesh_index} is out of range (the file holds {len(meshes)} meshes)",
                        source,
                    )
                raw = meshes[obj.mesh_index]
            prepared, notices = prepare_mesh(raw)
            self.notices.extend(notices)
            # Keep the source object alive so id()-based keys stay unique.
            self._meshes[key] = (prepared, [source])
        return self._meshes[key][0]

    def mesh_bounds(self, obj: SceneObject) -> tuple[np.ndarray, np.ndarray]:
        """Object-space bounds (lo, hi) of :meth:`mesh`, computed once per mesh (draws ask every frame)."""
        key = self.mesh_key(obj)
        bounds = self._bounds.get(key)
        if bounds is None:
            positions = self.mesh(obj).positions
            bounds = self._bounds[key] = (positions.min(axis=0), positions.max(axis=0))
        return bounds

    # textures -----------------------------------------------------------------------------
    def texture_sources(self, obj: SceneObject, needs: frozenset[str] = frozenset()) -> dict[str, TextureSource]:
        """Role → source for the object's maps (set first, explicit textures override).

        A normal map is derived from the height map when ``"normal"`` is needed and only a
        height map is available (or the height map was overridden without a normal map). Derived
        maps and a texture set's own normal map (baked from its height map) are recorded with
        their slope scale (:meth:`normal_map_slope`), so techniques scale them to the relief.
        """
        sources: dict[str, TextureSource] = {}
        if obj.texture_set:
            files = self._sets.get(obj.texture_set)
            if files is None:
                from bumptool.preprocess.textures import texture_set

                files = self._sets[obj.texture_set] = texture_set(obj.texture_set)
            for role in ("diffuse", "height", "normal"):
                sources[role] = self.file_source(getattr(files, role))
            # the set's normal map is baked from its height map at a known strength: derived
            slope = float(files.strength) / max(int(files.size), 1)
            self._derived_slopes[sources["normal"].key] = (slope, slope, slope, slope)
        explicit = {role: value for role, value in obj.textures.items() if value is not None}
        for role, value in explicit.items():
            if isinstance(value, (str, Path)):
                sources[role] = self.file_source(value)
            else:
                sources[role] = as_source(value)
        if "height" in explicit and "normal" not in explicit:
            sources.pop("normal", None)  # the set's normal map belongs to the set's height map
        if "normal" in explicit and obj.normal_convention != "opengl":  # a set's own maps are bumptool's: OpenGL
            sources["normal"] = sources["normal"].with_convention(obj.normal_convention)
        if "normal" in needs and "normal" not in sources and "height" in sources:
            key = f"derived:{sources['height'].key}:{obj.normal_strength}"
            derived = self._files.get(key)
            if derived is None:
                path, strength, (rows, columns) = derived_normal_map(
                    sources["height"], obj.normal_strength, self.notices.append, with_slope=True)
                derived = ((0, 0), file_source(path))
                self._files[key] = derived
                # per UV unit: the stored slopes, and what a strength override of 1 shows (the
                # classic bake at 1 % of the width, or the object's own normal_strength)
                classic = DERIVED_RELIEF * columns if obj.normal_strength is None else strength
                self._derived_slopes[derived[1].key] = (
                    strength / columns, strength / rows, classic / columns, classic / rows)
            sources["normal"] = derived[1]
        return sources

    def normal_map_slope(self, source: TextureSource | None) -> tuple[float, float, float, float]:
        """(k_u, k_v, c_u, c_v) of a normal map derived from the height map (see
        :meth:`texture_sources`): it stores the slopes k_u dh/du, k_v dh/dv; a technique's
        strength override of 1 shows c dh (the classic bake: a set's own strength, or 1 % of the
        width for bumptool's derived maps). Zeros for a given map or None."""
        zero = (0.0, 0.0, 0.0, 0.0)
        return self._derived_slopes.get(source.key, zero) if source is not None else zero

    def file_source(self, path: str | Path) -> TextureSource:
        """:func:`file_source`, memoised while the file's mtime and size stay the same."""
        name = os.fspath(path)
        try:
            stat = os.stat(name)
        except OSError:
            raise InputError("no such texture file", path) from None
        stamp = (stat.st_mtime_ns, stat.st_size)
        cached = self._files.get(name)
        if cached is not None and cached[0] == stamp:
            return cached[1]
        source = file_source(path)
        self._files[name] = (stamp, source)
        return source


def file_source(path: str | Path) -> TextureSource:
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        raise InputError("no such texture file", path) from None
    if path.is_dir():
        raise InputError("is a directory, not a texture file", path)
    return TextureSource(key=f"file:{path.resolve()}:{stat.st_mtime_ns}:{stat.st_size}", path=path)


def array_source(array: np.ndarray) -> TextureSource:
    array = np.ascontiguousarray(array)
    digest = hashlib.blake2b(array.tobytes(), digest_size=16)
    digest.update(str((array.shape, array.dtype.str)).encode())
    return TextureSource(key=f"array:{digest.hexdigest()}", array=array)


def as_source(value: Any) -> TextureSource:
    if isinstance(value, TextureSource):
        return value
    if isinstance(value, (str, Path)):
        return file_source(value)
    if hasattr(value, "convert") and hasattr(value, "size"):  # a PIL image
        value = np.asarray(value)
    if isinstance(value, np.ndarray):
        return array_source(value)
    raise InputError(f"cannot use {type(value).__name__} as a texture (a path or an image array)")


def load_colour(source: TextureSource) -> np.ndarray:
    """(H, W, 3|4) uint8 (or (H, W, 3) float32 in [0, 1] for 16-bit data), row 0 = top."""
    if source.array is not None:
        array = source.array
    else:
        from bumptool.preprocess.imageio import open_image

        image = open_image(source.path)
        try:
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                array = np.asarray(image).astype(np.float32)
                array = array / (65535.0 if image.mode != "F" else max(float(array.max()), 1e-12))
            else:
                wanted = "RGBA" if "A" in image.mode else "RGB"
                # no converted copy when the image already is RGB(A): at the pixel budget that
                # is 200-270 MB less at the peak
                array = np.asarray(image if image.mode == wanted else image.convert(wanted))
        finally:
            image.close()
    if array.ndim == 2:
        array = np.repeat(array[:, :, None], 3, axis=2)
    if array.dtype == np.uint16:
        array = array.astype(np.float32) / 65535.0
    if array.dtype != np.uint8 and array.dtype != np.float32:
        array = array.astype(np.float32)
    return np.ascontiguousarray(array)


def load_normal(source: TextureSource) -> np.ndarray:
    """(H, W, 3) uint8 or float32 tangent-space normal map in the OpenGL convention (green =
    +v), row 0 = top. Two-channel maps (BC5/RG data: LA images, (H, W, 2) arrays, or RGB with
    a blue channel that is 0 everywhere) get z = sqrt(1 - x^2 - y^2) reconstructed; a DirectX
    map (``source.convention``) has its green flipped."""
    if source.array is not None:
        array = np.asarray(source.array)
    else:
        from bumptool.preprocess.imageio import open_image

        image = open_image(source.path)
        try:
            if image.mode in ("LA", "La"):
                array = np.asarray(image.convert("LA"))
            elif image.mode in ("I;16", "I;16B", "I;16L", "I", "F", "L", "P", "1"):
                array = load_colour(source)
            else:
                array = np.asarray(image if image.mode == "RGB" else image.convert("RGB"))
        finally:
            image.close()
    if array.ndim == 2:
        array = np.repeat(array[:, :, None], 3, axis=2)
    scale = 255.0 if array.dtype == np.uint8 else (65535.0 if array.dtype == np.uint16 else 1.0)
    two_channel = array.shape[2] == 2 or (array.shape[2] >= 3 and not np.any(array[..., 2]))
    if array.shape[2] == 4 and not two_channel:
        array = array[..., :3]
    if two_channel:
        xy = array[..., :2].astype(np.float32) / scale * 2.0 - 1.0
        z = np.sqrt(np.clip(1.0 - (xy * xy).sum(axis=2), 0.0, 1.0))
        array = np.concatenate([xy * 0.5 + 0.5, z[..., None] * 0.5 + 0.5], axis=2).astype(np.float32)
        scale = 1.0
    elif array.dtype not in (np.uint8, np.float32):
        array = (array.astype(np.float32) / scale).astype(np.float32)
        scale = 1.0
    array = np.array(array[..., :3], copy=True)
    if source.convention == "directx":
        array[..., 1] = (255 - array[..., 1]) if array.dtype == np.uint8 else (1.0 - array[..., 1])
    return np.ascontiguousarray(array)


def texture_transform_matrix(transform: dict) -> np.ndarray:
    """(3, 3) float64 affine map of bumptool's v-up UVs for a ``KHR_texture_transform``
    (``offset``, ``rotation`` in radians, ``scale``; defined in glTF's v-down UV space, uv' =
    T R S uv there, so here F (T R S) F with F: v -> 1 - v). ValueError for malformed values."""
    def numbers(key: str, default: tuple[float, ...]) -> tuple[float, ...]:
        value = transform.get(key, default)
        value = tuple(value) if isinstance(value, (list, tuple)) else (value,)
        if len(value) != len(default) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
            raise ValueError(f"{key} must be {len(default)} finite numbers, got {transform.get(key)!r}")
        return tuple(float(v) for v in value)

    (ox, oy), (rotation,), (sx, sy) = numbers("offset", (0.0, 0.0)), numbers("rotation", (0.0,)), numbers("scale", (1.0, 1.0))
    c, s = math.cos(rotation), math.sin(rotation)
    t = np.array([[1.0, 0.0, ox], [0.0, 1.0, oy], [0.0, 0.0, 1.0]])
    r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    scale = np.diag([sx, sy, 1.0])
    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, 1.0]])
    matrix = flip @ t @ r @ scale @ flip
    if abs(np.linalg.det(matrix[:2, :2])) < 1e-12:
        raise ValueError(f"scale {[sx, sy]} collapses the UVs")
    return matrix


def uv_stretch(mesh: MeshData) -> np.ndarray:
    """(N,) float64 |dP/dv| / |dP/du| per vertex: the world length per unit of v over that per
    unit of u, from each face's exact affine map (area-weighted over the faces at a vertex; 1
    where the UVs are degenerate)."""
    p = mesh.positions.astype(np.float64)
    uv = mesh.uvs.astype(np.float64)
    f = mesh.faces.astype(np.int64)
    dp1, dp2 = p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]
    du1, du2 = uv[f[:, 1]] - uv[f[:, 0]], uv[f[:, 2]] - uv[f[:, 0]]
    det = du1[:, 0] * du2[:, 1] - du1[:, 1] * du2[:, 0]
    ok = np.abs(det) > 1e-20
    safe = np.where(ok, det, 1.0)[:, None]
    pu = (dp1 * du2[:, 1:2] - dp2 * du1[:, 1:2]) / safe
    pv = (dp2 * du1[:, 0:1] - dp1 * du2[:, 0:1]) / safe
    weight = np.where(ok, face_areas(p, f), 0.0)
    corners = f.reshape(-1)
    sums = [np.bincount(corners, np.repeat(weight * np.linalg.norm(d, axis=1), 3), minlength=len(p)) for d in (pu, pv)]
    return np.where(sums[0] > 1e-20, sums[1] / np.maximum(sums[0], 1e-20), 1.0)


def transform_uvs(mesh: MeshData, matrix: np.ndarray) -> MeshData:
    """``mesh`` with its UVs mapped by the affine (3, 3) ``matrix`` (v-up). Tangents given with
    the mesh follow the new +u: with A the linear part, dP/du' = A^-1[0, 0] dP/du + A^-1[1, 0]
    dP/dv, i.e. t' = normalize(A^-1[0, 0] t + A^-1[1, 0] (|dP/dv| / |dP/du|) b) (:func:`uv_stretch`),
    and the handedness times sign(det A)."""
    uvs = mesh.uvs.astype(np.float64) @ matrix[:2, :2].T + matrix[:2, 2]
    tangents = mesh.tangents
    if tangents is not None and mesh.normals is not None:
        linear = matrix[:2, :2]
        inverse = np.linalg.inv(linear)
        t = tangents[:, :3].astype(np.float64)
        w = np.where(tangents[:, 3] < 0.0, -1.0, 1.0)
        b = w[:, None] * np.cross(mesh.normals.astype(np.float64), t)
        stretch = uv_stretch(mesh) if abs(inverse[1, 0]) > 1e-12 else np.ones(len(t))
        turned = inverse[0, 0] * t + (inverse[1, 0] * stretch)[:, None] * b
        length = np.linalg.norm(turned, axis=1, keepdims=True)
        turned = np.where(length > 1e-12, turned / np.maximum(length, 1e-12), t)
        w = w * (1.0 if np.linalg.det(linear) > 0.0 else -1.0)
        tangents = np.concatenate([turned, w[:, None]], axis=1).astype(np.float32)
    return mesh.copy(uvs=uvs.astype(np.float32), tangents=tangents)


def load_height(source: TextureSource) -> np.ndarray:
    """(H, W) float32 in [0, 1], row 0 = top (colour images → luminance, as ``bake normal``)."""
    if source.array is None:
        from bumptool.preprocess.imageio import read_height

        height, _notices = read_height(source.path)
        return height
    array = source.array
    if array.ndim == 3:
        channels = array[..., :3].astype(np.float32)
        array = channels @ np.array([0.2126, 0.7152, 0.0722], np.float32)
        scale = 255.0 if source.array.dtype == np.uint8 else 1.0
        return (array / scale).astype(np.float32)
    if array.dtype == np.uint8:
        return array.astype(np.float32) / 255.0
    if array.dtype == np.uint16:
        return array.astype(np.float32) / 65535.0
    return np.clip(array.astype(np.float32), 0.0, 1.0)


def derived_normal_map(
    height: TextureSource, strength: float | None = None, notice: Callable[[str], None] | None = None,
    *, with_slope: bool = False,
):
    """A normal map PNG baked from ``height`` like ``bumptool bake normal`` (central filter,
    wrapping), cached by the height's content and the strength in the derived cache
    (:mod:`bumptool.render.cache`: verified on use, regenerated with a ``notice`` when damaged,
    bounded in size). ``strength`` None: the one that gives the steepest texel slope 1 (45
    degrees), so the 8 bits hold the field's slopes as finely as they can (at most the map's
    size: a flat map). ``with_slope``: return (path, strength, (rows, columns)); the map's slopes
    are then k_u dh/du, k_v dh/dv per UV unit with k = strength / columns, strength / rows: the
    shaders recover dh/d(uv) from them and scale it to the object's relief (lib/relief.glsl),
    whatever the map's resolution."""
    from bumptool.preprocess import normalmap
    from bumptool.render.cache import cached_entry

    h = load_height(height)
    if strength is None:
        steepest = max(float(np.abs(np.roll(h, -1, axis) - np.roll(h, 1, axis)).max()) / 2.0 for axis in (0, 1))
        strength = min(1.0 / steepest if steepest > 0.0 else math.inf, float(max(h.shape)))
    digest = hashlib.blake2b(np.ascontiguousarray(h).tobytes(), digest_size=16)
    digest.update(f"{h.shape}:{float(strength)!r}:central:wrap:v1".encode())

    def write(path: Path) -> None:
        normalmap.write_normal_png(h, path, strength=float(strength), filter="central", wrap=True)

    path = cached_entry(f"normal-{digest.hexdigest()}.png", h.shape[1], h.shape[0], write, notice)
    if with_slope:
        return path, float(strength), (max(h.shape[0], 1), max(h.shape[1], 1))
    return path


def scene_bounds(scene: Scene, cache: AssetCache) -> tuple[np.ndarray, np.ndarray]:
    """World-space axis-aligned bounds (lo, hi) of the visible objects."""
    lows, highs = [], []
    for obj in scene.objects:
        if not obj.visible:
            continue
        lo, hi = cache.mesh_bounds(obj)
        corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        world = (obj.transform.matrix() @ corners.T).T[:, :3]
        lows.append(world.min(axis=0))
        highs.append(world.max(axis=0))
    if not lows:
        return np.zeros(3), np.zeros(3)
    return np.min(lows, axis=0), np.max(highs, axis=0)


@dataclass
class WeldedAttributes:
    """Per-position data that lets displacement stay watertight across UV seams.

    Vertices split at UV seams (same position, different UV) would sample different heights and
    open cracks; these give every copy of a position the same data:

    - ``uv``: (N, 2) float32, the UV of the first vertex at the same position (for corners);
    - ``normal``: (N, 3) float32, the weighted (angle, by default) normal of all vertices at
      that position;
    - ``edge_uvs``: (M, 3, 2, 2) float32: for face f and edge i (opposite corner i, from corner
      (i+1)%3 to (i+2)%3), the UVs of its two endpoints as seen by the edge's first face (its
      "owner"), so both faces along an edge sample the same heights;
    - ``closed``: every welded edge is shared by exactly two faces that traverse it in opposite
      directions, and the faces enclose a positive volume: a closed surface wound outwards, whose
      back faces, seen from outside, are hidden behind its front.
    """

    uv: np.ndarray
    normal: np.ndarray
    edge_uvs: np.ndarray
    closed: bool = False


def welded_attributes(mesh: MeshData, tolerance: float = SEAM_TOLERANCE,
                      weighting: Weighting = NORMAL_WEIGHTING) -> WeldedAttributes:
    """Compute :class:`WeldedAttributes`; positions within ``tolerance`` x the bounding-box
    diagonal (``geometry.SEAM_TOLERANCE`` by default, as the viewer's seam overlay) count as
    the same, and each group's normal is the ``weighting``-weighted sum of its corners' normals."""
    from bumptool.preprocess import geometry

    positions = mesh.positions.astype(np.float64)
    faces = mesh.faces.astype(np.int64)
    uvs = mesh.uvs if mesh.uvs is not None else np.zeros((mesh.vertex_count, 2), np.float32)
    pid = geometry.weld(positions, tolerance)
    first_vertex = geometry.first_of_each(pid)
    weld_uv = uvs[first_vertex[pid]].astype(np.float32)
    groups = len(first_vertex)
    if mesh.normals is None:
        weld_normal = geometry.vertex_normals(positions, faces, weighting, weld=pid)
    else:
        normals = mesh.normals.astype(np.float64)
        summed = geometry.vertex_normals(positions, faces, weighting, weld=pid,
                                         corner_normals=normals[faces], default=(0.0, 0.0, 0.0))
        # a group whose corners cancel (or a lone vertex) keeps its first vertex's normal
        vanished = ~summed.any(axis=1)
        summed[vanished] = normals[first_vertex[pid[vanished]]]
        weld_normal = summed.astype(np.float32)

    # Edges: edge i of face f runs from corner (i+1)%3 to (i+2)%3.
    a_corner = faces[:, [1, 2, 0]]  # (M, 3) vertex at the edge's start
    b_corner = faces[:, [2, 0, 1]]
    pa, pb = pid[a_corner], pid[b_corner]
    keys = np.roll(geometry.edge_keys(pid[faces]), -1, axis=1).reshape(-1)  # edge i: (i+1, i+2)
    _, owner, inverse = np.unique(keys, return_index=True, return_inverse=True)
    uv_a = uvs[a_corner].reshape(-1, 2)
    uv_b = uvs[b_corner].reshape(-1, 2)
    a_is_min = (pa <= pb).reshape(-1)
    uv_at_min = np.where(a_is_min[:, None], uv_a, uv_b)
    uv_at_max = np.where(a_is_min[:, None], uv_b, uv_a)
    dom_min = uv_at_min[owner[inverse.reshape(-1)]]
    dom_max = uv_at_max[owner[inverse.reshape(-1)]]
    dom_a = np.where(a_is_min[:, None], dom_min, dom_max)
    dom_b = np.where(a_is_min[:, None], dom_max, dom_min)
    edge_uvs = np.stack([dom_a, dom_b], axis=1).reshape(len(faces), 3, 2, 2).astype(np.float32)
    # Closed: every welded edge in exactly two faces, traversed once each way (consistently
    # wound), enclosing a positive volume (wound outwards, counter-clockwise seen from outside).
    closed = bool(len(faces)) and bool(np.all(np.bincount(inverse.reshape(-1)) == 2))
    if closed:
        directed = (pa.astype(np.int64) * groups + pb).reshape(-1)
        p0, p1, p2 = positions[faces[:, 0]], positions[faces[:, 1]], positions[faces[:, 2]]
        volume = float(np.einsum("ij,ij->", p0, np.cross(p1, p2))) / 6.0
        closed = len(np.unique(directed)) == len(directed) and volume > 0.0
    return WeldedAttributes(weld_uv, weld_normal, edge_uvs, closed)
