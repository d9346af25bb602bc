"""MikkTSpace tangents (bumptool.preprocess.tangents) against the reference implementation.

The reference is the npm package ``mikktspace`` (a WASM build of the reference algorithm), run
through ``tests/mikktspace_ref.js`` on the unindexed triangle list. Agreement required by issue 2:
within 0.1 degrees on >= 99.9 % of corners and 100 % sign agreement.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from bumptool.preprocess import tangents
from bumptool.preprocess.mesh import MeshData

ROOT = Path(__file__).resolve().parents[1]
REF_SCRIPT = ROOT / "tests" / "mikktspace_ref.js"
NODE_PACKAGE = ROOT / "node_modules" / "mikktspace" / "package.json"


# ---------------------------------------------------------------------------------------------
# the reference


def reference_tangents(P, N, UV, F, tmp_path: Path) -> np.ndarray:
    """(3M, 4) float32 tangents from the WASM MikkTSpace reference for the unindexed triangles."""
    node = shutil.which("node") or ("/usr/bin/node" if Path("/usr/bin/node").exists() else None)
    if node is None:
        pytest.fail("node is not installed: the MikkTSpace reference runs under Node.js")
    if not NODE_PACKAGE.exists():
        pytest.fail(
            f"the npm package 'mikktspace' is missing ({NODE_PACKAGE.parent}); run `make setup`"
        )
    F = np.asarray(F, np.intp)
    corners = F.reshape(-1)
    src = tmp_path / "mikk_in.bin"
    dst = tmp_path / "mikk_out.bin"
    with open(src, "wb") as fh:
        fh.write(np.uint32(len(corners)).tobytes())
        fh.write(np.ascontiguousarray(P[corners], np.float32).tobytes())
        fh.write(np.ascontiguousarray(N[corners], np.float32).tobytes())
        fh.write(np.ascontiguousarray(UV[corners], np.float32).tobytes())
    cmd = [node, str(REF_SCRIPT), str(src), str(dst)]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        pytest.fail(f"MikkTSpace reference failed (exit {run.returncode}): {run.stderr.strip()}")
    out = np.fromfile(dst, np.float32).reshape(-1, 4)
    assert out.shape == (len(corners), 4)
    return out


def agreement(mine: np.ndarray, ref: np.ndarray) -> tuple[float, float, float]:
    """(fraction of corners within 0.1 degrees, fraction with equal sign, max angle in degrees)."""
    a = mine.reshape(-1, 4)[:, :3].astype(np.float64)
    b = ref.reshape(-1, 4)[:, :3].astype(np.float64)
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    cos = np.sum(a * b, axis=1) / np.maximum(na * nb, 1e-300)
    ang = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    ang[(na < 1e-6) & (nb < 1e-6)] = 0.0  # both zero (the reference's zero tangent)
    ang[(na < 1e-6) != (nb < 1e-6)] = 180.0  # one zero, one not: a disagreement
    same_sign = mine.reshape(-1, 4)[:, 3] == ref.reshape(-1, 4)[:, 3]
    return float(np.mean(ang <= 0.1)), float(np.mean(same_sign)), float(ang.max())


def uv_orientation_counts(P, UV, F) -> tuple[int, int]:
    """(mirrored, degenerate-UV) face counts computed independently, in float64, among faces
    with three distinct positions: UV area zero up to float32 rounding of the coordinates
    (|2A| <= 4 * 2^-23 * max|uv| * (|t21| + |t31|)), else mirrored when the signed area is < 0."""
    P, UV, F = np.asarray(P, np.float32), np.asarray(UV, np.float32), np.asarray(F, np.intp)
    p = P[F].astype(np.float64)
    same = [np.all(p[:, i] == p[:, j], 1) for i, j in ((0, 1), (0, 2), (1, 2))]
    ok = ~(same[0] | same[1] | same[2])
    t = UV[F].astype(np.float64)
    a, b = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    area = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    size = np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1)
    tol = 4 * 2.0**-23 * np.abs(t).max(axis=(1, 2)) * size
    flat = np.abs(area) <= tol
    return int(np.count_nonzero(ok & ~flat & (area < 0))), int(np.count_nonzero(ok & flat))


def check_against_reference(name, P, N, UV, F, tmp_path, *, exact=True):
    P, N, UV = (np.asarray(x, np.float32) for x in (P, N, UV))
    mine = tangents.corner_tangents(P, N, UV, F)
    assert mine.shape == (len(F), 3, 4) and mine.dtype == np.float32
    ref = reference_tangents(P, N, UV, F, tmp_path)
    within, sign, worst = agreement(mine, ref)
    print(
        f"\n[mikktspace] {name}: {3 * len(F)} corners, {100 * within:.3f} % within 0.1 deg, "
        f"{100 * sign:.3f} % same sign, worst {worst:.2e} deg"
    )
    assert sign == 1.0, f"{name}: sign disagreement on {100 * (1 - sign):.3f} % of corners"
    assert within >= 0.999, f"{name}: only {100 * within:.3f} % of corners within 0.1 deg"
    if exact:  # these meshes carry no trap for the reference's quirks: expect every corner
        assert within == 1.0, f"{name}: {100 * (1 - within):.3f} % of corners off"
    return mine, ref


# ---------------------------------------------------------------------------------------------
# meshes (all generated here)


def grid_surface(nu, nv, fn):
    """Quads of a (nu x nv) grid with duplicated seam rows, two triangles each."""
    u = np.linspace(0.0, 1.0, nu + 1)
    v = np.linspace(0.0, 1.0, nv + 1)
    U, V = np.meshgrid(u, v, indexing="ij")
    P, N = fn(U, V)
    UV = np.stack([U, V], -1).reshape(-1, 2)
    idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)
    return P.reshape(-1, 3), N.reshape(-1, 3), UV, F


def uv_sphere(nu=32, nv=16):
    def fn(U, V):
        th, ph = 2 * np.pi * U, np.pi * V
        P = np.stack([np.sin(ph) * np.cos(th), np.sin(ph) * np.sin(th), -np.cos(ph)], -1)
        P[np.abs(P) < 1e-12] = 0.0  # both poles exactly one point
        return P, P
    return grid_surface(nu, nv, fn)  # seam at u = 0/1; degenerate triangles at the poles


def cylinder(nu=32, nv=8):
    def fn(U, V):
        th = 2 * np.pi * U
        P = np.stack([np.cos(th), np.sin(th), 2.0 * V], -1)
        N = np.stack([np.cos(th), np.sin(th), 0.0 * V], -1)
        return P, N
    return grid_surface(nu, nv, fn)


def torus(nu=48, nv=24):
    def fn(U, V):
        a, b = 2 * np.pi * U, 2 * np.pi * V
        ring = 1.0 + 0.35 * np.cos(b)
        P = np.stack([ring * np.cos(a), ring * np.sin(a), 0.35 * np.sin(b)], -1)
        N = np.stack([np.cos(b) * np.cos(a), np.cos(b) * np.sin(a), np.sin(b)], -1)
        return P, N
    return grid_surface(nu, nv, fn)


def icosphere(subdivisions=3):
    import trimesh

    s = trimesh.creation.icosphere(subdivisions)
    return s.vertices.copy(), s.vertex_normals.copy(), s.faces.copy()


def double_wrapped_fan(n):
    """A UV map wrapping twice round a vertex, with exact point symmetry: opposite faces have
    exactly opposite tangents."""
    ang = np.arange(n) * 2 * np.pi / n
    ring = np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1).astype(np.float32)
    ring[n // 2:] = -ring[: n // 2]
    ruv = np.stack([0.5 + 0.4 * np.cos(2 * ang), 0.5 + 0.4 * np.sin(2 * ang)], 1).astype(np.float32)
    ruv[n // 2:] = ruv[: n // 2]
    P = np.concatenate([[[0, 0, 0]], ring]).astype(np.float32)
    UV = np.concatenate([[[0.5, 0.5]], ruv])
    N = np.tile(np.float32([0, 0, 1]), (len(P), 1))
    F = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)])
    return P, N, UV, F


def with_duplicated_faces(P, N, UV, F, select):
    """Give the selected faces their own vertex copies (so their UVs can change alone)."""
    F = F.copy()
    idx = F[select].reshape(-1)
    new = np.arange(len(P), len(P) + len(idx))
    F[select] = new.reshape(-1, 3)
    return tuple(np.concatenate([x, x[idx]]) for x in (P, N, UV)) + (F,)


# ---------------------------------------------------------------------------------------------
# agreement with the reference


def test_uv_sphere_with_seam_and_pole_degenerates(tmp_path):
    P, N, UV, F = uv_sphere()
    check_against_reference("uv-sphere (seam, degenerate pole triangles)", P, N, UV, F, tmp_path)
    frames = tangents.corner_frames(P, N, UV, F)
    assert frames.stats["degenerate_triangles"] == 2 * 32  # one collapsed triangle per pole quad


def test_cylinder_with_seam(tmp_path):
    check_against_reference("cylinder (seam)", *cylinder(), tmp_path)


def test_mirrored_half_sphere(tmp_path):
    """x < 0 half uses u -> 1 - u: an orientation-reversing island with w = -1."""
    P, N, UV, F = uv_sphere(48, 24)
    UV = UV.copy()
    left = P[:, 0] < 0
    UV[left, 0] = 1.0 - UV[left, 0]
    mine, ref = check_against_reference("uv-sphere, mirrored half", P, N, UV, F, tmp_path)
    assert (ref[:, 3] == -1).sum() > 0.3 * ref.shape[0]  # a real mirrored island
    assert (mine.reshape(-1, 4)[:, 3] == -1).sum() == (ref[:, 3] == -1).sum()


def test_mirror_line_shared_vertices(tmp_path):
    """Planar |x| projection: vertices on x = 0 are shared by both orientations."""
    P, N, F = icosphere(3)
    UV = np.stack([np.abs(P[:, 0]), P[:, 1]], 1) * 0.5 + 0.5
    mine, ref = check_against_reference("icosphere, mirror line shared", P, N, UV, F, tmp_path)
    stats = tangents.corner_frames(P, N, UV, F).stats
    mirrored, flat = uv_orientation_counts(P, UV, F)
    assert stats["mirrored_triangles"] == mirrored > 100
    assert stats["degenerate_uv_triangles"] == flat


@pytest.mark.parametrize("mode", ["equal", "collinear"])
def test_degenerate_uv_triangles(tmp_path, mode):
    """Some faces with all three UVs equal, or on one line (zero UV area)."""
    rng = np.random.default_rng(3)
    P, N, UV, F = torus()
    select = rng.random(len(F)) < 0.05
    P, N, UV, F = with_duplicated_faces(P, N, UV, F, select)
    k = F[select]
    if mode == "equal":
        UV[k[:, 1]] = UV[k[:, 0]]
        UV[k[:, 2]] = UV[k[:, 0]]
    else:
        UV[k[:, 2]] = UV[k[:, 0]] + (UV[k[:, 1]] - UV[k[:, 0]]) * 0.5  # exact midpoint
    check_against_reference(f"torus, degenerate UVs ({mode})", P, N, UV, F, tmp_path)
    stats = tangents.corner_frames(P, N, UV, F).stats
    assert stats["degenerate_uv_triangles"] == np.count_nonzero(select)
    mirrored, flat = uv_orientation_counts(P, UV, F)
    assert (stats["degenerate_uv_triangles"], stats["mirrored_triangles"]) == (flat, mirrored)


def test_collapsed_uv_edges_across_a_mirror(tmp_path):
    """Zero-area UV triangles sharing vertices with both orientations (the order-dependent case)."""
    rng = np.random.default_rng(4)
    P, N, F = icosphere(3)
    UV = np.stack([np.abs(P[:, 0]), P[:, 1]], 1) * 0.5 + 0.5
    e = F[rng.random(len(F)) < 0.08][:, :2]
    UV[e[:, 1]] = UV[e[:, 0]]
    check_against_reference("icosphere, mirror, collapsed UV edges", P, N, UV, F, tmp_path)


def test_zero_uv_region(tmp_path):
    """A whole region mapped to one UV point: its inner corners get the default frame."""
    P, N, UV, F = torus()
    UV = UV.copy()
    UV[P[:, 2] > 0.15] = 0.0
    mine, ref = check_against_reference("torus, zero-UV region", P, N, UV, F, tmp_path)
    default = np.all(ref.reshape(-1, 4) == [1, 0, 0, -1], axis=1)
    assert default.sum() > 100  # the reference's default frame, reproduced


def test_xatlas_unwrapped_mesh(tmp_path):
    import trimesh
    import xatlas

    s = trimesh.creation.icosphere(3)
    s.vertices += 0.05 * np.sin(5 * s.vertices)
    vmap, faces, uvs = xatlas.parametrize(s.vertices, s.faces)
    normals = trimesh.Trimesh(s.vertices, s.faces, process=False).vertex_normals[vmap]
    name = "displaced icosphere, xatlas unwrap"
    check_against_reference(name, s.vertices[vmap], normals, uvs, faces, tmp_path)


def test_random_uvs_on_icosphere(tmp_path):
    """Random UVs: orientation flips and odd groups everywhere."""
    rng = np.random.default_rng(5)
    P, N, F = icosphere(2)
    UV = rng.random((len(P), 2))
    check_against_reference("icosphere, random UVs", P, N, UV, F, tmp_path)


def test_non_manifold_and_flipped_faces(tmp_path):
    """Fins (edges with three or four faces), duplicated faces and inconsistently wound faces."""
    rng = np.random.default_rng(6)
    P, N, UV, F = cylinder()
    e = F[rng.choice(len(F), 20, replace=False)][:, :2]
    tip = len(P) + np.arange(len(e))
    P = np.concatenate([P, (P[e[:, 0]] + P[e[:, 1]]) * 0.5 + [0.0, 0.0, 0.3]])
    N = np.concatenate([N, N[e[:, 0]]])
    UV = np.concatenate([UV, (UV[e[:, 0]] + UV[e[:, 1]]) * 0.5 + 0.01])
    fins = np.stack([e[:, 0], e[:, 1], tip], 1)
    back = np.stack([e[:, 1], e[:, 0], tip], 1)[:7]
    F = np.concatenate([F, fins, back, F[:10]])
    flip = rng.random(len(F)) < 0.05
    F[flip] = F[flip][:, ::-1]
    check_against_reference("cylinder with fins, duplicates, flipped faces", P, N, UV, F, tmp_path)


def test_exactly_opposite_derivatives_split_a_group(tmp_path):
    """A UV map that wraps twice around a vertex: opposite faces have opposite tangents, so the
    reference splits the vertex's group into sub-groups (each corner leaves its opposite out)."""
    n = 8
    P, N, UV, F = double_wrapped_fan(n)
    mine, ref = check_against_reference("double-wrapped fan", P, N, UV, F, tmp_path)
    centre = mine[:, 0, :3]
    assert len(np.unique(np.round(centre, 4), axis=0)) == n  # every centre corner differs
    assert tangents.corner_frames(P, N, UV, F).stats["subgroup_corners"] == n


def test_bowtie_vertex_two_fans(tmp_path):
    """Two closed fans sharing one vertex (same position, normal and UV): two groups."""
    n = 8
    P, UV, F = [[0, 0, 0]], [[0.5, 0.5]], []
    for s, z in ((1, 1), (-1, -1)):
        base = len(P)
        for i in range(n):
            a = 2 * np.pi * i / n
            P.append([np.cos(a), np.sin(a), 0.3 * z])
            UV.append([0.5 + 0.4 * np.cos(a) * s, 0.5 + 0.4 * np.sin(a) + 0.1 * z])
        F += [[0, base + i, base + (i + 1) % n] for i in range(n)]
    P, UV, F = np.array(P), np.array(UV), np.array(F)
    N = np.tile([0.0, 0.0, 1.0], (len(P), 1))
    mine, _ = check_against_reference("bowtie vertex", P, N, UV, F, tmp_path)
    assert not np.allclose(mine[:n, 0], mine[n:, 0])  # the two fans got different frames


# ---------------------------------------------------------------------------------------------
# generate_tangents: the split mesh


def test_generate_tangents_splits_and_matches_reference(tmp_path):
    P, N, UV, F = uv_sphere(48, 24)
    UV = UV.copy()
    UV[P[:, 0] < 0, 0] = 1.0 - UV[P[:, 0] < 0, 0]
    UV[F[5]] = UV[F[5][0]]  # and a degenerate UV triangle
    mesh = MeshData(positions=P, faces=F, normals=N, uvs=UV, name="ball", extras={"k": 1})
    out, stats = tangents.generate_tangents(mesh)
    ref = reference_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces, tmp_path)
    # every corner of the split mesh carries the reference's frame
    per_corner = out.tangents[out.faces.astype(np.intp)]
    within, sign, worst = agreement(per_corner, ref)
    print(f"\n[mikktspace] generate_tangents split mesh: {100 * within:.3f} % within 0.1 deg, "
          f"{100 * sign:.3f} % same sign, worst {worst:.2e} deg; stats {stats}")
    assert sign == 1.0 and within == 1.0
    # attributes follow their source vertex; faces still describe the same triangles
    assert np.array_equal(out.positions[out.faces], mesh.positions[mesh.faces])
    assert np.array_equal(out.uvs[out.faces], mesh.uvs[mesh.faces])
    assert np.array_equal(out.normals[out.faces], mesh.normals[mesh.faces])
    assert out.tangents.shape == (out.vertex_count, 4) and out.tangents.dtype == np.float32
    assert np.allclose(np.linalg.norm(out.tangents[:, :3], axis=1), 1.0, atol=1e-5)
    assert set(np.unique(out.tangents[:, 3])) <= {-1.0, 1.0}
    assert out.name == "ball" and out.extras == {"k": 1}
    # the split: only vertices whose corners disagree were copied
    frames = tangents.corner_frames(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    ct = frames.corner_tangents().reshape(-1, 4)
    vert = mesh.faces.reshape(-1).astype(np.intp)
    distinct = np.unique(np.column_stack([vert, np.round(ct, 3)]), axis=0)
    assert stats["vertices_out"] == out.vertex_count == len(distinct)
    assert stats["vertices_in"] == mesh.vertex_count < stats["vertices_out"]
    mirrored, flat = uv_orientation_counts(mesh.positions, mesh.uvs, mesh.faces)
    assert stats["mirrored_triangles"] == mirrored > 0.3 * mesh.face_count
    assert stats["degenerate_uv_triangles"] == flat >= 1
    assert stats["faces"] == mesh.face_count


def test_generate_tangents_welds_equal_frames_only():
    """A flat quad strip: every vertex has one frame, so nothing is split."""
    def plane(U, V):
        return np.stack([U, V, 0 * U], -1), np.stack([0 * U, 0 * U, 1 + 0 * U], -1)

    P, N, UV, F = grid_surface(6, 3, plane)
    mesh = MeshData(positions=P, faces=F, normals=N, uvs=UV)
    out, stats = tangents.generate_tangents(mesh)
    assert out.vertex_count == mesh.vertex_count
    assert np.array_equal(out.faces, mesh.faces)
    assert np.allclose(out.tangents, [1, 0, 0, 1], atol=1e-6)
    assert stats["mirrored_triangles"] == 0 and stats["degenerate_uv_triangles"] == 0


def test_generate_tangents_keeps_unused_vertices():
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]], np.float32)
    mesh = MeshData(positions=P, faces=[[0, 1, 2]], normals=np.tile([0, 0, 1], (4, 1)),
                    uvs=[[0, 0], [1, 0], [0, 1], [0.5, 0.5]])
    out, stats = tangents.generate_tangents(mesh)
    assert out.vertex_count == 4 and np.array_equal(out.positions[3], [5, 5, 5])
    assert np.allclose(out.tangents[:3], [1, 0, 0, 1], atol=1e-6)


def test_generate_tangents_needs_normals_and_uvs():
    P = np.eye(3, dtype=np.float32)
    with pytest.raises(ValueError, match="normals"):
        tangents.generate_tangents(MeshData(positions=P, faces=[[0, 1, 2]], uvs=P[:, :2]))
    with pytest.raises(ValueError, match="UV"):
        tangents.generate_tangents(MeshData(positions=P, faces=[[0, 1, 2]], normals=P))


def test_zero_tangents_replaced_in_mesh_output(tmp_path):
    """A lone triangle seen edge-on from its normal: the reference's tangent is zero; the mesh
    output gets a unit vector perpendicular to the normal instead."""
    P = np.array([[0, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    N = np.tile(np.float32([0, 0.6, 0.8]), (3, 1))
    UV = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    F = np.array([[0, 1, 2]])
    mine, ref = check_against_reference("edge-on triangle", P, N, UV, F, tmp_path)
    zero = ~np.any(ref[:, :3] != 0, axis=1)
    assert zero.any()
    out, stats = tangents.generate_tangents(MeshData(positions=P, faces=F, normals=N, uvs=UV))
    t = out.tangents[:, :3]
    assert stats["zero_tangents"] == np.count_nonzero(zero)
    assert np.allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-6)
    assert np.allclose(np.sum(t * out.normals, axis=1), 0.0, atol=1e-6)


def test_corner_tangents_input_checks():
    P = np.eye(3, dtype=np.float32)
    with pytest.raises(ValueError, match="out of range"):
        tangents.corner_tangents(P, P, P[:, :2], [[0, 1, 3]])
    with pytest.raises(ValueError, match="one row per vertex"):
        tangents.corner_tangents(P, P[:2], P[:, :2], [[0, 1, 2]])
    assert tangents.corner_tangents(P, P, P[:, :2], np.zeros((0, 3), int)).shape == (0, 3, 4)


def test_pairing_matches_greedy_claim_on_shared_edges():
    """Edges shared by many triangles pair like the reference's sort-and-claim loop."""
    rng = np.random.default_rng(8)
    for _ in range(50):
        k = int(rng.integers(2, 9))
        up = rng.random(k) < 0.5
        W = np.array([[0, 1, 2 + i] if u else [1, 0, 2 + i] for i, u in enumerate(up)])
        mg = len(W)
        out = tangents._links(*tangents._pair_edges(W.T.copy(), nv=2 + k), mg)
        # greedy claim, in face order: each unpaired edge takes the first later unpaired
        # edge running the other way
        partner = [-1] * k
        for i in range(k):
            if partner[i] < 0:
                for j in range(i + 1, k):
                    if partner[j] < 0 and up[j] != up[i]:
                        partner[i], partner[j] = j, i
                        break
        for f in range(k):
            got = out[f]  # edge slot 0 of face f runs between welded 0 and 1
            want = partner[f]
            assert (got < 0) == (want < 0)
            if want >= 0:
                assert got % mg == want


def messy_mesh(seed=9):
    """A torus with most of the traps at once: seams, a mirrored half sharing vertices with the
    other, zero-area UV triangles touching both orientations, position-degenerate triangles,
    fins and duplicated faces; large enough (> 4096 faces) for the internal reordering."""
    rng = np.random.default_rng(seed)
    P, N, UV, F = torus(96, 48)
    UV = UV.copy()
    UV[:, 0] = np.abs(UV[:, 0] - 0.5)  # mirror around u = 0.5; the line is shared
    e = F[rng.random(len(F)) < 0.03][:, :2]
    UV[e[:, 1]] = UV[e[:, 0]]  # collapsed UV edges: group-with-any triangles
    F = F.copy()
    d = rng.choice(len(F), 40, replace=False)
    F[d, 2] = F[d, 1]  # position-degenerate triangles
    fin = F[rng.choice(len(F), 30, replace=False)]
    F = np.concatenate([F, fin[:, [1, 0, 2]], fin[:10]])
    return P, N, UV, F


def test_messy_mesh_in_shuffled_order(tmp_path):
    rng = np.random.default_rng(10)
    P, N, UV, F = messy_mesh()
    F = F[rng.permutation(len(F))]
    assert not tangents._coherent(F)  # exercises the internal reordering
    mine, ref = check_against_reference(
        "messy torus, shuffled faces", P, N, UV, F, tmp_path, exact=False
    )
    # and the split mesh carries those frames on every corner
    mesh = MeshData(positions=P, faces=F, normals=N, uvs=UV)
    out, stats = tangents.generate_tangents(mesh)
    assert np.array_equal(out.positions[out.faces], mesh.positions[mesh.faces])
    assert np.array_equal(out.uvs[out.faces], mesh.uvs[mesh.faces])
    per_corner = out.tangents[out.faces.astype(np.intp)]
    usable = np.any(mine[..., :3] != 0, axis=-1)  # zero tangents are replaced in the mesh
    assert np.abs(per_corner - mine)[usable].max() <= 1e-4
    assert np.array_equal(per_corner[..., 3], mine[..., 3])
    assert stats["vertices_out"] > mesh.vertex_count


def test_internal_reordering_changes_nothing(monkeypatch):
    """Results with the cache-friendly reordering equal those without it, corner for corner."""
    rng = np.random.default_rng(11)
    P, N, UV, F = messy_mesh()
    F = F[rng.permutation(len(F))]
    with_sort = tangents.corner_tangents(P, N, UV, F)
    monkeypatch.setattr(tangents, "_coherent", lambda F: True)
    without = tangents.corner_tangents(P, N, UV, F)
    assert np.array_equal(with_sort, without)


def test_subgroup_pairs_in_blocks_match(tmp_path, monkeypatch):
    """Big fans (more than 8 corners at a vertex) and sub-groups evaluated in small blocks."""
    P, N, UV, F = double_wrapped_fan(40)
    whole, _ = check_against_reference("double-wrapped fan of 40", P, N, UV, F, tmp_path)
    monkeypatch.setattr(tangents, "_PAIR_BLOCK", 7)
    assert np.array_equal(tangents.corner_tangents(P, N, UV, F), whole)


def test_big_open_and_closed_fans(tmp_path):
    """A disc of 64 triangles round one vertex (closed fan) next to an open fan of 50."""
    parts, base = [], 0
    for n, closed, dz in ((64, True, 0.0), (50, False, 2.0)):
        ang = np.arange(n + (0 if closed else 1)) * 2 * np.pi / (n + (0 if closed else 3))
        ring = np.stack([np.cos(ang), np.sin(ang), 0.2 * np.sin(3 * ang) + dz], 1)
        P = np.concatenate([[[0, 0, dz]], ring])
        UV = np.concatenate([[[0.5, 0.5]], 0.5 + 0.45 * ring[:, :2]])
        m = len(ring)
        F = [[0, 1 + i, 1 + (i + 1) % m] for i in range(n)]
        parts.append((P, UV, np.array(F) + base))
        base += len(P)
    P = np.concatenate([p for p, _, _ in parts])
    UV = np.concatenate([u for _, u, _ in parts])
    F = np.concatenate([f for _, _, f in parts])
    N = np.tile([0.0, 0.0, 1.0], (len(P), 1))
    check_against_reference("closed fan of 64, open fan of 50", P, N, UV, F, tmp_path)


def test_weld_merges_bit_equal_vertices_only():
    VT = np.zeros((8, 5), np.float32)
    VT[0] = [1.0, 2.0, 1.0, 2.0, 1.0]
    VT[6] = [0.5, 0.5, 0.5, 0.5, 0.25]
    VT[3, 2] = -0.0  # -0.0 equals 0.0 for the reference; canonicalised before hashing
    VT += np.float32(0.0)
    wid = tangents._weld(VT)
    assert wid.tolist() == [0, 1, 0, 1, 4]
    assert tangents._weld(np.arange(16, dtype=np.float32).reshape(8, 2)) is None


def test_bitangent_convention_follows_plus_v():
    """w and MeshData's ``bitangent = w * cross(n, t)`` point along +v (v up) on every healthy
    corner of a mirrored, unwrapped mesh -- checked from the UV Jacobian, not the reference."""
    P, N, F = icosphere(3)
    UV = np.stack([np.abs(P[:, 0]) + 0.3 * P[:, 2], P[:, 1]], 1) * 0.5 + 0.5
    mesh = MeshData(positions=P, faces=F, normals=N, uvs=UV)
    out, stats = tangents.generate_tangents(mesh)
    assert stats["mirrored_triangles"] > 0
    p = P[F].astype(np.float64)
    t = UV[F].astype(np.float64)
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    s1, s2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    det = s1[:, 0] * s2[:, 1] - s2[:, 0] * s1[:, 1]
    # faces away from the mirror line (where folded faces average both sides)
    side = np.all(p[:, :, 0] > 0.05, axis=1) | np.all(p[:, :, 0] < -0.05, axis=1)
    assert side.mean() > 0.8
    det, d1, d2, s1, s2 = det[side], d1[side], d2[side], s1[side], s2[side]
    dp_du = (d1 * s2[:, 1:2] - d2 * s1[:, 1:2]) / det[:, None]
    dp_dv = (d2 * s1[:, 0:1] - d1 * s2[:, 0:1]) / det[:, None]
    bit = out.bitangents()[out.faces[side]]  # (M', 3, 3)
    tan = out.tangents[out.faces[side]][..., :3]
    along_v = np.einsum("mkc,mc->mk", bit, dp_dv)
    along_u = np.einsum("mkc,mc->mk", tan, dp_du)
    assert np.all(along_v > 0) and np.all(along_u > 0)


def test_reference_runner_fails_loudly_without_the_package(tmp_path):
    """Outside the repository the npm package cannot be found: a clear message, not a skip."""
    node = shutil.which("node") or "/usr/bin/node"
    script = tmp_path / "mikktspace_ref.js"
    script.write_text(REF_SCRIPT.read_text())
    run = subprocess.run([node, str(script), "in", "out"], capture_output=True, text=True)
    assert run.returncode == 3
    assert "cannot load the npm package 'mikktspace' (run `make setup`)" in run.stderr
