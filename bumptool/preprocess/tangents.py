"""MikkTSpace tangent frames in vectorised numpy: per-corner tangents and the vertex split they imply.

This reimplements the semantics of Morten Mikkelsen's reference code (``mikktspace.c``, default
angular threshold of 180 degrees, triangles only) with array operations instead of per-triangle
loops:

1. Corners whose position, normal and texture coordinate are bit-for-bit equal are welded
   (``-0.0 == 0.0``), exactly as the reference does before anything else.
2. Triangles with two equal positions are *degenerate*: they are left out and, at the end, each of
   their corners copies the frame of the first healthy corner with the same welded vertex.
3. Per triangle: the first-order derivatives of position with respect to u and v (``vOs``,
   ``vOt``), normalised and flipped by the sign of the signed UV area, which is the triangle's
   orientation. Triangles with zero UV area (or zero derivative magnitude) are
   *group-with-any*: they contribute nothing, but join and inherit the orientation of the first
   group that reaches them.
4. Triangles are paired across shared edges (welded indices, opposite directions; ties on
   non-manifold edges resolved like the reference's sort-and-claim). Around each welded vertex,
   the corners of neighbouring triangles with the same orientation form a *group*
   (connected components of that relation).
5. A group's tangent is the angle-weighted sum of its triangles' ``vOs`` projected onto the
   vertex normal's plane, normalised; ``w`` is +1 for orientation-preserving groups, -1 otherwise.
   With the 180-degree threshold a group splits into sub-groups only when two members' projected
   derivatives point exactly opposite; groups where that could happen are found with a cheap
   test and evaluated pairwise, as the reference does.

The face-level quantities (UV area and its sign, ``vOs``) are evaluated in float32 with the
reference's operation order, so orientation decisions agree bit-for-bit with the reference even
for near-degenerate UVs. Corners of group-with-any triangles that no group reaches keep the
reference's default frame ``(1, 0, 0, -1)``; a group whose weighted sum vanishes gets a zero
tangent, as in the reference (:func:`generate_tangents` replaces those by a unit vector).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bumptool.preprocess.mesh import MeshData

__all__ = ["CornerFrames", "corner_frames", "corner_tangents", "generate_tangents", "split_vertices"]

_FLT_MIN = np.float32(np.finfo(np.float32).tiny)  # the reference's NotZero threshold
_DEFAULT_TANGENT = np.array([1.0, 0.0, 0.0], np.float32)  # frame of corners no group reaches
_SPLIT_TEST = 1e-3  # cos below which a group member may be antiparallel to another one
_MAX_RESOLVE_PASSES = 16
_STEEP = np.float32(1e-2)  # 1 - (n.vOs)^2 below this: project vOs per corner, exactly
_FLAT_COS = np.float32(1.0 - 1e-3)  # |cos| of a corner angle above this: evaluate it exactly


@dataclass
class CornerFrames:
    """Per-corner MikkTSpace frames, stored as a label per corner into a small table.

    - ``labels``: (M, 3) intp, the row of ``tangents`` / ``signs`` each face corner uses. Corners
      with the same label have identical frames.
    - ``tangents``: (L, 3) float32 unit tangents (zero where the reference gives zero).
    - ``signs``: (L,) float32, ±1 handedness.
    - ``stats``: counts (see :func:`generate_tangents`).
    """

    labels: np.ndarray
    tangents: np.ndarray
    signs: np.ndarray
    stats: dict

    def corner_tangents(self) -> np.ndarray:
        """(M, 3, 4) float32: tangent xyz and w for every face corner."""
        out = np.empty(self.labels.shape + (4,), np.float32)
        out[..., :3] = self.tangents[self.labels]
        out[..., 3] = self.signs[self.labels]
        return out


# --------------------------------------------------------------------------------------------
# public API


def corner_tangents(
    positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray, faces: np.ndarray
) -> np.ndarray:
    """MikkTSpace tangents for every corner of an indexed triangle mesh.

    ``positions`` (N, 3), ``normals`` (N, 3) unit, ``uvs`` (N, 2) (fed to MikkTSpace as they are),
    ``faces`` (M, 3) vertex indices. Returns (M, 3, 4) float32: per corner a unit tangent along +u
    and w = ±1 so that ``bitangent = w * cross(normal, tangent)`` -- what the reference gives for
    that corner of that face when the triangles are fed to it unindexed.
    """
    return corner_frames(positions, normals, uvs, faces).corner_tangents()


def generate_tangents(
    mesh: MeshData, *, weld_tolerance: float = 1e-4
) -> tuple[MeshData, dict]:
    """Give ``mesh`` MikkTSpace tangents, splitting vertices where corner frames differ.

    Corners that share an input vertex are welded back into one output vertex when their
    tangents differ by at most ``weld_tolerance`` (Euclidean distance of the unit vectors) and
    their signs agree; every other frame gets a copy of the vertex. Faces are re-indexed; normals,
    UVs, name, material and extras are carried over. Input vertices no face uses are kept, with
    tangent ``(1, 0, 0, 1)``. Zero tangents (a group whose weighted sum vanishes) are replaced by a
    unit vector perpendicular to the normal.

    Returns the new mesh and stats: ``faces``, ``vertices_in``, ``vertices_out``,
    ``mirrored_triangles`` (faces with an orientation-reversing UV mapping, w = -1),
    ``degenerate_uv_triangles`` (zero UV area), ``degenerate_triangles`` (two equal positions),
    ``zero_tangents``. Raises ValueError when the mesh has no normals or no UVs.
    """
    if mesh.normals is None:
        raise ValueError("tangent generation needs vertex normals")
    if mesh.uvs is None:
        raise ValueError("tangent generation needs texture coordinates (UVs)")
    frames = corner_frames(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    faces, source, vertex_tangents = split_vertices(
        mesh.faces, frames, mesh.vertex_count, weld_tolerance=weld_tolerance
    )
    normals = mesh.normals[source]
    zero = ~np.any(vertex_tangents[:, :3] != 0, axis=1)
    if zero.any():
        vertex_tangents[zero, :3] = _any_perpendicular(normals[zero])
    out = mesh.copy(
        positions=mesh.positions[source],
        faces=faces,
        normals=normals,
        uvs=mesh.uvs[source],
        tangents=vertex_tangents,
    )
    stats = dict(frames.stats)
    stats.update(
        vertices_in=int(mesh.vertex_count),
        vertices_out=int(len(source)),
        zero_tangents=int(zero.sum()),
    )
    return out, stats


def split_vertices(
    faces: np.ndarray, frames: CornerFrames, vertex_count: int, *, weld_tolerance: float = 1e-4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split vertices so that every corner's frame becomes a vertex attribute.

    Returns ``(faces, source, tangents)``: the re-indexed (M, 3) uint32 faces, the (N',) intp input
    vertex each output vertex copies (use it to carry any other per-vertex attribute), and the
    (N', 4) float32 vertex tangents. Input vertices keep their index; extra copies are appended.
    """
    faces = np.asarray(faces).reshape(-1, 3)
    vert = faces.reshape(-1).astype(np.intp)
    labels = frames.labels.reshape(-1)
    n = int(vertex_count)
    table = np.concatenate([frames.tangents, frames.signs[:, None]], axis=1).astype(np.float32)

    # Primary frame of each vertex: the frame of one of its corners (the last one written).
    primary = np.full(n, -1, np.intp)
    primary[vert] = labels
    own = primary[vert]
    odd = np.flatnonzero(labels != own)
    new_index = vert.copy()
    source = np.arange(n)
    if len(odd):
        close = _close_frames(table, labels[odd], own[odd], weld_tolerance)
        odd = odd[~close]
    if len(odd):
        # One extra vertex per distinct (vertex, frame) pair, then weld near-equal extra frames.
        key = vert[odd].astype(np.int64) * len(table) + labels[odd]
        uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        extra_vert = vert[odd][first]
        extra_label = labels[odd][first]
        target = _weld_runs(table, extra_vert, extra_label, weld_tolerance)
        keep = target == np.arange(len(uniq))
        renum = np.cumsum(keep) - 1
        new_index[odd] = n + renum[target[inverse]]
        source = np.concatenate([source, extra_vert[keep]])
        primary = np.concatenate([primary, extra_label[keep]])
    tangents = np.empty((len(source), 4), np.float32)
    used = primary >= 0
    tangents[used] = table[primary[used]]
    tangents[~used] = (1.0, 0.0, 0.0, 1.0)
    return new_index.reshape(-1, 3).astype(np.uint32), source, tangents


def corner_frames(
    positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray, faces: np.ndarray
) -> CornerFrames:
    """MikkTSpace frames of every face corner as a :class:`CornerFrames` (labels into a table)."""
    P = np.ascontiguousarray(positions, np.float32).reshape(-1, 3)
    Nrm = np.ascontiguousarray(normals, np.float32).reshape(-1, 3)
    UV = np.ascontiguousarray(uvs, np.float32).reshape(-1, 2)
    F = np.asarray(faces).reshape(-1, 3).astype(np.intp)
    nv = len(P)
    if len(Nrm) != nv or len(UV) != nv:
        raise ValueError(
            f"positions, normals and uvs need one row per vertex ({nv}, {len(Nrm)}, {len(UV)})"
        )
    m = len(F)
    if m and (F.min() < 0 or F.max() >= nv):
        raise ValueError("face indices out of range")
    return _Solver(P, Nrm, UV, F).run()


# --------------------------------------------------------------------------------------------
# the algorithm


class _Solver:
    """One evaluation of MikkTSpace; attributes hold the intermediate arrays."""

    def __init__(self, P, Nrm, UV, F):
        self.P, self.N, self.UV, self.F = P, Nrm, UV, F

    # -- driver -----------------------------------------------------------------------------
    def run(self) -> CornerFrames:
        P, F = self.P, self.F
        m = len(F)
        wid = _weld(P, self.N, self.UV)
        W = wid[F]  # (M, 3) welded vertex per corner

        cols = [F[:, k].copy() for k in range(3)]
        pos = [[np.take(P[:, c].copy(), cols[k]) for c in range(3)] for k in range(3)]  # pos[k][c]
        degenerate = np.zeros(m, bool)
        for a, b in ((0, 1), (0, 2), (1, 2)):
            degenerate |= (
                (pos[a][0] == pos[b][0]) & (pos[a][1] == pos[b][1]) & (pos[a][2] == pos[b][2])
            )
        good = np.flatnonzero(~degenerate)
        all_good = len(good) == m
        if not all_good:
            pos = [[x[good] for x in p] for p in pos]
            cols = [c[good] for c in cols]
        Wg = W if all_good else W[good]
        mg = len(good)
        if mg == 0:
            return _all_default(m, int(m - mg))

        uvc = [[np.take(self.UV[:, c].copy(), cols[k]) for c in range(2)] for k in range(3)]
        face = _face_derivatives(pos, uvc)
        gwa = face["gwa"]
        orient = face["orient"]
        nc = 3 * mg

        # per-corner normal (welded corners share it)
        nrm = np.empty((3, mg, 3), np.float32)  # [component, face, corner]
        for c in range(3):
            col = self.N[:, c].copy()
            for k in range(3):
                nrm[c, :, k] = np.take(col, cols[k])

        # neighbours: out_link[c] = corner linked to corner c through c's outgoing edge
        out_link = _pair_edges(Wg, nv=len(P))

        # groups
        if gwa.any():
            orient, active = _resolve_group_with_any(out_link, gwa, orient)
        else:
            active = None
        labels, ncomp = _groups(out_link, orient, active)

        # tangent of each group: angle-weighted sum of projected vOs
        angle = _corner_angles(pos, nrm)  # (mg, 3) float32
        vos = face["vos"]  # (3, mg) float32
        # Sum of angle * normalize(vOs - (n.vOs) n) over a group equals the projection of
        # sum(angle / |vOs - (n.vOs) n| * vOs), since the group's corners share n: accumulate
        # the latter and project once per group.
        d = nrm[0] * vos[0][:, None] + nrm[1] * vos[1][:, None] + nrm[2] * vos[2][:, None]
        plen2 = np.float32(1.0) - d * d
        with np.errstate(divide="ignore", invalid="ignore"):
            weight = np.where(plen2 > 0, angle / np.sqrt(plen2), np.float32(0.0))
        # vOs (nearly) along the normal: ill-conditioned, evaluated per corner as the reference does
        steep = np.flatnonzero((plen2 < _STEEP).reshape(-1))
        weight = weight.reshape(-1)
        weight[steep] = 0.0
        if gwa.any():
            weight[np.repeat(gwa, 3)] = 0.0
        weight = weight.reshape(mg, 3)
        lab = labels.reshape(mg, 3)
        flat = lab.reshape(-1)
        S = np.empty((ncomp, 3))
        for c in range(3):
            S[:, c] = np.bincount(flat, (weight * vos[c][:, None]).reshape(-1), minlength=ncomp)
        if len(steep):
            sf, sk = steep // 3, steep % 3
            healthy = ~gwa[sf]
            sf, sk, sc = sf[healthy], sk[healthy], steep[healthy]
            s_hat = _project_normalize(vos[:, sf].T, nrm[:, sf, sk].T)
            contrib = s_hat.astype(np.float64) * angle[sf, sk][:, None]
            for c in range(3):
                S[:, c] += np.bincount(flat[sc], contrib[:, c], minlength=ncomp)
        rep = np.empty(ncomp, np.intp)
        rep[flat] = np.arange(nc)
        gn = nrm.reshape(3, -1)[:, rep].T.astype(np.float64)  # group normal
        S -= np.sum(S * gn, axis=1, keepdims=True) * gn
        length = np.sqrt(np.sum(S * S, axis=1))
        nz = length > 0
        S[nz] /= length[nz, None]
        tangents = S.astype(np.float32)
        signs = np.where(orient[rep // 3], np.float32(1.0), np.float32(-1.0))

        # groups with no healthy member get no frame: the reference's default
        member = np.zeros(ncomp, bool)
        member[flat[np.repeat(~gwa, 3)]] = True
        tangents[~member] = _DEFAULT_TANGENT
        signs[~member] = -1.0

        # sub-groups: only when two members' projected vOs may be exactly opposite
        extra = self._split_subgroups(
            lab, tangents, signs, gn, vos, nrm, angle, gwa, orient, face
        )
        if extra is not None:
            corners, ext_t, ext_s = extra
            flat[corners] = ncomp + np.arange(len(corners))
            tangents = np.concatenate([tangents, ext_t])
            signs = np.concatenate([signs, ext_s])

        # default frame row, and degenerate triangles copy from healthy corners
        default = len(tangents)
        tangents = np.concatenate([tangents, _DEFAULT_TANGENT[None]])
        signs = np.concatenate([signs, np.float32([-1.0])])
        full = np.full((m, 3), default, np.intp)
        full[good] = lab
        if not all_good:
            first = np.full(len(P), -1, np.intp)
            gcorner = Wg.reshape(-1)
            first[gcorner[::-1]] = np.arange(nc)[::-1]  # first healthy corner per welded vertex
            src = first[W[degenerate]]
            full[degenerate] = np.where(src >= 0, flat[np.maximum(src, 0)], default)

        area = face["area"]
        stats = dict(
            faces=int(m),
            degenerate_triangles=int(m - mg),
            degenerate_uv_triangles=int(np.count_nonzero(~(np.abs(area) > _FLT_MIN))),
            mirrored_triangles=int(np.count_nonzero(~gwa & ~face["orient"])),
            subgroup_corners=0 if extra is None else int(len(extra[0])),
        )
        return CornerFrames(full, tangents, signs, stats)

    # -- exact sub-groups for the few groups that may need them ------------------------------
    def _split_subgroups(self, lab, tangents, signs, gn, vos, nrm, angle, gwa, orient, face):
        mg = lab.shape[0]
        flat = lab.reshape(-1)
        # Cheap test. With the 180-degree threshold two members split only when their projected
        # vOs (or vOt) point exactly opposite. If every healthy member's vOs lies strictly on the
        # side of the group tangent m, and every vOt strictly on the side of sign * (n x m), no
        # two can be opposite; groups with a member that fails either test are done pairwise.
        m = tangents.astype(np.float32)
        b = (np.cross(gn, m) * signs[:, None]).astype(np.float32)
        vot = face["vot"]
        dot_s = np.zeros((mg, 3), np.float32)
        dot_t = np.zeros((mg, 3), np.float32)
        for c in range(3):
            dot_s += np.take(m[:, c], lab) * vos[c][:, None]
            dot_t += np.take(b[:, c], lab) * vot[c][:, None]
        suspect = ((dot_s < _SPLIT_TEST) | (dot_t < _SPLIT_TEST)) & ~gwa[:, None]
        if not suspect.any():
            return None
        groups = np.unique(flat[suspect.reshape(-1)])
        in_flagged = np.zeros(len(tangents), bool)
        in_flagged[groups] = True
        corners = np.flatnonzero(in_flagged[flat])  # every corner (healthy or not) of those groups
        # keep groups with at least two healthy members (otherwise nothing can split)
        healthy = ~np.repeat(gwa, 3)[corners]
        count = np.bincount(flat[corners][healthy], minlength=len(tangents))
        corners = corners[count[flat[corners]] >= 2]
        if len(corners) == 0:
            return None
        corners = corners[np.argsort(flat[corners], kind="stable")]
        g = flat[corners]
        f = corners // 3
        k = corners % 3
        n = nrm[:, f, k].T  # (C, 3) float32
        vot = face["vot"][:, f].T
        s_hat = _project_normalize(vos[:, f].T, n)
        t_hat = _project_normalize(vot, n)
        # all ordered pairs (i, j) inside each group
        start = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
        size = np.diff(np.r_[start, len(g)])
        gsize = np.repeat(size, size)
        gstart = np.repeat(start, size)
        i = np.repeat(np.arange(len(g)), gsize)
        j = np.repeat(gstart, gsize) + _ranges(gsize)
        # the pair's projections use the normal of corner i (the group's vertex)
        ni = n[i]
        sj = _project_normalize(vos[:, f[j]].T, ni)
        tj = _project_normalize(vot[j], ni)
        cos_s = np.sum(s_hat[i] * sj, axis=1, dtype=np.float32)
        cos_t = np.sum(t_hat[i] * tj, axis=1, dtype=np.float32)
        anyg = gwa[f[i]] | gwa[f[j]]
        inside = anyg | (i == j) | ((cos_s > -1.0) & (cos_t > -1.0))
        use = inside & ~gwa[f[j]]
        w = np.where(use, angle[f[j], k[j]], 0.0).astype(np.float64)
        acc = np.zeros((len(g), 3))
        for c in range(3):
            acc[:, c] = np.bincount(i, w * sj[:, c], minlength=len(g))
        length = np.sqrt(np.sum(acc * acc, axis=1))
        nz = length > 0
        acc[nz] /= length[nz, None]
        sign = np.where(orient[f], np.float32(1.0), np.float32(-1.0))
        return corners, acc.astype(np.float32), sign


# --------------------------------------------------------------------------------------------
# building blocks (module-level so tests can reach them)


def _weld(P, Nrm, UV) -> np.ndarray:
    """(N,) welded vertex id per vertex: the smallest index with bit-equal attributes."""
    n = len(P)
    if n == 0:
        return np.zeros(0, np.intp)
    data = np.concatenate([P, Nrm, UV], axis=1) + np.float32(0.0)  # -0.0 -> +0.0
    bits = data.view(np.uint32)
    h = np.zeros(n, np.uint64)
    with np.errstate(over="ignore"):
        for c in range(bits.shape[1]):
            h ^= bits[:, c].astype(np.uint64)
            h *= np.uint64(0x100000001B3)
            h ^= h >> np.uint64(29)
    order = np.argsort(h, kind="stable")
    hs = h[order]
    new = np.empty(n, bool)
    new[0] = True
    np.not_equal(hs[1:], hs[:-1], out=new[1:])
    if new.all():
        return np.arange(n)
    first = order[np.maximum.accumulate(np.where(new, np.arange(n), 0))]
    same = np.all(bits[order] == bits[first], axis=1)
    if not same.all():  # a hash collision: do it exactly
        rows = np.ascontiguousarray(bits).view(np.dtype((np.void, bits.shape[1] * 4))).ravel()
        _, idx, inv = np.unique(rows, return_index=True, return_inverse=True)
        return idx[inv.ravel()]
    wid = np.empty(n, np.intp)
    wid[order] = first
    return wid


def _face_derivatives(pos, uvc) -> dict:
    """Face-level MikkTSpace quantities in float32 with the reference's operation order."""
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = pos
    (u0, v0), (u1, v1), (u2, v2) = uvc
    t21x, t21y = u1 - u0, v1 - v0
    t31x, t31y = u2 - u0, v2 - v0
    d1 = (x1 - x0, y1 - y0, z1 - z0)
    d2 = (x2 - x0, y2 - y0, z2 - z0)
    area = t21x * t31y - t21y * t31x
    os_ = [t31y * a - t21y * b for a, b in zip(d1, d2)]
    len_os = np.sqrt(os_[0] * os_[0] + os_[1] * os_[1] + os_[2] * os_[2])
    orient = area > 0
    nz_area = np.abs(area) > _FLT_MIN
    abs_area = np.abs(area)
    with np.errstate(divide="ignore", invalid="ignore"):
        sgn = np.where(orient, np.float32(1.0), np.float32(-1.0))
        scale_s = np.where(nz_area & (len_os > _FLT_MIN), sgn / len_os, np.float32(0.0))
        mag_s = np.where(nz_area, len_os / abs_area, np.float32(0.0))
        # vOt's magnitude decides "group with any" too
        ot_ = [-t31x * a + t21x * b for a, b in zip(d1, d2)]
        len_ot = np.sqrt(ot_[0] * ot_[0] + ot_[1] * ot_[1] + ot_[2] * ot_[2])
        mag_t = np.where(nz_area, len_ot / abs_area, np.float32(0.0))
        scale_t = np.where(nz_area & (len_ot > _FLT_MIN), sgn / len_ot, np.float32(0.0))
    gwa = ~(nz_area & (np.abs(mag_s) > _FLT_MIN) & (np.abs(mag_t) > _FLT_MIN))
    vos = np.empty((3, len(area)), np.float32)
    vot = np.empty((3, len(area)), np.float32)
    for c in range(3):
        np.multiply(scale_s, os_[c], out=vos[c])
        np.multiply(scale_t, ot_[c], out=vot[c])
    return dict(area=area, orient=orient, gwa=gwa, vos=vos, vot=vot)


def _project_normalize(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """NormalizeSafe(v - dot(n, v) n) in float32, rows of (K, 3)."""
    v = v.astype(np.float32)
    n = n.astype(np.float32)
    d = v[:, 0] * n[:, 0] + v[:, 1] * n[:, 1] + v[:, 2] * n[:, 2]
    p = v - d[:, None] * n
    ln = np.sqrt(p[:, 0] * p[:, 0] + p[:, 1] * p[:, 1] + p[:, 2] * p[:, 2])
    nz = ln > 0
    p[nz] *= (np.float32(1.0) / ln[nz])[:, None]
    return p


def _corner_angles(pos, nrm) -> np.ndarray:
    """(M, 3) float32 angle at each corner between its two edges projected on the normal plane."""
    # edge e_k runs from vertex k to vertex k+1
    e = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        e.append([pos[b][c] - pos[a][c] for c in range(3)])
    ee = [e[k][0] * e[k][0] + e[k][1] * e[k][1] + e[k][2] * e[k][2] for k in range(3)]
    out = np.empty((len(ee[0]), 3), np.float32)
    for k in range(3):
        prev, this = e[(k + 2) % 3], e[k]
        n0, n1, n2 = nrm[0][:, k], nrm[1][:, k], nrm[2][:, k]
        a = n0 * prev[0] + n1 * prev[1] + n2 * prev[2]  # n . e_prev   (v1 = -e_prev)
        b = n0 * this[0] + n1 * this[1] + n2 * this[2]  # n . e_this   (v2 = e_this)
        dot = -(prev[0] * this[0] + prev[1] * this[1] + prev[2] * this[2]) + a * b
        den = (ee[(k + 2) % 3] - a * a) * (ee[k] - b * b)
        with np.errstate(divide="ignore", invalid="ignore"):
            cos = np.where(den > 0, dot / np.sqrt(den), np.float32(0.0))
        np.clip(cos, -1.0, 1.0, out=cos)
        # near 0 or 180 degrees the closed form loses the reference's exact 0 / pi: redo those
        # corners with the reference's own steps
        flat = np.flatnonzero(~(np.abs(cos) < _FLAT_COS))
        if len(flat):
            n = np.stack([n0[flat], n1[flat], n2[flat]], axis=1)
            v1 = -np.stack([prev[c][flat] for c in range(3)], axis=1)
            v2 = np.stack([this[c][flat] for c in range(3)], axis=1)
            p1 = _project_normalize(v1, n)
            p2 = _project_normalize(v2, n)
            exact = p1[:, 0] * p2[:, 0] + p1[:, 1] * p2[:, 1] + p1[:, 2] * p2[:, 2]
            cos[flat] = np.clip(exact, -1.0, 1.0)
        out[:, k] = np.arccos(cos)
    return out


def _pair_edges(W: np.ndarray, nv: int) -> np.ndarray:
    """Pair triangle edges like the reference; returns out_link (3M,) intp, -1 where unpaired.

    Edge ``3f + k`` runs from corner ``3f + k`` to the next corner of face f. Edges pair when
    they join the same two welded vertices in opposite directions; on edges shared by more than
    two triangles, the i-th edge running low->high pairs with the i-th running high->low, in
    face order (what the reference's sort-and-claim loop produces). ``out_link[c]`` is the corner,
    at the same vertex, of the triangle across corner c's outgoing edge.
    """
    mg = len(W)
    ne = 3 * mg
    out_link = np.full(ne, -1, np.intp)
    if mg == 0:
        return out_link
    a = W.reshape(-1).astype(np.int64)
    b = W[:, [1, 2, 0]].reshape(-1).astype(np.int64)
    up = a < b  # direction: low -> high
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    key = lo * nv + hi
    ebits = max(1, int(ne - 1).bit_length())
    kbits = max(1, int(nv * nv * 2).bit_length())
    eid = np.arange(ne, dtype=np.int64)
    if kbits + ebits <= 63:
        packed = ((key * 2 + up) << ebits) | eid
        packed.sort()
        order = packed & ((1 << ebits) - 1)
        skey = packed >> (ebits + 1)
    else:
        order = np.lexsort((eid, up, key))
        skey = key[order]
    sup = up[order]
    # runs of equal undirected key; inside a run the high->low edges come first, each in face order
    start_flag = np.empty(ne, bool)
    start_flag[0] = True
    np.not_equal(skey[1:], skey[:-1], out=start_flag[1:])
    starts = np.flatnonzero(start_flag)
    sizes = np.diff(np.append(starts, ne))
    n_down = np.add.reduceat((~sup).astype(np.int64), starts)
    n_pair = np.minimum(n_down, sizes - n_down)
    has = n_pair > 0
    if not has.any():
        return out_link
    starts, n_down, n_pair = starts[has], n_down[has], n_pair[has]
    # pair j-th down edge (starts + j) with j-th up edge (starts + n_down + j)
    j = _ranges(n_pair)
    pos_down = np.repeat(starts, n_pair) + j
    pos_up = pos_down + np.repeat(n_down, n_pair)
    ea = order[pos_down]
    eb = order[pos_up]
    # corner at the edge's start has it as outgoing edge; the partner's corner at that vertex is
    # the end of the partner's edge (the next corner of its face)
    out_link[ea] = _next_corner(eb)
    out_link[eb] = _next_corner(ea)
    return out_link


def _next_corner(c: np.ndarray) -> np.ndarray:
    r = c % 3
    return c - r + (r + 1) % 3


def _ranges(counts: np.ndarray) -> np.ndarray:
    """concatenate([arange(k) for k in counts]) without a loop."""
    counts = np.asarray(counts, np.int64)
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, np.int64)
    ends = np.cumsum(counts)
    out = np.ones(total, np.int64)
    out[0] = 0
    nzc = counts[counts > 0]
    nz_ends = ends[counts > 0]
    out[nz_ends[:-1]] = 1 - nzc[:-1]
    return np.cumsum(out)


def _components(out_link: np.ndarray, keep: np.ndarray | None) -> tuple[np.ndarray, int]:
    """Connected components of corners joined by ``out_link`` (where ``keep``)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(out_link)
    has = out_link >= 0
    if keep is not None:
        has &= keep
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(has, out=indptr[1:])
    g = csr_matrix(
        (np.ones(int(indptr[-1]), np.int8), out_link[has], indptr), shape=(n, n)
    )
    ncomp, labels = connected_components(g, directed=False)
    return labels.astype(np.intp), int(ncomp)


def _link_keep(out_link, orient, active):
    """Links between triangles of equal orientation (and both active)."""
    c = np.flatnonzero(out_link >= 0)
    fa = c // 3
    fb = out_link[c] // 3
    ok = orient[fa] == orient[fb]
    if active is not None:
        ok &= active[fa] & active[fb]
    keep = np.zeros(len(out_link), bool)
    keep[c[ok]] = True
    return keep


def _groups(out_link, orient, active):
    return _components(out_link, _link_keep(out_link, orient, active))


def _resolve_group_with_any(out_link, gwa, orient):
    """Orientation that each group-with-any triangle inherits, and which of them any group reaches.

    The reference lets the first group (in creation order: the group's first healthy corner) that
    reaches such a triangle decide its orientation. A triangle that only groups of one orientation
    can reach takes it directly; for the rest (touched by both kinds) the min-key rule is iterated
    to a fixed point.
    """
    orient = orient.copy()
    nc = len(out_link)
    cface = np.arange(nc) // 3
    c = np.flatnonzero(out_link >= 0)
    fa, fb = c // 3, out_link[c] // 3
    # potential reach: group-with-any triangles joined to everything
    wild = gwa[fa] | gwa[fb] | (orient[fa] == orient[fb])
    keep = np.zeros(nc, bool)
    keep[c[wild]] = True
    labels, ncomp = _components(out_link, keep)
    healthy = ~gwa[cface]
    has_pos = np.zeros(ncomp, bool)
    has_neg = np.zeros(ncomp, bool)
    has_pos[labels[healthy & orient[cface]]] = True
    has_neg[labels[healthy & ~orient[cface]]] = True
    lab3 = labels.reshape(-1, 3)
    pos = has_pos[lab3].any(axis=1) & gwa
    neg = has_neg[lab3].any(axis=1) & gwa
    orient[pos & ~neg] = True
    orient[neg & ~pos] = False
    active = ~gwa | pos | neg
    amb = np.flatnonzero(pos & neg)
    if len(amb) == 0:
        return orient, active
    # ambiguous: take the orientation of the adjacent group created first, until stable
    amb_mask = np.zeros(len(gwa), bool)
    amb_mask[amb] = True
    both = np.concatenate([c, out_link[c]])
    other = np.concatenate([out_link[c], c])
    sel = amb_mask[both // 3] & active[other // 3]
    cand_face, cand_corner = both[sel] // 3, other[sel]
    ids = np.arange(nc)
    for _ in range(_MAX_RESOLVE_PASSES):
        labels, ncomp = _groups(out_link, orient, active)
        key = np.full(ncomp, np.iinfo(np.int64).max, np.int64)
        hc = ids[healthy]
        key[labels[hc][::-1]] = hc[::-1]  # smallest healthy corner of each group
        ck = key[labels[cand_corner]]
        co = orient[cand_corner // 3]
        valid = ck < np.iinfo(np.int64).max
        if not valid.any():
            break
        cf, ck, co = cand_face[valid], ck[valid], co[valid]
        o = np.lexsort((ck, cf))
        cf, co = cf[o], co[o]
        firsts = np.r_[True, cf[1:] != cf[:-1]]
        new = orient.copy()
        new[cf[firsts]] = co[firsts]
        if np.array_equal(new, orient):
            break
        orient = new
    return orient, active


def _all_default(m: int, degenerate: int) -> CornerFrames:
    stats = dict(
        faces=m, degenerate_triangles=degenerate, degenerate_uv_triangles=0,
        mirrored_triangles=0, subgroup_corners=0,
    )
    return CornerFrames(
        np.zeros((m, 3), np.intp), _DEFAULT_TANGENT[None].copy(), np.float32([-1.0]), stats
    )


def _close_frames(table, la, lb, tol) -> np.ndarray:
    ta, tb = table[la], table[lb]
    d = ta[:, :3].astype(np.float64) - tb[:, :3]
    return (ta[:, 3] == tb[:, 3]) & (np.sum(d * d, axis=1) <= tol * tol)


def _weld_runs(table, vert, label, tol) -> np.ndarray:
    """Within each vertex, map every frame to the first earlier frame it is close to."""
    k = len(vert)
    target = np.arange(k)
    if k < 2:
        return target
    o = np.lexsort((label, vert))
    v = vert[o]
    start = np.flatnonzero(np.r_[True, v[1:] != v[:-1]])
    size = np.diff(np.r_[start, k])
    multi = size > 1
    if not multi.any():
        return target
    # compare each member of a run with every earlier member of that run (runs are tiny)
    start, size = start[multi], size[multi]
    ii = np.repeat(start, size) + _ranges(size)  # member positions
    run_start = np.repeat(start, size)
    cnt = ii - run_start  # how many earlier members
    a = np.repeat(ii, cnt)
    b = np.repeat(run_start, cnt) + _ranges(cnt)
    close = _close_frames(table, label[o[a]], label[o[b]], tol)
    best = np.full(k, -1, np.int64)
    # earliest close predecessor: write in reverse order of b so the smallest wins
    ra, rb = a[close][::-1], b[close][::-1]
    best[ra] = rb
    tgt_sorted = np.arange(k)
    has = best >= 0
    tgt_sorted[has] = best[has]
    # follow chains to their root (a few passes are enough for tiny runs)
    for _ in range(8):
        nxt = tgt_sorted[tgt_sorted]
        if np.array_equal(nxt, tgt_sorted):
            break
        tgt_sorted = nxt
    target[o] = o[tgt_sorted]
    return target


def _any_perpendicular(n: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each row of ``n`` (rows of (K, 3))."""
    n = n.astype(np.float64)
    axis = np.zeros_like(n)
    axis[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    t = np.cross(n, axis)
    ln = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.where(ln > 0, t / np.where(ln > 0, ln, 1), np.array([1.0, 0.0, 0.0]))
    return t.astype(np.float32)
