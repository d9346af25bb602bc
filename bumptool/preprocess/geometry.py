"""The one home of the mesh's geometric ideas: welding, face normals and areas, vertex normals, edges.

Every other module calls these rather than writing its own, so the seam overlay, displacement's
watertightness, the loaders, ``bake`` and ``render`` agree on which vertices are "the same" and
on what a vertex normal is. All functions are vectorised numpy over (N, 3) float positions and
(M, 3) integer faces; none modifies its inputs.

- :func:`weld`: (N,) int64 ids, equal for rows that are the same point. ``tolerance=0`` is
  bit-exact (-0.0 equals 0.0); ``tolerance > 0`` is a fraction of the bounding-box diagonal.
- :data:`SEAM_TOLERANCE`: the tolerance for "the same surface point" across UV seams, shared by
  the seam overlay (``viewer/seams.py``) and displacement (``render/assets.welded_attributes``).
- :func:`face_cross`, :func:`face_normals`, :func:`face_areas`.
- :func:`vertex_normals` with a named ``weighting`` (:data:`NORMAL_WEIGHTING` by default: the
  loaders, ``bake`` and ``render`` all use it).
- :func:`edge_keys`: the (M, 3) undirected edge keys of faces over welded vertices.
- :func:`close_pairs` (rows within a radius of each other) and :func:`connected_labels`
  (components of a graph of pairs): the tolerance weld of the teapot's patch borders, UV charts
  and the unwrapper's face islands, in numpy (no scipy import on the render and view paths).

(The tangent solver keeps its own hashed 8-float weld: see ``tangents._weld``.)
"""

from __future__ import annotations

from typing import Literal

import numpy as np

#: positions this close (as a fraction of the bounding-box diagonal) are one surface point
#: across a UV seam: for the seam overlay and for displacement's crack-free welding alike.
SEAM_TOLERANCE = 1e-6
Weighting = Literal["angle", "area"]
#: the vertex-normal weighting every computed normal uses unless a caller names another.
NORMAL_WEIGHTING: Weighting = "angle"


def weld(values: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
    """(N,) int64 ids, equal for rows of ``values`` (N, C) that are the same point.

    ``tolerance == 0``: rows that are bit-equal (-0.0 equals 0.0), by a lexsort and a
    comparison of neighbours (much faster than ``np.unique(axis=0)``); works for any dtype.
    ``tolerance > 0``: rows that fall in the same cell of a grid of pitch ``tolerance`` x the
    bounding-box diagonal of ``values`` (rounded to the nearest grid point from the minimum
    corner), so rows much closer than the pitch weld and rows much farther apart do not.
    Ids run from 0 in lexicographic order of the (quantised) rows.
    """
    values = np.asarray(values)
    n = len(values)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    if tolerance < 0:
        raise ValueError("tolerance must be >= 0")
    if tolerance > 0:
        v = values.astype(np.float64)
        low = v.min(axis=0)
        diagonal = float(np.linalg.norm(v.max(axis=0) - low))
        step = max(diagonal * tolerance, 1e-12)
        values = np.round((v - low) / step).astype(np.int64)
    values = values.reshape(n, -1)
    order = np.lexsort(values.T[::-1])
    ordered = values[order]
    new = np.empty(n, dtype=bool)
    new[0] = True
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    ids = np.empty(n, dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids


_weld = weld  # for the functions below, whose ``weld`` argument hides this name


def first_of_each(ids: np.ndarray) -> np.ndarray:
    """(K,) int64: for each id 0..K-1 of ``ids`` (N,) (as :func:`weld` gives), its smallest index."""
    ids = np.asarray(ids, dtype=np.int64)
    first = np.full(int(ids.max()) + 1 if len(ids) else 0, len(ids), dtype=np.int64)
    np.minimum.at(first, ids, np.arange(len(ids), dtype=np.int64))
    return first


def face_cross(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M, 3) float64 ``(p1 - p0) x (p2 - p0)``: along the face normal, length twice the area."""
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    return np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])


def face_areas(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M,) float64 triangle areas of ``positions`` (N, 3), or of UVs (N, 2)."""
    points = np.asarray(positions)
    if points.ndim == 2 and points.shape[1] == 2:
        tri = points.astype(np.float64)[np.asarray(faces, dtype=np.int64).reshape(-1, 3)]
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        return 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    return 0.5 * np.linalg.norm(face_cross(points, faces), axis=1)


def face_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M, 3) float64 unit face normals (counter-clockwise front); degenerate faces give 0."""
    cross = face_cross(positions, faces)
    return cross / np.maximum(np.linalg.norm(cross, axis=1, keepdims=True), 1e-300)


def corner_angles(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M, 3) float64 interior angle (radians) of each face at each of its corners."""
    p = np.asarray(positions, dtype=np.float64)
    tri = p[np.asarray(faces, dtype=np.int64).reshape(-1, 3)]
    a = np.roll(tri, -1, axis=1) - tri  # corner k to corner k+1
    b = np.roll(tri, -2, axis=1) - tri  # corner k to corner k+2
    cos = np.einsum("ijk,ijk->ij", a, b) / np.maximum(
        np.linalg.norm(a, axis=2) * np.linalg.norm(b, axis=2), 1e-300
    )
    return np.arccos(np.clip(cos, -1.0, 1.0))


def vertex_normals(
    positions: np.ndarray,
    faces: np.ndarray,
    weighting: Weighting = NORMAL_WEIGHTING,
    weld: np.ndarray | None = None,
    corner_normals: np.ndarray | None = None,
    default: tuple[float, float, float] = (0.0, 0.0, 1.0),
) -> np.ndarray:
    """(N, 3) float32 unit vertex normals of ``positions`` (N, 3) and ``faces`` (M, 3).

    Each corner contributes its face's unit normal (or ``corner_normals`` (M, 3, 3), e.g. a
    mesh's own vertex normals gathered per corner) times its weight: the corner's angle
    (``weighting="angle"``) or its face's area (``"area"``). Contributions are summed over each
    group of ``weld`` (N,) ids, by default the bit-exact position weld (so UV-seam copies of a
    vertex get one normal); pass ``np.arange(N)`` to keep every vertex apart. A vertex whose sum
    vanishes gets ``default``.
    """
    from bumptool.preprocess.mesh import unit_or_default

    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if weighting == "angle":
        w = corner_angles(p, f)
    elif weighting == "area":
        w = np.repeat(face_areas(p, f)[:, None], 3, axis=1)
    else:
        raise ValueError(f"unknown weighting {weighting!r} (known: 'angle', 'area')")
    if corner_normals is None:
        vectors = np.repeat(face_normals(p, f)[:, None, :], 3, axis=1)
    else:
        vectors = np.asarray(corner_normals, dtype=np.float64).reshape(-1, 3, 3)
    ids = _weld(p) if weld is None else np.asarray(weld, dtype=np.int64)
    groups = int(ids.max()) + 1 if len(ids) else 0
    corner = ids[f].reshape(-1)
    weighted = (vectors * w[:, :, None]).reshape(-1, 3)
    summed = np.stack([np.bincount(corner, weighted[:, k], groups) for k in range(3)], axis=1)
    return unit_or_default(summed[ids], default)


def edge_keys(welded_faces: np.ndarray) -> np.ndarray:
    """(M, 3) int64 undirected key of edge i of each face (from corner i to corner i+1).

    ``welded_faces`` (M, 3) are faces over welded vertex ids; two edge-uses have the same key
    exactly when they join the same two ids (either way round).
    """
    f = np.asarray(welded_faces, dtype=np.int64).reshape(-1, 3)
    a, b = f, np.roll(f, -1, axis=1)
    n = int(f.max()) + 1 if f.size else 1
    return np.minimum(a, b) * n + np.maximum(a, b)


def close_pairs(features: np.ndarray, radius: float) -> np.ndarray:
    """(P, 2) int64 pairs ``i < j`` of rows of ``features`` (N, C) within ``radius`` of each other
    in every column (Chebyshev distance ``<= radius``), sorted.

    The same pairs as ``scipy.spatial.cKDTree(features).query_pairs(radius, p=inf)``, without
    scipy (whose import costs more than the search on a mesh's border vertices): a sweep over the
    rows sorted along a fixed oblique direction, comparing each row with the next ones until
    their projections part by more than the radius allows.
    """
    f = np.asarray(features, dtype=np.float64)
    n = len(f)
    f = f.reshape(n, -1)
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    # An oblique direction spreads rows that share a column value (mirror-symmetric points).
    direction = 1.0 + (np.arange(f.shape[1]) * 0.6180339887) % 1.0
    key = f @ direction
    order = np.argsort(key, kind="stable")
    ordered, keys = f[order], key[order]
    reach = radius * float(direction.sum())  # |w . (a - b)| <= radius * |w|_1 for close rows
    found = []
    for shift in range(1, n):
        near = np.flatnonzero(keys[shift:] - keys[:-shift] <= reach)
        if len(near) == 0:
            break  # keys are sorted: farther shifts only part more
        close = near[np.abs(ordered[near + shift] - ordered[near]).max(axis=1) <= radius]
        found.append(np.stack([order[close], order[close + shift]], axis=1))
    pairs = np.concatenate(found) if found else np.zeros((0, 2), dtype=np.int64)
    pairs = np.sort(pairs, axis=1).astype(np.int64)
    return pairs[np.lexsort(pairs.T[::-1])]


def connected_labels(n: int, pairs: np.ndarray) -> np.ndarray:
    """(n,) int64 component labels 0..K-1 of ``n`` nodes joined by the undirected ``pairs`` (P, 2),
    numbered in order of each component's smallest node (as scipy's ``connected_components``
    numbers them), by union-find: roots hooked onto the smaller root, then pointer jumping."""
    labels = np.arange(n, dtype=np.int64)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    a, b = pairs[:, 0], pairs[:, 1]
    while len(a):
        la, lb = labels[a], labels[b]
        differ = la != lb
        if not differ.any():
            break
        la, lb = la[differ], lb[differ]
        low = np.minimum(la, lb)
        np.minimum.at(labels, la, low)  # hook each root onto the smaller root
        np.minimum.at(labels, lb, low)
        while True:  # compress: every node points at its root
            root = labels[labels]
            if np.array_equal(root, labels):
                break
            labels = root
    return np.unique(labels, return_inverse=True)[1].reshape(-1).astype(np.int64)
