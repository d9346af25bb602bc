"""MikkTSpace tangent frames in vectorised numpy: per-corner tangents and the vertex split.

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

Deliberate differences from the reference code (tests/test_tangents.py measures agreement with
the WASM build of it, npm ``mikktspace``):

- Its neighbour search sorts the edge list by first vertex, then sub-sorts each run of equal
  first vertex by second vertex (and each run of equal edges by face), but its loops skip the
  final run (in the C code and in the Rust port). Edges in that one run can miss their partner,
  so the reference may split one or two fans per mesh that this module keeps whole; elsewhere
  the pairing is identical, ties included. (Reproducing it would need the reference's
  welded-vertex numbering and quicksort order.)
- Normals are taken to be unit length (as :class:`MeshData` promises); the closed-form corner
  angle assumes it.
- Bit-equal NaN attributes weld here; the reference never welds NaN (meshes with NaN are
  rejected before this anyway).
"""

# --------------------------------------------------------------------------------------------
# Glossary: the abbreviations in this module's names (shapes: M faces, N vertices, L frame
# labels, G groups, K a selection of rows; "float32" etc. are the dtypes).
#
# Sizes and numbering
#   m, M          number of input faces; nv, N: number of vertices.
#   mg            number of healthy (non-degenerate) faces: the solver's face axis.
#   nc            3 * mg, the number of healthy corners. Corner ``c = k * mg + f`` is corner k of
#                 healthy face f (k-major), so per-corner arrays are (3, mg) and face-level
#                 (mg,) arrays broadcast over them; edge ``k * mg + f`` leaves that corner.
#   ne            3 * mg edges; ncomp, G: number of groups.
#   k             corner within a face (0..2); c: an xyz component index (0..2) in the
#                 ``for c in range(3)`` loops, a corner id (0..3 * mg) in the docstrings.
# Inputs and per-vertex / per-corner attributes
#   P, Nrm, UV    (N, 3), (N, 3), (N, 2) float32 positions, unit normals, texture coordinates
#                 (``_Solver.P``, ``_Solver.N``, ``_Solver.UV``).
#   F, FT         (M, 3) intp faces (vertex indices) and their (3, M) transpose.
#   VT            (8, N) float32 vertex table: rows 0-2 position, 3-5 normal, 6-7 uv.
#   wid           (N,) intp welded vertex of each vertex (smallest bit-equal index), or None
#                 when no two vertices are bit-equal (the welded vertex is the index).
#   A             (8, 3, mg) float32: ``A[a, k, f]`` is attribute a (VT's rows) of corner k of
#                 healthy face f ((8, 3, M) until the degenerate faces are dropped); ``A[3:6]``
#                 is ``nrm``, the (3 components, 3 corners, mg) corner normals.
#   Wt, Wt_all    (3, mg) / (3, M) intp welded vertex of each corner (healthy / all faces).
#   wflat         (3 * mg,) ``Wt`` flattened: the welded vertex of each corner id.
#   fan           a ``_Fan``: corners per welded vertex (N,) intp and ``wflat``.
#   topo          a ``_Topology``: pairs, fan, mg and rank, what grouping needs.
#   perm          (M,) intp permutation sorting faces by first vertex, or None (input order).
#   rank          (mg,) intp input index of each healthy face (for the reference's tie breaks
#                 by face order), or None when it is the position itself.
#   good          (mg,) intp input rows of the healthy faces; degenerate: (M,) bool, two equal
#                 positions; all_good: no face is degenerate.
# Face-level quantities (``face``, a ``_FaceTerms`` from ``_face_derivatives``; names after
# mikktspace.c where they mirror it)
#   vOs, vOt      the reference's names for the per-face derivatives of position along u and v,
#                 normalised and multiplied by the orientation sign (zero where it leaves them
#                 so); here ``vos``, ``vot``: (3, mg) float32, component-major. ``os_``, ``ot_``
#                 are the unnormalised ones (three (mg,) float32), ``len_os``, ``len_ot`` their
#                 lengths (the reference's fLenOs, fLenOt).
#   t21x, t21y,   (mg,) float32 UV edge vectors uv1 - uv0 and uv2 - uv0 (the reference's names);
#   t31x, t31y    d1, d2: three (mg,) float32 arrays each, the position edges p1 - p0, p2 - p0.
#   area          (mg,) float32 signed UV area (times 2: the reference's fSignedAreaSTx2);
#                 abs_area its magnitude, sgn the float32 sign (+1 / -1) derived from orient.
#   orient        (mg,) bool, orientation-preserving (area > 0) -- the reference's
#                 ORIENT_PRESERVING; group-with-any faces inherit theirs (_resolve_group_with_any).
#   gwa           (mg,) bool, group-with-any faces: zero UV area or zero derivative length (the
#                 reference's GROUP_WITH_ANY); any_gwa: whether there is one.
#   flat_uv       (mg,) bool, UV area zero up to float32 rounding (the report's
#                 degenerate_uv_triangles); tol, gmax, l1, cand: its bound, the largest UV
#                 coordinate, L1 edge lengths and candidate faces.
#   angle         (3, mg) float32 corner angle between the two edges projected on the normal
#                 plane (e_prev, e_this / prev, this: the corner's incoming and outgoing edge).
# Pairing and groups
#   ea, eb        (K,) intp edge ids of paired edges (``pairs``, a ``_Pairs``); a pair joins two
#                 faces across a shared edge. s2: (K,) bool edge direction (low -> high vertex);
#                 k2: undirected edge keys; lone / crowded: edges on non-manifold vertex pairs.
#   out           (3 * mg,) intp links (``_links``): the corner at the same welded vertex across
#                 corner c's outgoing edge, -1 where none.
#   c_or, c_act   (3 * mg,) bool orient / active per corner id (``np.tile`` of the face array);
#                 cface: (3 * mg,) intp face of each corner id.
#   active        (mg,) bool faces some group reaches (None: all); amb: gwa faces reachable by
#                 both orientations; has_pos / has_neg: components holding a healthy face of
#                 that orientation; cand_face, cand_corner, ck, co, cf: the candidates deciding
#                 an ambiguous face (face, adjacent corner, creation key, its orientation).
#   lab, labf     (3, mg) intp group (later frame label) of each corner, and its flat view;
#                 roots: (G,) intp the corner each group is named after; lab3: (3, mg) view.
#   S             group tangents: three (G,) float64 arrays, the weighted sum of vOs, then
#                 projected and normalised in place; gn: three (G,) float64, the group normals
#                 (its root corner's normal); dn: S . gn. ``groups``: a ``_Groups`` record of
#                 lab, S, gn, table_s and the resolved orient.
#   plen2, steep  (3, mg) float32 1 - (n . vOs)^2 and the corner ids where it is below _STEEP
#                 (vOs nearly along n: projected per corner); sf: their faces; n_s: normals.
#   s_hat, t_hat  (K, 3) float32 vOs / vOt projected on a corner's normal plane and normalised.
#   m, b          (in _split_subgroups) the group tangents and sign * (n x m) as three (G,)
#                 float32 arrays; dot_s, dot_t: (3, mg) each member's vOs . m and vOt . b.
# Frame tables (the result)
#   table_t       (L, 3) float32 unit tangents per label; table_s: (L,) float32 signs (+-1).
#   extra         a ``_SubGroups``: sub-group corners with their own frame (corners (K,),
#                 tangents (K, 3), signs (K,)), or None; ext_t, ext_s: its tangents and signs.
#   default       the label of the reference's default frame ``(1, 0, 0, -1)``.
#   lab_all, full (3, M) intp label per corner of every face (input order), and its (M, 3) view.
#   odd           corner ids ``3 * face + k`` whose label differs from their vertex's label.
# Vertex split (split_vertices)
#   la, lb        (K,) intp labels compared; ta, tb: their rows of ``table`` ((L + 1, 4) float32
#                 tangent xyz and w, last row the unused-vertex frame); tol: weld tolerance.
#   primary       (N,) intp the label each output vertex takes; odd_label, odd_vert: (K,) the
#                 label and vertex of each odd corner.

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from bumptool.preprocess.mesh import MeshData

__all__ = [
    "CornerFrames", "corner_frames", "corner_tangents", "generate_tangents", "split_vertices"
]

_FLT_MIN = np.float32(np.finfo(np.float32).tiny)  # the reference's NotZero threshold
_DEFAULT_TANGENT = np.array([1.0, 0.0, 0.0], np.float32)  # frame of corners no group reaches
_SPLIT_TEST = 1e-3  # cos below which a group member may be antiparallel to another one
_MAX_RESOLVE_PASSES = 16
_PAIR_BLOCK = 1 << 22  # member pairs evaluated at once when splitting sub-groups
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
    - ``vertex_labels``: (N,) intp, the label of one corner of each vertex (-1 for vertices no
      face uses), and ``odd_corners``: the corners (``3 * face + k``) whose label differs from
      their vertex's; both None when not computed. Empty ``odd_corners``: nothing to split.
    """

    labels: np.ndarray
    tangents: np.ndarray
    signs: np.ndarray
    stats: dict
    vertex_labels: np.ndarray | None = None
    odd_corners: np.ndarray | None = None

    def corner_tangents(self) -> np.ndarray:
        """(M, 3, 4) float32: tangent xyz and w for every face corner."""
        out = np.empty(self.labels.shape + (4,), np.float32)
        out[..., :3] = np.take(self.tangents, self.labels, axis=0)
        out[..., 3] = np.take(self.signs, self.labels)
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

    The frames are :func:`corner_frames`' (MikkTSpace fed the mesh's v-up UVs as they are, which
    for a glTF file is (u, 1 - v) of what it stores). Corners that share an input vertex are
    welded back into one output vertex when their tangents differ by at most
    ``weld_tolerance`` (Euclidean distance of the unit vectors) and their signs agree; every
    other frame gets a copy of the vertex. Faces are re-indexed; positions, normals, UVs, name,
    material and extras are carried over (arrays that do not change are shared with ``mesh``).
    Input vertices no face uses are kept, with tangent ``(1, 0, 0, 1)``. Zero tangents (a group
    whose weighted sum vanishes) and non-finite ones (NaN input) are replaced by a unit vector
    perpendicular to the normal, so the output is always a valid glTF TANGENT.

    Returns the new mesh and stats: ``faces``, ``vertices_in``, ``vertices_out``,
    ``mirrored_triangles`` (faces with an orientation-reversing UV mapping: w = -1),
    ``degenerate_uv_triangles`` (UV area zero up to float32 rounding),
    ``degenerate_triangles`` (two equal positions), ``group_with_any_triangles`` (what
    MikkTSpace itself treats as degenerate: exactly zero UV area or derivative),
    ``subgroup_corners`` (corners whose group split because of exactly opposite derivatives),
    ``zero_tangents`` (replaced as said). Raises ValueError when the mesh has no normals or UVs.
    """
    if mesh.normals is None:
        raise ValueError("tangent generation needs vertex normals")
    if mesh.uvs is None:
        raise ValueError("tangent generation needs texture coordinates (UVs)")
    frames = corner_frames(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    faces, source, vertex_tangents = split_vertices(
        mesh.faces, frames, mesh.vertex_count, weld_tolerance=weld_tolerance
    )
    if len(source) == mesh.vertex_count:  # nothing split: the attributes are the input's
        positions, normals, uvs = mesh.positions, mesh.normals, mesh.uvs
    else:
        positions, normals, uvs = (
            np.take(x, source, axis=0) for x in (mesh.positions, mesh.normals, mesh.uvs)
        )
    t = vertex_tangents
    zero = (t[:, 0] == 0) & (t[:, 1] == 0) & (t[:, 2] == 0)
    if not np.isfinite(t).all():  # NaN in the input (normals, UVs): do not pass it on
        zero |= ~np.isfinite(t).all(axis=1)
        t[:, 3] = np.where(np.isfinite(t[:, 3]), t[:, 3], 1.0)
    n_zero = int(np.count_nonzero(zero))
    if n_zero:
        t[zero, :3] = _any_perpendicular(normals[zero])
    out = mesh.copy(positions=positions, faces=faces, normals=normals, uvs=uvs, tangents=t)
    stats = dict(frames.stats)
    stats.update(
        vertices_in=int(mesh.vertex_count), vertices_out=int(len(source)), zero_tangents=n_zero
    )
    return out, stats


def split_vertices(
    faces: np.ndarray, frames: CornerFrames, vertex_count: int, *, weld_tolerance: float = 1e-4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split vertices so that every corner's frame becomes a vertex attribute.

    Returns ``(faces, source, tangents)``: the re-indexed (M, 3) uint32 faces (the input array
    itself when nothing splits), the (N',) intp input vertex each output vertex copies (use it
    to carry any other per-vertex attribute), and the (N', 4) float32 vertex tangents. Input
    vertices keep their index, extra copies are appended; vertices no face uses get
    ``(1, 0, 0, 1)``.
    """
    faces = np.asarray(faces).reshape(-1, 3)
    n = int(vertex_count)
    table = np.empty((len(frames.tangents) + 1, 4), np.float32)
    table[:-1, :3] = frames.tangents
    table[:-1, 3] = frames.signs
    table[-1] = (1.0, 0.0, 0.0, 1.0)  # row -1: vertices no face uses

    if frames.vertex_labels is not None and len(frames.vertex_labels) == n:
        primary, odd = frames.vertex_labels, frames.odd_corners
        odd_label = frames.labels[odd // 3, odd % 3]
        odd_vert = faces[odd // 3, odd % 3].astype(np.intp)
    else:
        vert = faces.reshape(-1).astype(np.intp)
        labels = frames.labels.reshape(-1)
        # primary frame of each vertex: the frame of one of its corners (the last one written)
        primary = np.full(n, -1, np.intp)
        primary[vert] = labels
        odd = np.flatnonzero(labels != primary[vert])
        odd_label, odd_vert = labels[odd], vert[odd]
    if len(odd):
        far = ~_close_frames(table, odd_label, primary[odd_vert], weld_tolerance)
        odd, odd_label, odd_vert = odd[far], odd_label[far], odd_vert[far]
    if len(odd) == 0:
        out_faces = faces if faces.dtype == np.uint32 else faces.astype(np.uint32)
        return out_faces, np.arange(n), np.take(table, primary, axis=0)
    # One extra vertex per distinct (vertex, frame) pair, then weld near-equal extra frames.
    key = odd_vert.astype(np.int64) * len(table) + odd_label
    uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    extra_vert = odd_vert[first]
    extra_label = odd_label[first]
    target = _weld_runs(table, extra_vert, extra_label, weld_tolerance)
    keep = target == np.arange(len(uniq))
    renum = np.cumsum(keep) - 1
    new_index = faces.reshape(-1).astype(np.intp)
    new_index[odd] = n + renum[target[inverse]]
    source = np.concatenate([np.arange(n), extra_vert[keep]])
    primary = np.concatenate([primary, extra_label[keep]])
    return new_index.reshape(-1, 3).astype(np.uint32), source, np.take(table, primary, axis=0)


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
# records passed between the solver's steps (mg healthy faces; see the glossary)


@dataclass(frozen=True, slots=True)
class _FaceTerms:
    """Face-level MikkTSpace quantities of the healthy faces (:func:`_face_derivatives`).

    - ``area``: (mg,) float32 signed UV area times 2 (the reference's fSignedAreaSTx2).
    - ``orient``: (mg,) bool, ``area > 0`` (orientation-preserving), before group-with-any
      faces inherit an orientation (:func:`_resolve_group_with_any`).
    - ``gwa``: (mg,) bool, group-with-any: zero UV area or zero derivative length.
    - ``vos``, ``vot``: (3, mg) float32, the reference's vOs / vOt (derivative of position along
      u / v, normalised, times the orientation sign; zero where the reference leaves them zero).
    - ``flat_uv``: (mg,) bool, UV area zero up to float32 rounding (for the report).
    - ``d1``, ``d2``: three (mg,) float32 arrays each (x, y, z), the edges p1 - p0 and p2 - p0.
    """

    area: np.ndarray
    orient: np.ndarray
    gwa: np.ndarray
    vos: np.ndarray
    vot: np.ndarray
    flat_uv: np.ndarray
    d1: tuple[np.ndarray, np.ndarray, np.ndarray]
    d2: tuple[np.ndarray, np.ndarray, np.ndarray]


class _Pairs(NamedTuple):
    """Paired edges (:func:`_pair_edges`): ``ea``, ``eb`` (K,) intp edge ids; pair i joins the
    faces of edges ``ea[i]`` and ``eb[i]`` across their shared edge."""

    ea: np.ndarray
    eb: np.ndarray


class _Fan(NamedTuple):
    """The corners around each welded vertex: ``size`` (N,) intp corners per welded vertex,
    ``vertex`` (3 * mg,) intp the welded vertex of each corner id."""

    size: np.ndarray
    vertex: np.ndarray


@dataclass(frozen=True, slots=True)
class _Topology:
    """How the healthy faces' corners connect: what grouping needs besides orientations.

    - ``pairs``: the paired edges; ``fan``: the corners per welded vertex.
    - ``mg``: number of healthy faces (corner ids run over ``3 * mg``).
    - ``rank``: (mg,) intp input index of each healthy face, for the reference's choices that
      depend on face order; None when a face's position is its input index.
    """

    pairs: _Pairs
    fan: _Fan
    mg: int
    rank: np.ndarray | None


@dataclass(frozen=True, slots=True)
class _Groups:
    """The groups of one evaluation, as :func:`_split_subgroups` needs them (G groups).

    - ``labels``: (3, mg) intp group of each corner.
    - ``tangents``: the group tangents, three (G,) float64 arrays (x, y, z), unit or zero
      (the default frame's tangent for groups with no healthy member).
    - ``normals``: the group normals (its root corner's), three (G,) float64 arrays.
    - ``signs``: (G,) float32, +1 for orientation-preserving groups, -1 otherwise.
    - ``orient``: (mg,) bool face orientation after group-with-any faces inherited theirs.
    """

    labels: np.ndarray
    tangents: list[np.ndarray]
    normals: list[np.ndarray]
    signs: np.ndarray
    orient: np.ndarray


class _SubGroups(NamedTuple):
    """Corners that leave their group for a sub-group frame (:func:`_split_subgroups`):
    ``corners`` (K,) intp corner ids, ``tangents`` (K, 3) float32, ``signs`` (K,) float32."""

    corners: np.ndarray
    tangents: np.ndarray
    signs: np.ndarray


# --------------------------------------------------------------------------------------------
# the algorithm


class _Solver:
    """One evaluation of MikkTSpace.

    Internally corners are numbered ``k * mg + f`` (corner k of healthy face f, mg healthy faces):
    per-corner arrays are (3, mg), so face-level arrays broadcast over them without copies.
    """

    def __init__(self, P, Nrm, UV, F):
        self.P, self.N, self.UV, self.F = P, Nrm, UV, F

    def run(self) -> CornerFrames:
        F = self.F
        m, nv = len(F), len(self.P)
        if m == 0:
            return _all_default(0, 0)
        VT = np.empty((8, nv), np.float32)  # position, normal, uv of each vertex
        VT[0:3] = self.P.T
        VT[3:6] = self.N.T
        VT[6:8] = self.UV.T
        VT += np.float32(0.0)  # -0.0 -> 0.0, as the reference's == sees them
        wid = _weld(VT)
        # Faces in an order unrelated to their vertices make every gather below a cache miss:
        # work on them sorted by first vertex. Where the reference depends on face order
        # (ties), the original index decides (``rank``); results are put back in input order.
        perm = None if _coherent(F) else _order_by_first_vertex(F, nv)
        if perm is not None:
            F = np.take(F, perm, axis=0)
        FT = np.ascontiguousarray(F.T)
        A = np.empty((8, 3, m), np.float32)  # attribute c of corner k of face f
        for c in range(8):
            np.take(VT[c], FT, out=A[c])
        Wt = FT if wid is None else np.take(wid, FT)  # (3, m) welded vertex per corner
        degenerate = np.zeros(m, bool)
        for a, b in ((0, 1), (0, 2), (1, 2)):
            degenerate |= (A[0, a] == A[0, b]) & (A[1, a] == A[1, b]) & (A[2, a] == A[2, b])
        good = np.flatnonzero(~degenerate)
        mg = len(good)
        if mg == 0:
            return _all_default(m, m)
        all_good = mg == m
        if not all_good:
            A = np.ascontiguousarray(A[:, :, good])
            Wt_all, Wt = Wt, np.ascontiguousarray(Wt[:, good])
        nc = 3 * mg
        # original index of each healthy face, for the reference's order-dependent choices
        rank = None if perm is None else (perm if all_good else perm[good])

        face = _face_derivatives(A)
        gwa, orient = face.gwa, face.orient
        any_gwa = bool(gwa.any())
        pairs = _pair_edges(Wt, nv, rank)  # shared edges, paired as the reference pairs them
        wflat = Wt.reshape(-1)
        fan = _Fan(np.bincount(wflat, minlength=nv), wflat)  # corners per welded vertex
        topo = _Topology(pairs, fan, mg, rank)

        if any_gwa:
            orient, active = _resolve_group_with_any(topo, gwa, orient)
        else:
            active = None
        lab, roots = _groups(topo, orient, active)
        ncomp = len(roots)

        # Group tangent. Summing angle * normalize(vOs - (n.vOs) n) over a group equals the
        # projection of sum(angle / |vOs - (n.vOs) n| * vOs), as the group's corners share n:
        # accumulate the latter and project once per group.
        nrm = A[3:6]  # (3 components, 3 corners, mg)
        vos = face.vos  # (3 components, mg)
        angle = _corner_angles(A, face)  # (3, mg)
        d = nrm[0] * vos[0]
        d += nrm[1] * vos[1]
        d += nrm[2] * vos[2]
        plen2 = np.float32(1.0) - d * d
        steep = np.flatnonzero(plen2.reshape(-1) < _STEEP)
        with np.errstate(divide="ignore", invalid="ignore"):
            weight = angle / np.sqrt(plen2)
        wflat_w = weight.reshape(-1)
        wflat_w[steep] = 0.0  # vOs (nearly) along n: done per corner below, as the reference does
        if any_gwa:
            weight[:, gwa] = 0.0
        labf = lab.reshape(-1)
        S: list[np.ndarray] = [  # float64 (bincount with weights)
            np.bincount(labf, (weight * vos[c]).reshape(-1), minlength=ncomp) for c in range(3)
        ]
        if len(steep):
            sf = steep % mg
            keep = ~gwa[sf]
            steep, sf = steep[keep], sf[keep]
            n_s = nrm.reshape(3, nc)[:, steep].T
            s_hat = _project_normalize(vos[:, sf].T, n_s).astype(np.float64)
            s_hat *= angle.reshape(-1)[steep][:, None]
            for c in range(3):
                S[c] += np.bincount(labf[steep], s_hat[:, c], minlength=ncomp)
        gn = [np.take(nrm[c].reshape(-1), roots).astype(np.float64) for c in range(3)]
        dn = S[0] * gn[0] + S[1] * gn[1] + S[2] * gn[2]  # project on the group's normal plane
        for c in range(3):
            S[c] -= dn * gn[c]
        length = np.sqrt(S[0] * S[0] + S[1] * S[1] + S[2] * S[2])
        length[length == 0] = 1.0  # NormalizeSafe: a zero vector stays zero
        np.divide(1.0, length, out=length)
        table_t = np.empty((ncomp, 3), np.float32)
        for c in range(3):
            S[c] *= length
            table_t[:, c] = S[c]
        table_s = np.where(orient[roots % mg], np.float32(1.0), np.float32(-1.0))
        if any_gwa:  # groups with no healthy member get the reference's default frame
            member = np.zeros(ncomp, bool)
            member[lab[:, ~gwa].reshape(-1)] = True
            table_t[~member] = _DEFAULT_TANGENT
            table_s[~member] = -1.0
            for c in range(3):
                S[c][~member] = _DEFAULT_TANGENT[c]

        # sub-groups, for the few groups where two members may point exactly opposite
        groups = _Groups(lab, S, gn, table_s, orient)
        extra = _split_subgroups(groups, face, nrm, angle)
        if extra is not None:
            corners, ext_t, ext_s = extra
            labf[corners] = ncomp + np.arange(len(corners))
            table_t = np.concatenate([table_t, ext_t])
            table_s = np.concatenate([table_s, ext_s])

        # the default frame row; degenerate triangles copy from healthy corners
        default = len(table_t)
        table_t = np.concatenate([table_t, _DEFAULT_TANGENT[None]])
        table_s = np.concatenate([table_s, np.float32([-1.0])])
        if all_good:
            lab_all = lab
        else:
            lab_all = np.full((3, m), default, np.intp)
            for k in range(3):
                lab_all[k][good] = lab[k]
            first = np.full(nv, -1, np.intp)
            # first healthy corner (in the reference's face order) of each welded vertex
            fo = np.arange(mg) if rank is None else np.argsort(rank)
            order = (np.arange(3)[None, :] * mg + fo[:, None]).reshape(-1)  # reference order
            first[wflat[order][::-1]] = order[::-1]
            src = first[Wt_all[:, degenerate]]
            lab_all[:, degenerate] = np.where(src >= 0, labf[np.maximum(src, 0)], default)
        # the frame of one corner of each vertex, and the corners whose frame differs (the
        # vertex splits): with one group per vertex, straight from the groups
        if wid is None and extra is None and ncomp == np.count_nonzero(fan.size):
            vertex_labels = np.full(nv, -1, np.intp)
            if not all_good:
                vertex_labels[F[degenerate].reshape(-1)] = default
            vertex_labels[wflat[roots]] = np.arange(ncomp)
            odd = np.zeros(0, np.intp)
        else:
            vertex_labels = np.full(nv, -1, np.intp)
            vertex_labels[FT] = lab_all
            odd = np.flatnonzero(lab_all != vertex_labels[FT])  # k-major, sorted order
            fi = odd % m
            odd = (fi if perm is None else perm[fi]) * 3 + odd // m  # input corner ids
        if perm is not None:  # back to the input's face order
            lab_in = np.empty((3, m), np.intp)
            for k in range(3):
                lab_in[k][perm] = lab_all[k]
            lab_all = lab_in
        full = lab_all.T  # (M, 3) view

        flat_uv = face.flat_uv
        stats = dict(
            faces=int(m),
            degenerate_triangles=int(m - mg),
            degenerate_uv_triangles=int(np.count_nonzero(flat_uv)),
            mirrored_triangles=int(np.count_nonzero(~flat_uv & ~face.orient)),
            group_with_any_triangles=int(np.count_nonzero(gwa)),
            subgroup_corners=0 if extra is None else int(len(extra.corners)),
        )
        return CornerFrames(full, table_t, table_s, stats, vertex_labels, odd)


def _split_subgroups(
    groups: _Groups, face: _FaceTerms, nrm: np.ndarray, angle: np.ndarray
) -> _SubGroups | None:
    """Exact sub-groups for groups where two members' projected vOs or vOt may be opposite.

    ``nrm``: (3, 3, mg) the corner normals, ``angle``: (3, mg) the corner angles.
    With the 180-degree threshold a member leaves another's sub-group only when their projected
    derivatives point exactly opposite. If every healthy member's vOs lies strictly on the side
    of the group tangent m, and every vOt strictly on the side of sign * (n x m), no two can be
    opposite: only groups with a member failing either test are evaluated pairwise. Returns
    the corners that get their own frame, or None.
    """
    lab, gn, orient = groups.labels, groups.normals, groups.orient
    vos, vot, gwa = face.vos, face.vot, face.gwa
    mg = lab.shape[1]
    m = [x.astype(np.float32) for x in groups.tangents]
    b = [gn[1] * m[2] - gn[2] * m[1], gn[2] * m[0] - gn[0] * m[2], gn[0] * m[1] - gn[1] * m[0]]
    b = [(x * groups.signs).astype(np.float32) for x in b]
    dot_s = np.take(m[0], lab)
    dot_s *= vos[0]
    dot_t = np.take(b[0], lab)
    dot_t *= vot[0]
    tmp = np.empty_like(dot_s)
    for c in (1, 2):
        np.take(m[c], lab, out=tmp)
        tmp *= vos[c]
        dot_s += tmp
        np.take(b[c], lab, out=tmp)
        tmp *= vot[c]
        dot_t += tmp
    np.minimum(dot_s, dot_t, out=dot_s)
    suspect = dot_s < _SPLIT_TEST
    suspect[:, gwa] = False
    if not suspect.any():
        return None
    labf = lab.reshape(-1)
    flagged = np.zeros(len(m[0]), bool)
    flagged[labf[suspect.reshape(-1)]] = True
    corners = np.flatnonzero(flagged[labf])  # every corner (healthy or not) of those groups
    fc = corners % mg
    healthy = ~gwa[fc]
    count = np.bincount(labf[corners[healthy]], minlength=len(m[0]))
    keep = count[labf[corners]] >= 2  # a lone healthy member cannot split
    corners, fc = corners[keep], fc[keep]
    if len(corners) == 0:
        return None
    o = np.argsort(labf[corners], kind="stable")
    corners, fc = corners[o], fc[o]
    g = labf[corners]
    n = nrm.reshape(3, -1)[:, corners].T
    s_hat = _project_normalize(vos[:, fc].T, n)
    t_hat = _project_normalize(vot[:, fc].T, n)
    # all ordered pairs (i, j) inside each group, a block of members at a time
    start = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    size = np.diff(np.r_[start, len(g)])
    gsize = np.repeat(size, size)  # pairs of each member
    gstart = np.repeat(start, size)
    ends = np.cumsum(gsize)
    w_all = angle.reshape(-1)[corners]
    w_all[gwa[fc]] = 0.0  # group-with-any members contribute nothing
    acc = np.zeros((len(g), 3))
    lo = 0
    while lo < len(g):  # blocks of about _PAIR_BLOCK pairs (one block but for huge fans)
        hi = max(lo + 1, int(np.searchsorted(ends, ends[lo] - gsize[lo] + _PAIR_BLOCK, "right")))
        i = np.repeat(np.arange(lo, hi), gsize[lo:hi])
        j = np.repeat(gstart[lo:hi], gsize[lo:hi]) + _ranges(gsize[lo:hi])
        cos_s = np.sum(s_hat[i] * s_hat[j], axis=1, dtype=np.float32)
        cos_t = np.sum(t_hat[i] * t_hat[j], axis=1, dtype=np.float32)
        inside = gwa[fc[i]] | gwa[fc[j]] | (i == j) | ((cos_s > -1.0) & (cos_t > -1.0))
        w = np.where(inside, w_all[j], 0.0).astype(np.float64)
        for c in range(3):
            acc[lo:hi, c] = np.bincount(i - lo, w * s_hat[j, c], minlength=hi - lo)
        lo = hi
    length = np.sqrt(np.sum(acc * acc, axis=1))
    nz = length > 0
    acc[nz] /= length[nz, None]
    sign = np.where(orient[fc], np.float32(1.0), np.float32(-1.0))
    return _SubGroups(corners, acc.astype(np.float32), sign)


# --------------------------------------------------------------------------------------------
# building blocks


def _order_by_first_vertex(F: np.ndarray, nv: int) -> np.ndarray:
    """A permutation of the faces sorting them by first vertex (ties in any order)."""
    m = len(F)
    fbits = max(1, int(m - 1).bit_length())
    if fbits + max(1, int(nv).bit_length()) > 63:
        return np.argsort(F[:, 0])
    key = F[:, 0].astype(np.int64) << fbits
    key |= np.arange(m)
    key.sort()
    key &= (1 << fbits) - 1
    return key


def _coherent(F: np.ndarray) -> bool:
    """Whether consecutive faces mostly use nearby vertex indices (a cache-friendly order)."""
    if len(F) < 4096:
        return True
    sample = F[:: max(1, len(F) // 65536), 0]
    window = min(4096, max(64, int(sample.max()) // 64))
    return bool(np.count_nonzero(np.abs(np.diff(sample)) < window) * 2 > len(sample))


def _weld(VT: np.ndarray) -> np.ndarray | None:
    """Welded vertex id of each column of VT (8, N): the smallest index with bit-equal
    attributes; None when all columns differ (the id is the index).

    Not :func:`bumptool.preprocess.geometry.weld`, on purpose: the MikkTSpace reference welds
    vertices whose whole 8-float record (position, normal, UV) is ``memcmp``-equal and names a
    group by its smallest index, which the solver's tie-breaking depends on; a tolerance would
    merge vertices the reference keeps apart and change the tangents. ``geometry.weld(VT.T, 0)``
    gives the same groups (the caller turns -0.0 into 0.0) but numbered in sorted order and by an
    8-key lexsort, several times slower on this hot path than the hash below, which mostly proves
    that no two vertices are equal and returns without sorting.
    """
    n = VT.shape[1]
    if n == 0:
        return None
    bits = VT.view(np.uint32)
    keys = (0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9, 0xD6E8FEB86659FD93,
            0xFF51AFD7ED558CCD, 0xC4CEB9FE1A85EC53, 0x9FB21C651E98DF25, 0xB492B66FBE98F273)
    with np.errstate(over="ignore"):
        h = bits[0].astype(np.uint64) * np.uint64(keys[0])
        for c in range(1, 8):
            h ^= bits[c].astype(np.uint64) * np.uint64(keys[c])
        h ^= h >> np.uint64(31)
        h *= np.uint64(0x94D049BB133111EB)
        h ^= h >> np.uint64(29)
    hs = np.sort(h)
    if not np.any(hs[1:] == hs[:-1]):
        return None  # all distinct (the common case): no argsort needed
    order = np.argsort(h)
    hs = h[order]
    new = np.empty(n, bool)
    new[0] = True
    np.not_equal(hs[1:], hs[:-1], out=new[1:])
    starts = np.flatnonzero(new)
    rep_of_run = np.minimum.reduceat(order, starts)  # smallest index in each equal-hash run
    rep = rep_of_run[np.cumsum(new) - 1]
    if not np.array_equal(bits[:, order], bits[:, rep]):  # a hash collision: do it exactly
        rows = np.ascontiguousarray(bits.T).view(np.dtype((np.void, 32))).ravel()
        _, idx, inv = np.unique(rows, return_index=True, return_inverse=True)
        return idx[inv.ravel()]
    wid = np.empty(n, np.intp)
    wid[order] = rep
    return wid


def _face_derivatives(A: np.ndarray) -> _FaceTerms:
    """Face-level MikkTSpace quantities in float32, with the reference's operation order."""
    x0, x1, x2 = A[0]
    y0, y1, y2 = A[1]
    z0, z1, z2 = A[2]
    u0, u1, u2 = A[6]
    v0, v1, v2 = A[7]
    t21x, t21y = u1 - u0, v1 - v0
    t31x, t31y = u2 - u0, v2 - v0
    d1 = (x1 - x0, y1 - y0, z1 - z0)
    d2 = (x2 - x0, y2 - y0, z2 - z0)
    area = t21x * t31y - t21y * t31x
    os_ = [t31y * a - t21y * b for a, b in zip(d1, d2)]
    nt31x = -t31x
    ot_ = [nt31x * a + t21x * b for a, b in zip(d1, d2)]
    len_os = np.sqrt(os_[0] * os_[0] + os_[1] * os_[1] + os_[2] * os_[2])
    len_ot = np.sqrt(ot_[0] * ot_[0] + ot_[1] * ot_[1] + ot_[2] * ot_[2])
    orient = area > 0
    abs_area = np.abs(area)
    sgn = orient.astype(np.float32)
    sgn *= 2.0
    sgn -= 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        scale_s = sgn / len_os
        scale_t = sgn / len_ot
        # "group with any": zero UV area or zero derivative magnitude (the reference's NotZero)
        gwa = ~(
            (abs_area > _FLT_MIN) & (len_os / abs_area > _FLT_MIN) & (len_ot / abs_area > _FLT_MIN)
        )
    if gwa.any() or not (len_os.min() > _FLT_MIN and len_ot.min() > _FLT_MIN):
        no_area = ~(abs_area > _FLT_MIN)
        scale_s[no_area | ~(len_os > _FLT_MIN)] = 0.0  # the reference leaves vOs / vOt at zero
        scale_t[no_area | ~(len_ot > _FLT_MIN)] = 0.0
    vos = np.empty((3, len(area)), np.float32)
    vot = np.empty((3, len(area)), np.float32)
    for c in range(3):
        np.multiply(scale_s, os_[c], out=vos[c])
        np.multiply(scale_t, ot_[c], out=vot[c])
    # for the report: UV area zero up to the rounding of float32 coordinates,
    # |2 area| <= 4 * 2^-23 * max|uv| * (|t21| + |t31|). (MikkTSpace itself only treats an
    # exactly zero area as degenerate; faces flat up to rounding keep a noisy frame.)
    # (candidates first, with the largest coordinate of the mesh and L1 lengths: cheap bounds)
    tol = np.float32(4 * 2.0**-23)
    gmax = np.float32(max(np.abs(A[6:8]).max(), np.float32(_FLT_MIN)))
    l1 = np.abs(t21x) + np.abs(t21y) + np.abs(t31x) + np.abs(t31y)
    cand = np.flatnonzero(~(abs_area > (tol * gmax) * l1))
    flat_uv = np.zeros(len(area), bool)
    if len(cand):
        uv = A[6:8][:, :, cand]
        big = np.abs(uv).max(axis=(0, 1))
        a21x, a21y, a31x, a31y = t21x[cand], t21y[cand], t31x[cand], t31y[cand]
        size = np.sqrt(a21x * a21x + a21y * a21y) + np.sqrt(a31x * a31x + a31y * a31y)
        flat_uv[cand] = ~(abs_area[cand] > tol * big * size)
    return _FaceTerms(area, orient, gwa, vos, vot, flat_uv, d1, d2)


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


def _corner_angles(A: np.ndarray, face: _FaceTerms) -> np.ndarray:
    """(3, mg) float32 angle at each corner between its two edges projected on the normal plane.

    Closed form: with v1 = -e_prev, v2 = e_this (e_k runs from corner k to k+1) and a = n.v1,
    b = n.v2, cos = (v1.v2 - a b) / sqrt((|v1|^2 - a^2)(|v2|^2 - b^2)) for unit n.
    """
    d1, d2 = face.d1, face.d2  # p1 - p0 and p2 - p0
    e = [list(d1), [A[c, 2] - A[c, 1] for c in range(3)], [-x for x in d2]]
    ee = [e[k][0] * e[k][0] + e[k][1] * e[k][1] + e[k][2] * e[k][2] for k in range(3)]
    out = np.empty((3, A.shape[2]), np.float32)
    for k in range(3):
        prev, this = e[(k + 2) % 3], e[k]
        n0, n1, n2 = A[3, k], A[4, k], A[5, k]
        a = n0 * prev[0] + n1 * prev[1] + n2 * prev[2]  # n . e_prev = -n . v1
        b = n0 * this[0] + n1 * this[1] + n2 * this[2]
        dot = a * b - (prev[0] * this[0] + prev[1] * this[1] + prev[2] * this[2])
        den = (ee[(k + 2) % 3] - a * a) * (ee[k] - b * b)
        with np.errstate(divide="ignore", invalid="ignore"):
            cos = dot / np.sqrt(den)
        # near 0 or 180 degrees the closed form loses the reference's exact 0 / pi, and a
        # projected edge of (nearly) zero length gives NaN here: redo those corners with the
        # reference's own steps (NormalizeSafe leaves a zero edge at zero: cos = 0)
        flat = np.flatnonzero(~(np.abs(cos) < _FLAT_COS))
        if len(flat):
            n = np.stack([n0[flat], n1[flat], n2[flat]], axis=1)
            v1 = -np.stack([prev[c][flat] for c in range(3)], axis=1)
            v2 = np.stack([this[c][flat] for c in range(3)], axis=1)
            p1 = _project_normalize(v1, n)
            p2 = _project_normalize(v2, n)
            exact = p1[:, 0] * p2[:, 0] + p1[:, 1] * p2[:, 1] + p1[:, 2] * p2[:, 2]
            cos[flat] = np.clip(exact, -1.0, 1.0)
        with np.errstate(invalid="ignore"):
            np.arccos(cos, out=out[k])
    return out


def _pair_edges(Wt: np.ndarray, nv: int, rank: np.ndarray | None = None) -> _Pairs:
    """Pair triangle edges like the reference: returns the edge ids (ea, eb) of each pair.

    ``Wt`` is (3, mg): the welded vertex of corner k of face f. Edge ``k * mg + f`` runs from
    corner k of face f to its next corner. Edges pair when they join the same two welded
    vertices in opposite directions; on edges shared by more than two triangles, the i-th edge
    running high->low pairs with the i-th running low->high, in face order (what the
    reference's sort-and-claim loop produces).
    """
    mg = Wt.shape[1]
    ne = 3 * mg
    a = Wt.reshape(-1).astype(np.int64, copy=False)
    b = np.concatenate([a[mg:], a[:mg]])  # the next corner's vertex
    up = a < b
    key = np.minimum(a, b)
    key *= nv
    np.maximum(a, b, out=b)
    key += b
    key <<= 1
    key |= up  # undirected key, then the direction: high->low edges sort first
    del a, b, up
    ebits = max(1, int(ne - 1).bit_length())
    kbits = max(1, int(2 * nv * nv).bit_length())
    if kbits + ebits <= 63:
        key <<= ebits
        key |= np.arange(ne, dtype=np.int64)
        key.sort()
        order = key & ((1 << ebits) - 1)
        key >>= ebits
    else:
        order = np.argsort(key, kind="stable")
        key = key[order]
    opposite = key[1:] != key[:-1]
    key >>= 1
    same = key[1:] == key[:-1]  # position i and i+1 share an undirected edge
    empty = np.zeros(0, np.intp)
    if not same.any():
        return _Pairs(empty, empty)
    crowded = same[:-1] & same[1:]  # three or more edges on one pair of vertices
    if crowded.any():
        lone = np.zeros_like(same)
        lone[:-1] |= crowded
        lone[1:] |= crowded
        pair = same & opposite & ~lone
    else:
        lone = None
        pair = same & opposite
    # the common case: exactly two edges, one each way (their order does not matter)
    i = np.flatnonzero(pair)
    ea, eb = order[i], order[i + 1]
    if lone is not None:  # three or more edges on one pair of vertices: order matters here
        many = same & lone
        mark = np.zeros(ne, bool)
        mark[:-1] |= many
        mark[1:] |= many
        pos = np.flatnonzero(mark)
        e, k2 = order[pos], key[pos]
        s2 = _up_of(e, Wt)
        f = e % mg
        o = np.lexsort((e // mg, f if rank is None else rank[f], s2, k2))  # key, way, face, corner
        e, k2, s2 = e[o], k2[o], s2[o]
        starts = np.flatnonzero(np.r_[True, k2[1:] != k2[:-1]])
        sizes = np.diff(np.r_[starts, len(pos)])
        n_down = np.add.reduceat((~s2).astype(np.int64), starts)
        n_pair = np.minimum(n_down, sizes - n_down)
        has = n_pair > 0
        starts, n_down, n_pair = starts[has], n_down[has], n_pair[has]
        j = np.repeat(starts, n_pair) + _ranges(n_pair)
        ea = np.concatenate([ea, e[j]])
        eb = np.concatenate([eb, e[j + np.repeat(n_down, n_pair)]])
    return _Pairs(ea, eb)


def _up_of(e: np.ndarray, Wt: np.ndarray) -> np.ndarray:
    """Direction (low -> high welded vertex) of edges ``e``."""
    mg = Wt.shape[1]
    a = Wt.reshape(-1)[e]
    b = Wt.reshape(-1)[np.where(e >= 2 * mg, e - 2 * mg, e + mg)]
    return a < b


def _links(ea: np.ndarray, eb: np.ndarray, mg: int, keep: np.ndarray | None = None) -> np.ndarray:
    """(3 * mg,) intp: for corner c, the corner at the same vertex of the triangle across c's
    outgoing edge, through the paired edges (ea, eb) (where ``keep``); -1 elsewhere."""
    if keep is not None and not keep.all():
        ea, eb = ea[keep], eb[keep]
    nxt = np.concatenate([np.arange(mg, 3 * mg), np.arange(mg)])  # next corner of the face
    out = np.full(3 * mg, -1, np.intp)
    out[ea] = nxt[eb]
    out[eb] = nxt[ea]
    return out


def _ranges(counts: np.ndarray) -> np.ndarray:
    """concatenate([arange(k) for k in counts]) without a loop."""
    counts = np.asarray(counts, np.int64)
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, np.int64)
    nzc = counts[counts > 0]
    out = np.ones(total, np.int64)
    out[0] = 0
    out[np.cumsum(nzc)[:-1]] = 1 - nzc[:-1]
    return np.cumsum(out)


def _chains(out: np.ndarray, fan: _Fan) -> tuple[np.ndarray, np.ndarray]:
    """Components of the corner link graph: (labels in [0, G), roots (G,) corner ids).

    Every corner has at most one outgoing and one incoming link and links never leave a welded
    vertex, so components are paths and cycles no longer than the number of corners at that
    vertex (``fan``: corners per welded vertex, welded vertex per corner). Pointer doubling
    with a min over the visited window: a path end carries the key id, other corners n + id
    (so the one end of a path is below everything else on it); after ceil(log2(fan)) rounds
    each corner holds its path's end key or its cycle's smallest key, unique to the component.
    """
    n = len(out)
    counts, wflat = fan.size, fan.vertex
    kmax = int(counts.max()) if n else 0
    end = np.flatnonzero(out < 0)
    jump = out.copy()
    jump[end] = end
    key = np.arange(n, 2 * n)  # corner c has key n + c, a path end its own id (smaller)
    key[end] = end
    low = key
    span = 1
    active = None
    while span < kmax:
        if active is None and span >= 8:  # only the few big fans need more rounds
            active = np.flatnonzero(counts[wflat] > span)
        if active is None:
            low = np.minimum(low, low[jump])
            if 2 * span < kmax:
                jump = jump[jump]
        else:
            ja = jump[active]
            low[active] = np.minimum(low[active], low[ja])
            jump[active] = jump[ja]
            active = active[counts[wflat[active]] > 2 * span]
        span *= 2
    roots = np.flatnonzero(low == key)
    rank = np.empty(2 * n, np.intp)
    rank[key[roots]] = np.arange(len(roots))
    return rank[low], roots


def _groups(
    topo: _Topology, orient: np.ndarray, active: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Groups: corners at one vertex joined by links between triangles of equal orientation.

    ``orient``: (mg,) bool face orientation; ``active``: (mg,) bool faces that take part (None:
    all). Returns (labels (3, mg) intp in [0, G), roots (G,) the corner each group is named
    after).
    """
    ea, eb = topo.pairs
    mg = topo.mg
    c_or = np.tile(orient, 3)
    keep = c_or[ea] == c_or[eb]
    if active is not None:
        c_act = np.tile(active, 3)
        keep &= c_act[ea] & c_act[eb]
    label, roots = _chains(_links(ea, eb, mg, keep), topo.fan)
    return label.reshape(3, mg), roots


def _resolve_group_with_any(
    topo: _Topology, gwa: np.ndarray, orient: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Orientation each group-with-any triangle inherits, and which of them any group reaches.

    ``gwa``, ``orient``: (mg,) bool. Returns the new (mg,) bool orientations and ``active``,
    (mg,) bool: the faces some group reaches (all but the gwa faces no group reaches).

    In the reference the first group (in creation order: by the group's first healthy corner)
    that reaches such a triangle gives it its orientation. A triangle only groups of one
    orientation can reach takes it directly; for the rest (reachable by both kinds) the
    first-created adjacent group decides, iterated to a fixed point.
    """
    mg, fan, rank = topo.mg, topo.fan, topo.rank
    orient = orient.copy()
    out = _links(*topo.pairs, mg)
    nc = len(out)
    cface = np.tile(np.arange(mg), 3)
    healthy = ~gwa[cface]
    c_or = np.tile(orient, 3)
    has = out >= 0
    tgt = np.where(has, out, 0)
    # potential reach: group-with-any triangles are joined to everything
    wild = has & (~healthy | ~healthy[tgt] | (c_or[tgt] == c_or))
    label, _ = _chains(np.where(wild, out, -1), fan)
    has_pos = np.zeros(nc, bool)
    has_neg = np.zeros(nc, bool)
    has_pos[label[healthy & c_or]] = True
    has_neg[label[healthy & ~c_or]] = True
    lab3 = label.reshape(3, mg)
    pos = has_pos[lab3].any(axis=0) & gwa
    neg = has_neg[lab3].any(axis=0) & gwa
    orient[pos & ~neg] = True
    orient[neg & ~pos] = False
    active = ~gwa | pos | neg
    amb = pos & neg
    if not amb.any():
        return orient, active
    # ambiguous triangles: take the orientation of the adjacent group created first
    src = np.flatnonzero(has)
    both = np.concatenate([src, out[src]])
    other = np.concatenate([out[src], src])
    sel = amb[cface[both]] & active[cface[other]]
    cand_face, cand_corner = cface[both[sel]], other[sel]
    # creation order of a group: its first healthy corner in the reference's (face, corner) order
    cf = np.arange(nc) % mg
    order = (cf if rank is None else rank[cf]) * 3 + np.arange(nc) // mg
    never = np.iinfo(np.int64).max
    for _ in range(_MAX_RESOLVE_PASSES):
        lab, roots = _groups(topo, orient, active)
        labf = lab.reshape(-1)
        key = np.full(len(roots), never, np.int64)
        np.minimum.at(key, labf[healthy], order[healthy])
        ck = key[labf[cand_corner]]
        valid = ck < never
        if not valid.any():
            break
        cf, ck, co = cand_face[valid], ck[valid], orient[cface[cand_corner[valid]]]
        o = np.lexsort((ck, cf))
        cf, co = cf[o], co[o]
        first = np.r_[True, cf[1:] != cf[:-1]]
        new = orient.copy()
        new[cf[first]] = co[first]
        if np.array_equal(new, orient):
            break
        orient = new
    return orient, active


def _all_default(m: int, degenerate: int) -> CornerFrames:
    stats = dict(
        faces=m, degenerate_triangles=degenerate, degenerate_uv_triangles=0,
        mirrored_triangles=0, group_with_any_triangles=0, subgroup_corners=0,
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
    """A unit vector perpendicular to each row of ``n`` (rows of (K, 3)); +x where n is not
    usable (zero or not finite)."""
    n = np.nan_to_num(n.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    axis = np.zeros_like(n)
    axis[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    t = np.cross(n, axis)
    ln = np.linalg.norm(t, axis=1, keepdims=True)
    t = np.where(ln > 0, t / np.where(ln > 0, ln, 1), np.array([1.0, 0.0, 0.0]))
    return t.astype(np.float32)
