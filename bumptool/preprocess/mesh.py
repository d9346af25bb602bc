"""The mesh record every layer shares: flat numpy arrays with documented shapes and dtypes."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np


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
    - ``material``: a ``bumptool.preprocess.meshio.Material`` (base colour, normal map, ...) read
      from the input and written to the output, or None.
    """

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    uvs: np.ndarray | None = None
    tangents: np.ndarray | None = None
    name: str = "mesh"
    material: Any = None
    extras: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float32).reshape(-1, 3)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.uint32).reshape(-1, 3)
        if self.normals is not None:
            self.normals = np.ascontiguousarray(self.normals, dtype=np.float32).reshape(-1, 3)
        if self.uvs is not None:
            self.uvs = np.ascontiguousarray(self.uvs, dtype=np.float32).reshape(-1, 2)
        if self.tangents is not None:
            self.tangents = np.ascontiguousarray(self.tangents, dtype=np.float32).reshape(-1, 4)

    @property
    def vertex_count(self) -> int:
        return len(self.positions)

    @property
    def face_count(self) -> int:
        return len(self.faces)

    def copy(self, **changes: Any) -> "MeshData":
        """A shallow copy with some fields replaced."""
        return replace(self, **changes)

    def bitangents(self) -> np.ndarray:
        """(N, 3) float32 bitangents ``w * cross(normal, tangent)``; needs normals and tangents."""
        if self.normals is None or self.tangents is None:
            raise ValueError("bitangents need normals and tangents")
        return (np.cross(self.normals, self.tangents[:, :3]) * self.tangents[:, 3:4]).astype(
            np.float32
        )
