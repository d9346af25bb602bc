"""Built-in primitive meshes: a ground plane and a UV sphere (Y up), and the light gizmos' icosphere.

Both follow the :class:`~bumptool.preprocess.mesh.MeshData` conventions: counter-clockwise front
faces, unit normals, OpenGL v-up UVs laid out so the MikkTSpace frame has handedness w = +1
(``cross(normal, tangent)`` points along +v). Tangents are left to
:mod:`bumptool.preprocess.tangents`; :func:`analytic_tangents` gives the exact ones for tests.
"""

from __future__ import annotations

import numpy as np

from bumptool.preprocess.mesh import MeshData


def plane(size: float = 2.0, subdivisions: int = 1) -> MeshData:
    """A square in the XZ plane (y = 0) facing +Y, centred on the origin, ``size`` on a side.

    ``subdivisions``: quads per side (>= 1); 2 * subdivisions**2 triangles. UVs span 0..1 with
    u along +X and v along -Z (so tangent = +X, bitangent = cross(+Y, +X) = -Z, w = +1).
    """
    n = int(subdivisions)
    if n < 1:
        raise ValueError("subdivisions must be >= 1")
    if not size > 0:
        raise ValueError("size must be > 0")
    t = np.linspace(0.0, 1.0, n + 1)
    v_grid, u_grid = np.meshgrid(t, t, indexing="ij")  # row i: v = t[i]; column j: u = t[j]
    uv = np.stack([u_grid, v_grid], axis=-1).reshape(-1, 2)
    positions = np.stack(
        [(uv[:, 0] - 0.5) * size, np.zeros(len(uv)), (0.5 - uv[:, 1]) * size], axis=1
    )
    normals = np.tile([0.0, 1.0, 0.0], (len(uv), 1))
    faces = _grid_faces(n, n + 1)
    return MeshData(positions=positions, faces=faces, normals=normals, uvs=uv, name="plane")


def uv_sphere(radius: float = 1.0, rings: int = 48, segments: int = 96) -> MeshData:
    """A latitude/longitude sphere centred on the origin, poles on the Y axis.

    ``rings``: latitude bands (>= 2), ``segments``: longitude bands (>= 3). u runs once around
    the +Y axis (counter-clockwise seen from above, u = 0 and u = 1 on the seam at -Z, u = 0.5 at
    +Z facing the default camera), v from the south pole (0) to the north pole (1). The seam
    column is duplicated (u = 0 and u = 1); each pole is ``segments`` vertices, one per band,
    with u at the band's middle, so no UV triangle has zero area.
    Triangles: 2 * segments * (rings - 1).
    """
    rings, segments = int(rings), int(segments)
    if rings < 2 or segments < 3:
        raise ValueError("a UV sphere needs rings >= 2 and segments >= 3")
    if not radius > 0:
        raise ValueError("radius must be > 0")
    cols = segments + 1
    # Inner latitude rows 1..rings-1 as a (rings-1) x (segments+1) grid, then the two poles.
    v_inner = np.arange(1, rings) / rings
    u_col = np.arange(cols) / segments
    v_grid, u_grid = np.meshgrid(v_inner, u_col, indexing="ij")
    u_pole = (np.arange(segments) + 0.5) / segments
    uv = np.concatenate(
        [
            np.stack([u_grid, v_grid], axis=-1).reshape(-1, 2),
            np.stack([u_pole, np.zeros(segments)], axis=1),  # south pole
            np.stack([u_pole, np.ones(segments)], axis=1),  # north pole
        ]
    )
    normals = _sphere_point(uv[:, 0], uv[:, 1])
    positions = normals * radius

    inner = _grid_faces(segments, cols, rows=rings - 2)
    n_inner = (rings - 1) * cols
    south = n_inner + np.arange(segments)
    north = south + segments
    j = np.arange(segments)
    top = (rings - 2) * cols
    cap_s = np.stack([south, j + 1, j], axis=1)  # pole, ring 1 at u_j+1, at u_j: CCW in UV
    cap_n = np.stack([top + j, top + j + 1, north], axis=1)
    faces = np.concatenate([cap_s, inner, cap_n])
    return MeshData(positions=positions, faces=faces, normals=normals, uvs=uv, name="sphere")


def icosphere(subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """A unit icosphere centred on the origin (the light gizmos' sphere): (N, 3) float32 positions,
    (M, 3) uint32 counter-clockwise faces; each subdivision splits every triangle into four."""
    t = (1.0 + 5 ** 0.5) / 2.0
    verts = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    faces = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    for _ in range(subdivisions):
        a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
        edges = np.concatenate([np.stack([a, b], 1), np.stack([b, c], 1), np.stack([c, a], 1)])
        edges.sort(axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mids = (verts[unique[:, 0]] + verts[unique[:, 1]]) / 2.0
        base = len(verts)
        verts = np.concatenate([verts, mids])
        m = inverse.reshape(3, -1) + base
        ab, bc, ca = m[0], m[1], m[2]
        faces = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                                np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
    verts /= np.linalg.norm(verts, axis=1, keepdims=True)
    return verts.astype(np.float32), faces.astype(np.uint32)


def analytic_tangents(mesh: MeshData) -> np.ndarray:
    """The exact (N, 4) tangents of a :func:`plane` or :func:`uv_sphere` mesh, w = +1.

    Plane: +X everywhere. Sphere: the direction of increasing u, ``normalize(cross(+Y, p))``,
    taken from u alone at the poles (where cross(+Y, p) vanishes).
    """
    if mesh.name == "plane":
        xyz = np.tile([1.0, 0.0, 0.0], (mesh.vertex_count, 1))
    elif mesh.name == "sphere":
        angle = 2.0 * np.pi * mesh.uvs[:, 0].astype(np.float64)
        xyz = np.stack([-np.cos(angle), np.zeros_like(angle), np.sin(angle)], axis=1)
    else:
        raise ValueError(f"no analytic tangents for a mesh named {mesh.name!r}")
    return np.hstack([xyz, np.ones((len(xyz), 1))]).astype(np.float32)


def _sphere_point(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Unit-sphere points at UV (u, v): longitude 2*pi*u from -Z towards -X, latitude from v."""
    phi = 2.0 * np.pi * np.asarray(u, dtype=np.float64)
    theta = np.pi * (np.asarray(v, dtype=np.float64) - 0.5)
    cos_t = np.cos(theta)
    return np.stack([-np.sin(phi) * cos_t, np.sin(theta), -np.cos(phi) * cos_t], axis=1)


def _grid_faces(n: int, cols: int, rows: int | None = None) -> np.ndarray:
    """Triangles of a grid of ``rows`` x ``n`` quads whose vertex rows are ``cols`` wide.

    Vertex (i, j) is ``i * cols + j``, with u growing with j and v growing with i; each quad
    gives (i,j) (i,j+1) (i+1,j+1) and (i,j) (i+1,j+1) (i+1,j), counter-clockwise in UV.
    """
    rows = n if rows is None else rows
    i, j = np.meshgrid(np.arange(rows), np.arange(n), indexing="ij")
    a = (i * cols + j).ravel()
    b, c, d = a + 1, a + cols + 1, a + cols
    return np.concatenate([np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)])
