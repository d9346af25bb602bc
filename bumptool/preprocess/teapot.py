"""The Utah (Newell) teapot: its 32 bicubic Bezier patches tessellated into a welded, UV-mapped mesh.

The data (``assets/teapot/teapot_newell_32patches_306cp.txt``, see ``assets/README.md``) is Z-up in
the historical units (body radius 2, height 3.15). :func:`teapot` returns it **Y-up**, with the
bottom on the ground plane (y = 0), the body's axis on the y axis and the spout pointing along +X,
scaled by 1/3 (body radius 2/3, 1.05 high, spout tip at x = 1.175, handle at x = -1.0).

UV layout (OpenGL v-up convention; one chart per part, charts overlap in UV space, as tiled
textures expect):

- every part is a ring of patches; ``u`` runs once around the ring (0..1, continuous over its
  patches, one seam where u jumps from 1 back to 0) and ``v`` runs along the part's profile;
- ``body`` (bottom, lower and upper body and rim together): ``u`` counter-clockwise seen from
  above, seam on the handle side (-X); ``v`` from the bottom centre (0) along the profile up to
  the rim's inner edge;
- ``lid`` (lid and knob): same ``u``; ``v`` from the lid's outer edge up to the top of the knob;
- ``handle``: ``u`` around the tube, seam on its inner side (facing the body); ``v`` from the
  upper attachment to the lower one;
- ``spout``: ``u`` around the tube, seam on its underside; ``v`` from the body to the tip;
- ``v`` is arc length divided by the part's area-weighted mean ring circumference, so a texel is
  roughly square (a tiled texture keeps its aspect ratio with equal repetitions in u and v).

Every chart is oriented so that ``cross(dP/du, dP/dv)`` points outward: the MikkTSpace tangent
frame has handedness w = +1 everywhere and a texture reads un-mirrored from outside.

Normals are the analytic normals of the patches, normalize(cross(dP/du, dP/dv)); at the two
degenerate points (the knob's top and the bottom's centre, where a whole patch row collapses to
one point and dP/du vanishes) they are taken from a neighbouring parameter value.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from bumptool.errors import InputError
from bumptool.preprocess.geometry import close_pairs, connected_labels, first_of_each
from bumptool.preprocess.mesh import MeshData

TEAPOT_FILE = "teapot_newell_32patches_306cp.txt"
SCALE = 1.0 / 3.0

#: Part names, in the order of the per-face ``extras["face_part"]`` codes.
PARTS = ("body", "lid", "handle", "spout")

# Each part is a stack of rings, listed in the order v increases; each ring is its patches in
# the order u increases, as (patch index, reverse_s): reverse_s means u runs against the patch's
# column parameter s. `rows_up` says whether v increases with the patch's row parameter r.
# (Patch indices are 0-based lines of the data file: 0-3 rim, 4-7 upper body, 8-11 lower body,
# 12-15 handle, 16-19 spout, 20-23 knob, 24-27 lid, 28-31 bottom.)
_QUARTERS_CW = ((1, True), (0, True), (3, True), (2, True))  # rim/body/lid: s runs clockwise
_QUARTERS_CCW = ((30, False), (31, False), (28, False), (29, False))  # bottom: s runs ccw

_PARTS_LAYOUT = {
    "body": (
        (_QUARTERS_CCW, True),  # bottom: centre (r=0) -> edge (r=1)
        (tuple((p + 8, rev) for p, rev in _QUARTERS_CW), False),  # lower body: r=1 is lowest
        (tuple((p + 4, rev) for p, rev in _QUARTERS_CW), False),  # upper body
        (_QUARTERS_CW, False),  # rim: r=0 is the inner top edge
    ),
    "lid": (
        (tuple((p + 24, rev) for p, rev in _QUARTERS_CW), False),  # lid: r=1 is the outer edge
        (tuple((p + 20, rev) for p, rev in _QUARTERS_CW), False),  # knob: r=0 is the top
    ),
    "handle": (
        (((12, False), (13, False)), True),  # upper handle; s=0 of patch 12 is the inner side
        (((14, False), (15, False)), True),  # lower handle
    ),
    "spout": (
        (((17, False), (16, False)), True),  # spout; s=1 of patch 16 is the underside
        (((19, False), (18, False)), True),  # spout tip; r=1 is the opening
    ),
}


def load_patches(path: str | Path | None = None) -> np.ndarray:
    """The control points as a (32, 4, 4, 3) float64 array ``[patch, row, column, xyz]``, Z up."""
    if path is None:
        from bumptool.resources import assets_dir

        path = assets_dir() / "teapot" / TEAPOT_FILE
    return _load_patches_cached(str(path)).copy()


@lru_cache(maxsize=4)
def _load_patches_cached(path: str) -> np.ndarray:
    try:
        tokens = Path(path).read_text(encoding="ascii").split()
        n_patches = int(tokens[0])
        indices = np.array(
            [[int(x) for x in line.split(",")] for line in tokens[1 : 1 + n_patches]]
        )
        n_points = int(tokens[1 + n_patches])
        points = np.array(
            [
                [float(x) for x in line.split(",")]
                for line in tokens[2 + n_patches : 2 + n_patches + n_points]
            ]
        )
    except (OSError, ValueError, IndexError, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable Bezier patch file ({exc})", path) from exc
    if indices.shape != (n_patches, 16) or points.shape != (n_points, 3):
        raise InputError("malformed Bezier patch file", path)
    if n_patches != 32 or indices.min() < 1 or indices.max() > n_points:
        raise InputError("expected the 32-patch teapot with 1-based indices", path)
    return points[indices - 1].reshape(n_patches, 4, 4, 3)


def _bernstein(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Bernstein basis and its derivative at ``t``: two (T, 4) arrays."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    s = 1.0 - t
    basis = np.hstack([s**3, 3 * s**2 * t, 3 * s * t**2, t**3])
    deriv = np.hstack([-3 * s**2, 3 * (s**2 - 2 * s * t), 3 * (2 * s * t - t**2), 3 * t**2])
    return basis, deriv


def evaluate_patches(
    patches: np.ndarray, r: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions and partial derivatives of patches on the grid ``r`` x ``s``.

    ``patches``: (P, 4, 4, 3) control points ``[patch, row, column]``; ``r``: (R,) row parameters,
    ``s``: (S,) column parameters in [0, 1]. Returns three (P, R, S, 3) float64 arrays:
    position, dP/dr and dP/ds.
    """
    br, dbr = _bernstein(r)
    bs, dbs = _bernstein(s)
    pos = np.einsum("ri,sj,pijk->prsk", br, bs, patches, optimize=True)
    d_r = np.einsum("ri,sj,pijk->prsk", dbr, bs, patches, optimize=True)
    d_s = np.einsum("ri,sj,pijk->prsk", br, dbs, patches, optimize=True)
    return pos, d_r, d_s


def _patch_normals(patches: np.ndarray, t: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """Unit normals sign * cross(dP/ds, dP/dr) on the grid t x t, (P, T, T, 3).

    Where the cross product vanishes (a collapsed row or column: the knob top, the bottom
    centre) it is re-evaluated a small step into the patch interior.
    """
    _, d_r, d_s = evaluate_patches(patches, t, t)
    cross = np.cross(d_s, d_r)
    length = np.linalg.norm(cross, axis=-1)
    scale = np.linalg.norm(d_r, axis=-1) ** 2 + np.linalg.norm(d_s, axis=-1) ** 2
    bad = length <= 1e-9 * np.maximum(scale, 1e-12)
    if bad.any():
        pi, ri, si = np.nonzero(bad)
        eps = 1e-4
        r_in = np.clip(t[ri], eps, 1 - eps)
        s_in = np.clip(t[si], eps, 1 - eps)
        br, dbr = _bernstein(r_in)
        bs, dbs = _bernstein(s_in)
        cps = patches[pi]
        dr2 = np.einsum("ni,nj,nijk->nk", dbr, bs, cps)
        ds2 = np.einsum("ni,nj,nijk->nk", br, dbs, cps)
        cross[pi, ri, si] = np.cross(ds2, dr2)
        length = np.linalg.norm(cross, axis=-1)
    return cross / length[..., None] * sign[:, None, None, None]


def _chart_uvs(
    patches: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per patch: u (P, T) over the column parameter, v (P, T) over the row parameter, the
    orientation sign (P,) that makes sign * cross(dP/ds, dP/dr) = cross(dP/du, dP/dv) outward
    for the chosen layout, and the part code (P,)."""
    n_patch = len(patches)
    u = np.zeros((n_patch, len(t)))
    v = np.zeros((n_patch, len(t)))
    sign = np.zeros(n_patch)
    part = np.zeros(n_patch, dtype=np.uint8)
    fine = np.linspace(0.0, 1.0, 257)  # row parameters for arc lengths
    across = np.linspace(0.0, 1.0, 33)  # column parameters for ring circumferences
    for code, name in enumerate(PARTS):
        rings = _PARTS_LAYOUT[name]
        # Arc length along the profile (mean over the ring's columns) and ring circumference,
        # on a fine grid of row parameters, stacked over the part's rings in v order.
        lengths, circumferences, offsets = [], [], [0.0]
        for ring, rows_up in rings:
            pos, _, _ = evaluate_patches(patches[[p for p, _ in ring]], fine, across)
            if not rows_up:
                pos = pos[:, ::-1]
            step = np.linalg.norm(np.diff(pos, axis=1), axis=-1).mean(axis=(0, 2))
            arc = np.concatenate([[0.0], np.cumsum(step)])
            circ = np.linalg.norm(np.diff(pos, axis=2), axis=-1).sum(axis=(0, 2))
            lengths.append(arc)
            circumferences.append(circ)
            offsets.append(offsets[-1] + arc[-1])
        # Area-weighted mean circumference: texels are square where most of the surface is.
        circ_all = np.concatenate(circumferences)
        arc_all = np.concatenate([a + o for a, o in zip(lengths, offsets)])
        weights = np.gradient(arc_all) * circ_all
        mean_circ = float((circ_all * weights).sum() / weights.sum())
        for (ring, rows_up), arc, offset in zip(rings, lengths, offsets):
            v_ring = (offset + np.interp(t, fine, arc)) / mean_circ
            n_ring = len(ring)
            for k, (p, reverse_s) in enumerate(ring):
                s_dir = (1.0 - t) if reverse_s else t
                u[p] = (k + s_dir) / n_ring
                v[p] = v_ring if rows_up else v_ring[::-1]
                sign[p] = (-1.0 if reverse_s else 1.0) * (1.0 if rows_up else -1.0)
                part[p] = code
        # Bitwise-equal v where stacked rings meet, so the welder can join them.
        for (ring_a, up_a), (ring_b, up_b) in zip(rings[:-1], rings[1:]):
            end = v[ring_a[0][0]][-1 if up_a else 0]
            for p, _ in ring_b:
                v[p][0 if up_b else -1] = end
            for p, _ in ring_a:
                v[p][-1 if up_a else 0] = end
    # (u is bitwise equal where neighbouring patches of a ring meet: (k + 1) / n from both sides.)
    return u, v, sign, part


def _weld(
    positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray, candidates: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices whose position, UV and normal agree within a tolerance.

    Only the vertices listed in ``candidates`` (those on a patch's border) are compared.
    Returns (keep, remap): the indices of the kept vertices (first of each group, in order) and
    the (N,) map from old to new index.
    """
    features = np.hstack(
        [positions[candidates] / 1e-5, uvs[candidates] / 1e-5, normals[candidates] / 1e-3]
    )
    pairs = candidates[close_pairs(features, 1.0)]
    labels = connected_labels(len(positions), pairs)
    # Groups are numbered in order of their first vertex, which each keeps.
    return first_of_each(labels), labels


def teapot(resolution: int = 16) -> MeshData:
    """Tessellate the 32 Bezier patches into a welded Y-up triangle mesh.

    ``resolution``: quads per patch side (>= 1). The mesh has 32 * 2 * resolution**2 triangles
    minus the 8 * resolution that collapse to a point at the knob's top and the bottom's centre
    (those quads become single triangles). Vertices are welded across patch boundaries where
    position, normal and UV agree; they stay split along UV seams, at the poles (one vertex per
    u) and at the creases between the rim and the body and between the lid and the knob.

    ``extras``: ``face_part`` (M,) uint8 index into :data:`PARTS`, ``parts`` (the names),
    ``source`` (the data file name), ``scale`` (applied to the source units), ``up`` ("y").
    Tangents are left to :mod:`bumptool.preprocess.tangents`.
    """
    resolution = int(resolution)
    if resolution < 1:
        raise ValueError("resolution must be >= 1")
    patches = load_patches()
    n_patch = len(patches)
    t = np.linspace(0.0, 1.0, resolution + 1)
    pos, _, _ = evaluate_patches(patches, t, t)  # (P, R, S, 3), R = rows (r), S = columns (s)
    u, v, sign, part = _chart_uvs(patches, t)
    normals = _patch_normals(patches, t, sign)

    g = resolution + 1
    positions = pos.reshape(-1, 3)
    normals = normals.reshape(-1, 3)
    uv = np.stack(
        [np.broadcast_to(u[:, None, :], (n_patch, g, g)), np.broadcast_to(v[:, :, None], (n_patch, g, g))],
        axis=-1,
    ).reshape(-1, 2)

    # Two triangles per grid quad, counter-clockwise seen from outside. For orientation sign +1
    # cross(dP/ds, dP/dr) is outward, so (r,s) -> (r,s+1) -> (r+1,s+1) is CCW from outside.
    r_idx, s_idx = np.meshgrid(np.arange(resolution), np.arange(resolution), indexing="ij")
    base = (np.arange(n_patch)[:, None, None] * g * g + r_idx * g + s_idx).reshape(n_patch, -1)
    a, b, c, d = base, base + 1, base + g + 1, base + g  # (r,s) (r,s+1) (r+1,s+1) (r+1,s)
    tri1 = np.stack([a, b, c], axis=-1)
    tri2 = np.stack([a, c, d], axis=-1)
    flip = sign < 0
    tri1[flip] = tri1[flip][..., ::-1]
    tri2[flip] = tri2[flip][..., ::-1]
    faces = np.stack([tri1, tri2], axis=2).reshape(-1, 3)
    face_part = np.repeat(part, 2 * resolution * resolution)

    # Drop triangles that collapse in 3D (two corners at a pole).
    tri = positions[faces]
    edges = np.stack([tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 1], tri[:, 0] - tri[:, 2]], axis=1)
    shortest = np.linalg.norm(edges, axis=-1).min(axis=1)
    keep_face = shortest > 1e-9
    faces, face_part = faces[keep_face], face_part[keep_face]

    # Z-up source -> Y-up: (x, y, z) -> (x, z, -y), a proper rotation; then scale.
    rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    positions = positions @ rot.T * SCALE
    normals = normals @ rot.T

    border = np.zeros((n_patch, g, g), dtype=bool)
    border[:, [0, -1], :] = True
    border[:, :, [0, -1]] = True
    keep, remap = _weld(positions, normals, uv, np.flatnonzero(border.reshape(-1)))
    faces = remap[faces]
    positions, normals, uv = positions[keep], normals[keep], uv[keep]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return MeshData(
        positions=positions,
        faces=faces,
        normals=normals,
        uvs=uv,
        name="teapot",
        extras={
            "face_part": face_part.astype(np.uint8),
            "parts": PARTS,
            "source": TEAPOT_FILE,
            "scale": SCALE,
            "up": "y",
        },
    )
