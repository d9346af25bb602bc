"""The mesh record every layer shares: flat numpy arrays with documented shapes and dtypes, and
the material and texture records the file readers and the GLB writer carry with it."""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError
from bumptool.fileio import check_input_file


@dataclass
class MeshData:
    """One indexed triangle mesh.

    Conventions (used everywhere in bumptool):

    - ``positions``: (N, 3) float32, object space.
    - ``faces``: (M, 3) uint32 vertex indices, counter-clockwise front faces.
    - ``normals``: (N, 3) float32 unit vectors, or None.
    - ``uvs``: (N, 2) float32 in the OpenGL convention: v runs UP the image, (0, 0) is the
      bottom-left texel (glTF files store 1 - v; the glTF reader and writer convert).
    - ``tangents``: (N, 4) float32: xyz a unit tangent along +u, w = ±1 the handedness, so that
      ``bitangent = w * cross(normal, tangent.xyz)`` points along +v (MikkTSpace / glTF).
    - ``material``: a :class:`Material` (base colour, normal map, ...) read from the input and
      written to the output, or None.
    """

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    tangents: np.ndarray | None = None
    name: str = "mesh"
    material: Material | None = None
    extras: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Values past float32's range become inf (no warning): the loaders' checks name them.
        with np.errstate(over="ignore"):
            self.positions = np.ascontiguousarray(self.positions, dtype=np.float32).reshape(-1, 3)
            self.faces = np.ascontiguousarray(self.faces, dtype=np.uint32).reshape(-1, 3)
            if self.normals is not None:
                self.normals = np.ascontiguousarray(self.normals, dtype=np.float32).reshape(-1, 3)
            if self.uvs is not None:
                self.uvs = np.ascontiguousarray(self.uvs, dtype=np.float32).reshape(-1, 2)
            if self.tangents is not None:
                self.tangents = np.ascontiguousarray(self.tangents, dtype=np.float32).reshape(
                    -1, 4)

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    @property
    def face_count(self) -> int:
        return len(self.faces)

    def copy(self, **changes: Any) -> MeshData:
        """A shallow copy with some fields replaced."""
        return replace(self, **changes)

    def bitangents(self) -> np.ndarray:
        """(N, 3) float32 bitangents ``w * cross(normal, tangent)``; needs normals and tangents."""
        if self.normals is None or self.tangents is None:
            raise ValueError("bitangents need normals and tangents")
        return (np.cross(self.normals, self.tangents[:, :3]) * self.tangents[:, 3:4]).astype(
            np.float32
        )


@dataclass
class Texture:
    """An image used by a material. ``image`` is a PIL image; ``sampler`` the glTF sampler dict."""

    image: Any
    sampler: dict | None = None
    name: str | None = None
    #: the file's encoded bytes and their MIME type, when PNG or JPEG: written as they are
    data: bytes | None = None
    mime_type: str | None = None
    #: KHR_texture_transform (glTF v-down UV space): offset, scale, rotation, texCoord
    transform: dict | None = None


@dataclass
class Material:
    """The glTF metallic-roughness material fields bumptool carries from input to output."""

    name: str | None = None
    base_color_factor: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_color_texture: Texture | None = None
    metallic_factor: float = 1.0
    roughness_factor: float = 1.0
    metallic_roughness_texture: Texture | None = None
    normal_texture: Texture | None = None
    normal_scale: float = 1.0
    occlusion_texture: Texture | None = None
    emissive_texture: Texture | None = None
    emissive_factor: tuple[float, float, float] = (0.0, 0.0, 0.0)
    alpha_mode: str = "OPAQUE"
    alpha_cutoff: float | None = None
    double_sided: bool = False
    #: a height map (OBJ ``bump``/``disp``); glTF has no slot, our GLBs keep it in the
    #: material's extras as ``bumptool.heightTexture``
    height_texture: Texture | None = None
    height_scale: float = 1.0
    extras: dict = field(default_factory=dict)


#: the image formats whose bytes a GLB embeds as they are (Pillow format name -> MIME type)
IMAGE_MIME_TYPES = {"PNG": "image/png", "JPEG": "image/jpeg"}


def texture_from_bytes(raw: bytes, what: str, path: Path) -> Texture:
    """A ``Texture`` from encoded image bytes (kept when PNG or JPEG); InputError if undecodable."""
    from PIL import Image

    from bumptool.preprocess.imageio import check_pixel_budget

    try:
        with warnings.catch_warnings():  # sizes past Pillow's warning threshold meet our budget below
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            image = Image.open(io.BytesIO(raw))
    except Image.DecompressionBombError as error:
        raise InputError(f"{what}: {error}; refusing to decode it", path) from None
    except Exception as error:  # noqa: BLE001 - Pillow raises many types
        raise InputError(
            f"{what} could not be decoded ({type(error).__name__}: {error})", path
        ) from None
    try:
        check_pixel_budget(image.width, image.height, path)  # from the header, before decoding
    except InputError as error:
        raise InputError(f"{what}: {error.problem}", path) from None
    try:
        image.load()
    except Exception as error:  # noqa: BLE001 - Pillow raises many types
        raise InputError(
            f"{what} could not be decoded ({type(error).__name__}: {error})", path
        ) from None
    mime = IMAGE_MIME_TYPES.get(image.format or "")
    return Texture(image=image, data=raw if mime else None, mime_type=mime)


def read_texture_file(path: Path) -> Texture:
    """A texture image file, checked as an input file and decoded."""
    raw = check_input_file(path).read_bytes()
    return texture_from_bytes(raw, "the image", path)


def unit_or_default(vectors: np.ndarray, default: tuple[float, ...]) -> np.ndarray:
    """(N, K) float32 unit rows of ``vectors``; zero, tiny or non-finite rows become ``default``."""
    vectors = np.asarray(vectors, dtype=np.float64)
    length = np.linalg.norm(vectors, axis=1, keepdims=True)
    bad = ~np.isfinite(length[:, 0]) | (length[:, 0] < 1e-12)
    out = vectors / np.where(bad[:, None], 1.0, length)
    out[bad] = default
    return out.astype(np.float32)


def transform_mesh(mesh: MeshData, matrix: np.ndarray) -> MeshData:
    """Apply a 4x4 node transform: positions, normals (inverse transpose), tangents, winding."""
    matrix = np.asarray(matrix, dtype=np.float64)
    if np.allclose(matrix, np.eye(4)):
        return mesh
    linear = matrix[:3, :3]
    positions = mesh.positions.astype(np.float64) @ linear.T + matrix[:3, 3]
    det = np.linalg.det(linear)
    normals = tangents = None
    if mesh.normals is not None:
        inv_t = np.linalg.inv(linear).T if abs(det) > 1e-300 else linear
        normals = unit_or_default(mesh.normals.astype(np.float64) @ inv_t.T, (0.0, 0.0, 1.0))
    if mesh.tangents is not None:
        xyz = unit_or_default(mesh.tangents[:, :3].astype(np.float64) @ linear.T, (1.0, 0, 0))
        w = mesh.tangents[:, 3:4] * (1.0 if det >= 0 else -1.0)
        tangents = np.concatenate([xyz, w], axis=1)
    faces = mesh.faces if det >= 0 else mesh.faces[:, ::-1]
    return mesh.copy(positions=positions, normals=normals, tangents=tangents, faces=faces)


def raise_no_mesh(path: Path, points: int, faceless: int, otherwise: str) -> None:
    """Raise the InputError for a file without any triangle mesh."""
    if points:
        raise InputError(
            f"is a point cloud ({points} {'vertex' if points == 1 else 'vertices'}, no faces); "
            "bake mesh needs triangles",
            path,
        )
    if faceless:
        raise InputError("has no faces (vertices or lines only); bake mesh needs triangles", path)
    raise InputError(f"contains no mesh ({otherwise})", path)
