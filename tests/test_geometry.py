"""bumptool.preprocess.geometry: one weld, one face normal, one vertex normal for every caller."""

from __future__ import annotations

import numpy as np
import pytest

from bumptool.preprocess import geometry
from bumptool.preprocess.mesh import MeshData
from bumptool.preprocess.primitives import icosphere, uv_sphere


def test_weld_at_tolerance_zero_is_bit_exact():
    p = np.array([[0.0, 1.0, 2.0], [-0.0, 1.0, 2.0], [0.0, np.nextafter(1.0, 2.0), 2.0],
                  [0.0, 1.0, 2.0]])
    ids = geometry.weld(p)
    assert ids.dtype == np.int64
    assert ids[0] == ids[1] == ids[3]  # -0.0 equals 0.0
    assert ids[2] != ids[0]  # one ulp apart: different
    assert len(geometry.weld(np.zeros((0, 3)))) == 0
    np.testing.assert_array_equal(geometry.first_of_each(ids), [0, 2])


def test_weld_tolerance_is_a_fraction_of_the_diagonal():
    p = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [1000.0 + 1e-6, 0.0, 0.0]])
    assert len(set(geometry.weld(p))) == 3
    ids = geometry.weld(p, tolerance=1e-6)  # a grid of 1e-3 at a diagonal of 1000
    assert ids[1] == ids[2] != ids[0]
    assert len(set(geometry.weld(p * 1e-3, tolerance=1e-6))) == 2  # scale-free
    with pytest.raises(ValueError):
        geometry.weld(p, tolerance=-1.0)


def test_face_normals_and_areas():
    p = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0], [1, 1, 1]], float)
    f = np.array([[0, 1, 2], [0, 2, 1], [3, 3, 3]])
    np.testing.assert_allclose(geometry.face_areas(p, f), [3.0, 3.0, 0.0])
    np.testing.assert_allclose(geometry.face_normals(p, f), [[0, 0, 1], [0, 0, -1], [0, 0, 0]])
    np.testing.assert_allclose(geometry.corner_angles(p, f[:1]).sum(), np.pi)


@pytest.mark.parametrize("weighting", ["angle", "area"])
def test_vertex_normals_of_a_sphere_point_outwards(weighting):
    p, f = icosphere(3)
    n = geometry.vertex_normals(p, f, weighting)
    assert n.dtype == np.float32 and n.shape == p.shape
    assert np.einsum("ij,ij->i", n, p).min() > np.cos(np.radians(1.0))
    with pytest.raises(ValueError, match="weighting"):
        geometry.vertex_normals(p, f, "uniform")


''' + open('/tmp/moved.py').read().replace("meshio.angle_weighted_normals", "geometry.vertex_normals") + '''
def _cut_sphere(radius: float, jitter: float) -> MeshData:
    """A UV sphere whose u = 1 seam copies sit ``jitter`` (relative) off their u = 0 twins."""
    mesh = uv_sphere(radius=radius, rings=12, segments=24)
    p = mesh.positions.astype(np.float64)
    on_far_side = mesh.uvs[:, 0] == 1.0
    p[on_far_side] += jitter * radius * np.array([0.3, -0.2, 0.1])
    return mesh.copy(positions=p, normals=None)


def _welded_seam_edges(mesh: MeshData) -> tuple[set, object]:
    """Seam edges (pairs of welded ids) as displacement sees them: the edges whose owner face
    gives other UVs than a face's own, and the welded attributes."""
    from bumptool.render.assets import welded_attributes

    welded = welded_attributes(mesh)
    f = mesh.faces.astype(np.int64)
    a, b = f[:, [1, 2, 0]], f[:, [2, 0, 1]]
    own = np.stack([mesh.uvs[a], mesh.uvs[b]], axis=2)  # (M, 3, 2, 2)
    differs = np.abs(welded.edge_uvs - own).max(axis=(2, 3)) > 1e-5
    pid = geometry.weld(mesh.positions, geometry.SEAM_TOLERANCE)
    return {tuple(sorted((int(pid[x]), int(pid[y])))) for x, y in zip(a[differs], b[differs], strict=True)}, welded


@pytest.mark.parametrize("radius, jitter", [(1.0, 0.0), (1.0, 1e-7), (300.0, 1e-7), (0.01, 1e-7)])
def test_seam_overlay_and_displacement_agree_on_what_a_seam_is(radius, jitter):
    """Both weld with ``geometry.weld(..., SEAM_TOLERANCE)``. (Before, the overlay rounded to 6
    decimals: at radius 300 it split the jittered seam copies and lost 12 of the 58 seams that
    displacement welded shut.)"""
    from bumptool.viewer.seams import uv_seam_edges

    mesh = _cut_sphere(radius, jitter)
    from_displacement, welded = _welded_seam_edges(mesh)
    assert welded.closed  # the near-coincident seam copies are welded: no crack
    edges = uv_seam_edges(mesh.positions, mesh.faces, mesh.uvs)
    pid = geometry.weld(mesh.positions, geometry.SEAM_TOLERANCE)
    index = {tuple(np.float32(mesh.positions[i])): int(pid[i]) for i in range(mesh.vertex_count)}
    from_overlay = {tuple(sorted((index[tuple(e[0])], index[tuple(e[1])]))) for e in edges}
    assert from_overlay == from_displacement
    assert len(from_overlay) == 12 - 2 + 2 * 24  # the meridian's ring gaps and the pole fans


def test_render_and_bake_compute_the_same_normals(tmp_path):
    from bumptool.preprocess.bake import bake_mesh
    from bumptool.preprocess.meshio import load_meshes
    from bumptool.render.assets import prepare_mesh

    mesh = _cut_sphere(1.0, 0.0)  # no normals
    rendered = prepare_mesh(mesh)[0]
    np.testing.assert_array_equal(
        rendered.normals, geometry.vertex_normals(mesh.positions, mesh.faces, geometry.NORMAL_WEIGHTING))
    baked = bake_mesh(mesh, tangents="regenerate")[0]
    # bake may re-index vertices; compare what each face corner carries
    np.testing.assert_array_equal(baked.normals[baked.faces], rendered.normals[rendered.faces])
    # an OBJ without normals loads (for bake and for render) with the same ones
    obj = tmp_path / "ball.obj"
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in mesh.positions.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces.tolist()]
    obj.write_text("\n".join(lines) + "\n")
    loaded = load_meshes(obj)[0]
    np.testing.assert_allclose(loaded.normals[loaded.faces], rendered.normals[rendered.faces],
                               atol=1e-6)


def test_close_pairs_are_exactly_the_kd_trees_pairs():
    """Against scipy's cKDTree.query_pairs (Chebyshev): clustered points (the near-duplicates a
    weld looks for), exact duplicates, mirror-symmetric points sharing a column, points just
    inside and just outside the radius."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(3)
    centres = rng.uniform(-5, 5, (300, 4))
    points = np.repeat(centres, 4, axis=0) + rng.uniform(-0.6, 0.6, (1200, 4))
    points = np.vstack([points, points[:50], points[:40] * [1, -1, 1, 1]])  # duplicates, mirrors
    edge = np.array([[0.0, 0, 0, 0], [1.0, 0, 0, 0], [20.0, 0, 0, 0], [21.000001, 0, 0, 0]])
    points = np.vstack([points, edge + 100])
    ours = geometry.close_pairs(points, 1.0)
    theirs = cKDTree(points).query_pairs(r=1.0, p=np.inf, output_type="ndarray")
    theirs = np.sort(theirs, axis=1)
    theirs = theirs[np.lexsort(theirs.T[::-1])]
    assert len(ours) > 1000
    assert np.array_equal(ours, theirs)
    n = len(points)
    assert [n - 4, n - 3] in ours.tolist() and [n - 2, n - 1] not in ours.tolist()
    assert geometry.close_pairs(points[:1], 1.0).shape == (0, 2)


def test_connected_labels_partition_as_scipy_does():
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(5)
    n = 2000
    pairs = rng.integers(0, n, (1500, 2))
    pairs = np.vstack([pairs, np.stack([np.arange(100, 199), np.arange(101, 200)], axis=1)])  # a long chain
    ours = geometry.connected_labels(n, pairs)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, theirs = connected_components(graph, directed=False)
    assert count > 500
    assert np.array_equal(ours, theirs)  # the same partition, numbered the same way
    assert len(set(ours[100:200].tolist())) == 1
    assert np.array_equal(geometry.connected_labels(4, np.zeros((0, 2))), np.arange(4))
