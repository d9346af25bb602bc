"""Default assets: the tessellated Utah teapot, the plane and UV sphere, the procedural texture sets."""

from __future__ import annotations

import hashlib
import json
import os

import numpy as np
import pytest
from PIL import Image

from bumptool.errors import InputError
from bumptool.preprocess import normalmap, primitives, teapot, textures

# --------------------------------------------------------------------------------------------
# helpers


def _face_normals(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tri = positions[faces].astype(np.float64)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(cross, axis=1)
    return cross / np.maximum(area, 1e-300)[:, None], area / 2


def _uv_signed_area(uvs: np.ndarray, faces: np.ndarray) -> np.ndarray:
    t = uvs[faces].astype(np.float64)
    d1, d2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1])


def _winding_number(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Generalised winding number of a triangle soup at ``points`` (Van Oosterom-Strackee)."""
    a = tri[None, :, 0] - points[:, None]
    b = tri[None, :, 1] - points[:, None]
    c = tri[None, :, 2] - points[:, None]
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    det = np.einsum("qfi,qfi->qf", a, np.cross(b, c))
    dot = lambda x, y: np.einsum("qfi,qfi->qf", x, y)  # noqa: E731
    den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb
    return np.arctan2(det, den).sum(axis=1) / (2 * np.pi)


def _position_welded(mesh, decimals: int = 5) -> np.ndarray:
    """Faces re-indexed onto unique positions (UV seams and creases closed)."""
    _, inverse = np.unique(np.round(mesh.positions, decimals), axis=0, return_inverse=True)
    return inverse.reshape(-1)[mesh.faces]


def _edge_use_counts(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(edges, axis=0, return_counts=True)


def _loops(edges: np.ndarray) -> int:
    """Number of connected components of a set of edges."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    nodes, inverse = np.unique(edges, return_inverse=True)
    inverse = inverse.reshape(-1, 2)
    graph = coo_matrix((np.ones(len(inverse)), (inverse[:, 0], inverse[:, 1])), shape=(len(nodes),) * 2)
    return connected_components(graph, directed=False)[0]


@pytest.fixture(scope="module")
def pot():
    return teapot.teapot(16)


# --------------------------------------------------------------------------------------------
# teapot


def test_teapot_data_file_is_the_32_patch_set():
    patches = teapot.load_patches()
    assert patches.shape == (32, 4, 4, 3)
    assert patches[..., 2].min() == 0.0 and patches[..., 2].max() == pytest.approx(3.15)
    # The knob's top and the bottom's centre: a whole row of control points on one point.
    assert np.ptp(patches[20:24, 0].reshape(-1, 3), axis=0).max() == 0.0
    assert np.ptp(patches[28:32, 0].reshape(-1, 3), axis=0).max() == 0.0


@pytest.mark.parametrize("resolution", [2, 5, 16])
def test_teapot_face_count(resolution):
    mesh = teapot.teapot(resolution)
    # 2 triangles per quad of all 32 patches, less one per quad at the 8 collapsed patch rows.
    assert mesh.face_count == 32 * 2 * resolution**2 - 8 * resolution
    assert len(mesh.extras["face_part"]) == mesh.face_count
    _, area = _face_normals(mesh.positions, mesh.faces)
    assert area.min() > 0
    with pytest.raises(ValueError):
        teapot.teapot(0)


def test_teapot_is_y_up_on_the_ground_and_about_unit_size(pot):
    lo, hi = pot.positions.min(axis=0), pot.positions.max(axis=0)
    assert lo[1] == pytest.approx(0.0, abs=1e-6)  # bottom on the ground
    assert hi[1] == pytest.approx(3.15 / 3, abs=1e-5)  # knob top
    assert lo[0] == pytest.approx(-1.0, abs=0.01)  # handle at -X
    assert 1.1 < hi[0] < 1.2  # spout tip at +X
    assert hi[2] == pytest.approx(2 / 3, abs=1e-5) and lo[2] == pytest.approx(-2 / 3, abs=1e-5)
    # body axis on the y axis
    body = pot.faces[pot.extras["face_part"] == teapot.PARTS.index("body")]
    p = pot.positions[np.unique(body)]
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    assert abs(centre[0]) < 1e-6 and abs(centre[2]) < 1e-6


def test_teapot_open_boundaries_are_the_documented_ones():
    resolution = 8
    mesh = teapot.teapot(resolution)
    faces = _position_welded(mesh)
    edges, counts = _edge_use_counts(faces)
    assert counts.max() == 2  # manifold once seams are closed
    boundary = edges[counts == 1]
    # rim inner edge and lid outer edge (4 patches each), handle ends (2 x 2 patches), spout
    # base and opening (2 x 2 patches): 16 patch sides in 6 loops.
    assert len(boundary) == 16 * resolution
    assert _loops(boundary) == 6
    # the rim's inner edge (radius 1.4 / 3) and the lid's outer edge (1.3 / 3), both at y = 0.8
    p = mesh.positions[np.unique(_weld_back(mesh, boundary))]
    radius = np.hypot(p[:, 0], p[:, 2])
    at_rim_height = np.isclose(p[:, 1], 0.8, atol=1e-5)
    # (the data's quarter circles bulge by up to 0.4 %, so allow 1 %)
    assert np.isclose(radius[at_rim_height], 1.4 / 3, rtol=0.01).sum() == 4 * resolution
    assert np.isclose(radius[at_rim_height], 1.3 / 3, rtol=0.01).sum() == 4 * resolution


def _weld_back(mesh, welded_edges):
    """Original vertex indices of position-welded vertex ids (first vertex of each)."""
    _, first, inverse = np.unique(
        np.round(mesh.positions, 5), axis=0, return_index=True, return_inverse=True
    )
    return first[welded_edges.ravel()]


def test_teapot_normals_are_unit_finite_and_outward(pot):
    n = pot.normals.astype(np.float64)
    assert np.isfinite(n).all() and np.isfinite(pot.positions).all()
    assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-5
    face_n, _ = _face_normals(pot.positions, pot.faces)
    # vertex normals agree with the winding of their triangles
    dots = np.einsum("ij,ij->i", face_n, n[pot.faces].mean(axis=1))
    assert dots.min() > 0.5
    assert np.mean(dots > 0.95) > 0.98
    # outward: the winding number drops by one across every sampled face, in the normal's
    # direction (robust for the open, self-intersecting teapot); on a coarser tessellation
    coarse = teapot.teapot(8)
    tri = coarse.positions[coarse.faces].astype(np.float64)
    coarse_n, _ = _face_normals(coarse.positions, coarse.faces)
    assert (np.einsum("ij,ij->i", coarse_n, coarse.normals[coarse.faces].mean(axis=1)) > 0.5).all()
    pick = np.random.default_rng(7).choice(coarse.face_count, 120, replace=False)
    centre = tri[pick].mean(axis=1)
    eps = 1e-3
    inside = _winding_number(centre - eps * coarse_n[pick], tri)
    outside = _winding_number(centre + eps * coarse_n[pick], tri)
    jump = inside - outside
    assert jump.min() > 0.5, jump.min()
    assert np.median(jump) == pytest.approx(1.0, abs=0.02)
    # points well outside have winding number 0, a point inside the body 1
    far = _winding_number(np.array([[0.0, 0.5, 2.0], [0.0, 3.0, 0.0], [0.0, 0.4, 0.0]]), tri)
    np.testing.assert_allclose(far, [0.0, 0.0, 1.0], atol=0.05)  # open: not exactly 1


def test_teapot_handle_spout_and_lid_face_outward(pot):
    """The teapot is mirror-symmetric about z = 0, and so are its tubes (handle, spout) and the
    lid: an outward normal's z has the sign of the point's z away from that plane. (The winding
    test above samples mostly the body; an inside-out handle or spout passes it.)"""
    faces = pot.faces
    centre = pot.positions[faces].mean(axis=1)
    normal = pot.normals[faces].mean(axis=1)
    part = pot.extras["face_part"]
    for name in ("handle", "spout", "lid"):
        sel = (part == pot.extras["parts"].index(name)) & (np.abs(centre[:, 2]) > 0.05)
        assert sel.sum() > 100, name
        outward = np.mean(np.sign(normal[sel, 2]) == np.sign(centre[sel, 2]))
        assert outward > 0.99, (name, outward)


def test_teapot_normals_at_the_degenerate_points(pot):
    p, n = pot.positions, pot.normals
    top = np.isclose(p[:, 1], p[:, 1].max(), atol=1e-7)
    bottom = np.linalg.norm(p, axis=1) < 1e-6
    assert top.sum() > 4 and bottom.sum() > 4  # one vertex per u along the pole
    assert n[top, 1].min() > 0.9999  # flat knob top: +Y
    assert n[bottom, 1].max() < -0.9999  # flat bottom centre: -Y


def test_teapot_uvs_are_continuous_consistent_and_sane(pot):
    uv = pot.uvs.astype(np.float64)
    assert np.isfinite(uv).all()
    assert uv[:, 0].min() == 0.0 and uv[:, 0].max() == 1.0
    assert uv[:, 1].min() == 0.0 and uv[:, 1].max() < 3.0
    corners = uv[pot.faces]
    # u continuous: no triangle spans the seam
    assert np.ptp(corners[..., 0], axis=1).max() < 0.1
    # every UV triangle counter-clockwise (w = +1 everywhere, no mirroring) and none degenerate
    area = _uv_signed_area(pot.uvs, pot.faces)
    assert (area > 0).all()
    assert area.min() > 1e-7
    # texels roughly square on the body: |dP/du| / |dP/dv| near 1 in the middle of the body
    face_n, _ = _face_normals(pot.positions, pot.faces)
    tri = pot.positions[pot.faces].astype(np.float64)
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    d1, d2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    r = 1.0 / (d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1])
    tangent = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r[:, None]
    bitangent = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r[:, None]
    handed = np.einsum("ij,ij->i", np.cross(face_n, tangent), bitangent)
    assert (handed > 0).all()
    body = pot.extras["face_part"] == teapot.PARTS.index("body")
    mid = body & (np.abs(tri[:, :, 1].mean(axis=1) - 0.45) < 0.1)
    aspect = np.linalg.norm(tangent[mid], axis=1) / np.linalg.norm(bitangent[mid], axis=1)
    assert 0.7 < np.median(aspect) < 1.5


def test_teapot_u_runs_counter_clockwise_around_the_body_with_the_seam_at_the_handle(pot):
    body = np.unique(pot.faces[pot.extras["face_part"] == teapot.PARTS.index("body")])
    p, uv = pot.positions[body].astype(np.float64), pot.uvs[body].astype(np.float64)
    ring = np.abs(p[:, 1] - 0.3) < 0.03
    angle = np.arctan2(-p[ring, 2], p[ring, 0])  # counter-clockwise seen from +Y, 0 at +X
    expected = np.mod(angle / (2 * np.pi) + 0.5, 1.0)  # seam (u = 0/1) at -X, the handle
    away = np.abs(expected - 0.5) < 0.45
    # the Bezier quarter circles are not arc-length parametrised: allow a little slack
    assert np.abs(uv[ring, 0][away] - expected[away]).max() < 0.01
    # v increases upward along the body
    v_low = uv[np.abs(p[:, 1] - 0.1) < 0.01, 1].mean()
    v_high = uv[np.abs(p[:, 1] - 0.7) < 0.01, 1].mean()
    assert v_high > v_low


def test_teapot_is_welded_across_patches(pot):
    # no two vertices share position, UV and normal
    key = np.hstack([np.round(pot.positions, 4), np.round(pot.uvs, 4), np.round(pot.normals, 2)])
    assert len(np.unique(key, axis=0)) == pot.vertex_count
    # each part is one connected piece of welded triangles (patches joined, seams are lines)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    for code, name in enumerate(teapot.PARTS):
        f = pot.faces[pot.extras["face_part"] == code].astype(np.int64)
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]]])
        graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(pot.vertex_count,) * 2)
        labels = connected_components(graph, directed=False)[1]
        assert len(np.unique(labels[np.unique(f)])) == 1, name
    # the split vertices are few: seams, poles and creases only
    unique_positions = len(np.unique(np.round(pot.positions, 5), axis=0))
    assert pot.vertex_count - unique_positions < 0.05 * pot.vertex_count


# --------------------------------------------------------------------------------------------
# primitives


def test_plane_layout():
    mesh = primitives.plane(size=3.0, subdivisions=4)
    assert mesh.vertex_count == 25 and mesh.face_count == 32
    assert mesh.tangents is None
    p, uv = mesh.positions, mesh.uvs
    assert np.all(p[:, 1] == 0.0)
    np.testing.assert_allclose(p[:, 0], (uv[:, 0] - 0.5) * 3.0, atol=1e-6)  # u along +X
    np.testing.assert_allclose(p[:, 2], (0.5 - uv[:, 1]) * 3.0, atol=1e-6)  # v along -Z
    assert uv.min() == 0.0 and uv.max() == 1.0
    np.testing.assert_array_equal(mesh.normals, np.tile([0, 1, 0], (25, 1)))
    face_n, area = _face_normals(p, mesh.faces)
    np.testing.assert_allclose(face_n, np.tile([0, 1, 0], (32, 1)), atol=1e-6)  # CCW from +Y
    assert area.sum() == pytest.approx(9.0)
    assert (_uv_signed_area(uv, mesh.faces) > 0).all()
    t = primitives.analytic_tangents(mesh)
    np.testing.assert_array_equal(t, np.tile([1, 0, 0, 1], (25, 1)))
    bitangent = mesh.copy(tangents=t).bitangents()
    np.testing.assert_allclose(bitangent, np.tile([0, 0, -1], (25, 1)), atol=1e-7)
    with pytest.raises(ValueError):
        primitives.plane(subdivisions=0)


def test_uv_sphere_layout():
    rings, segments, radius = 12, 24, 0.75
    mesh = primitives.uv_sphere(radius=radius, rings=rings, segments=segments)
    assert mesh.tangents is None
    assert mesh.face_count == 2 * segments * (rings - 1)
    assert mesh.vertex_count == (rings - 1) * (segments + 1) + 2 * segments
    p = mesh.positions.astype(np.float64)
    n = mesh.normals.astype(np.float64)
    uv = mesh.uvs.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), radius, atol=1e-6)
    np.testing.assert_allclose(n, p / radius, atol=1e-6)
    # v from the south pole (0) to the north pole (1), latitude linear in v
    np.testing.assert_allclose(p[:, 1], -radius * np.cos(np.pi * uv[:, 1]), atol=1e-6)
    # u around +Y, counter-clockwise seen from above, seam at -Z, u = 0.5 at +Z
    ring = np.abs(uv[:, 1] - 0.5) < 1e-9
    angle = np.arctan2(p[ring, 0], p[ring, 2])  # 0 at +Z, growing towards +X
    np.testing.assert_allclose(np.mod(angle / (2 * np.pi) + 0.5, 1.0) % 1.0, uv[ring, 0] % 1.0, atol=1e-6)
    # the seam column is duplicated: same position at u = 0 and u = 1
    seam0 = np.flatnonzero(uv[:, 0] == 0.0)
    seam1 = np.flatnonzero(uv[:, 0] == 1.0)
    assert len(seam0) == len(seam1) == rings - 1
    np.testing.assert_allclose(p[seam0], p[seam1], atol=1e-6)
    # faces outward, UV counter-clockwise, none degenerate in 3D or UV
    face_n, area = _face_normals(p, mesh.faces)
    assert (np.einsum("ij,ij->i", face_n, p[mesh.faces].mean(axis=1)) > 0).all()
    assert area.min() > 0
    assert (_uv_signed_area(mesh.uvs, mesh.faces) > 0).all()
    # analytic tangents: unit, orthogonal to the normal, along dP/du, bitangent towards north
    t = primitives.analytic_tangents(mesh)
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-6)
    assert np.abs(np.einsum("ij,ij->i", t[:, :3], n)).max() < 1e-6
    assert (t[:, 3] == 1.0).all()
    du = 1e-4
    step = primitives._sphere_point(uv[ring, 0] + du, uv[ring, 1]) - primitives._sphere_point(uv[ring, 0], uv[ring, 1])
    step /= np.linalg.norm(step, axis=1, keepdims=True)
    np.testing.assert_allclose(step, t[ring, :3], atol=1e-3)
    b = mesh.copy(tangents=t).bitangents()
    assert (b[ring, 1] > 0.999).all()
    with pytest.raises(ValueError):
        primitives.uv_sphere(rings=1)


def test_default_primitives():
    sphere = primitives.uv_sphere()
    assert sphere.face_count == 2 * 96 * 47
    plane = primitives.plane()
    assert plane.face_count == 2 and np.abs(plane.positions).max() == 1.0


# --------------------------------------------------------------------------------------------
# texture sets


def _sha(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _wrap_and_inner(image: np.ndarray, axis: int) -> tuple[float, np.ndarray]:
    """Mean |difference| across the wrap-around (last vs first row, or column) and the mean
    |difference| of every interior pair of neighbouring rows (or columns)."""
    a = image.astype(np.float64)
    if axis == 1:
        a = a.T
    return np.abs(a[0] - a[-1]).mean(), np.abs(np.diff(a, axis=0)).mean(axis=1)


def test_texture_set_names():
    assert len(textures.TEXTURE_SETS) >= 3
    assert {"bricks", "cobblestones", "tiles"} <= set(textures.TEXTURE_SETS)
    with pytest.raises(InputError, match="unknown texture set"):
        textures.texture_set("marble")
    with pytest.raises(ValueError):
        textures.generate("bricks", 100)


@pytest.mark.parametrize("name", textures.TEXTURE_SETS)
def test_texture_set_is_deterministic_and_tileable(name, tmp_path):
    size = 256
    a = textures.texture_set(name, size, root=tmp_path / "a")
    b = textures.texture_set(name, size, root=tmp_path / "b")
    for role in ("diffuse", "height", "normal"):
        pa, pb = getattr(a, role), getattr(b, role)
        assert pa.parent.name == f"{name}-{size}"
        assert _sha(pa) == _sha(pb), role
    diffuse = np.asarray(Image.open(a.diffuse))
    height = np.asarray(Image.open(a.height))
    normal = np.asarray(Image.open(a.normal))
    assert diffuse.shape == (size, size, 3) and diffuse.dtype == np.uint8
    assert height.shape == (size, size) and normal.shape == (size, size, 3)
    assert np.ptp(height) > 20000  # uses the 16-bit range
    # Tileable: the wrap-around step is no larger than the steps between interior neighbours
    # (the patterns have edges - mortar, grout - so the comparison is with the largest).
    for image in (height, diffuse.mean(axis=2), normal[..., 0], normal[..., 1]):
        for axis in (0, 1):
            wrap, inner = _wrap_and_inner(image, axis)
            assert wrap <= inner.max(), (axis, wrap / inner.max())


def test_the_tileability_check_catches_a_seam():
    _, height = textures.generate("cobblestones", 256)
    for axis in (0, 1):
        wrap, inner = _wrap_and_inner(height, axis)
        assert wrap < 0.95 * inner.max()
        for cut in (17, 40, 77, 101):  # a crop of a tileable map is not tileable
            cropped = height[:-cut] if axis == 0 else height[:, :-cut]
            wrap, inner = _wrap_and_inner(cropped, axis)
            assert wrap > 1.5 * inner.max()


def test_default_size_sets_and_their_normal_maps(tmp_path):
    sets = textures.generate_all(root=tmp_path)
    assert [s.name for s in sets] == list(textures.TEXTURE_SETS)
    for ts in sets:
        assert ts.size == 1024 and ts.diffuse.parent == tmp_path / ts.name
        with Image.open(ts.diffuse) as im:
            assert im.mode == "RGB" and im.size == (1024, 1024)
        with Image.open(ts.height) as im:
            assert im.mode.startswith("I;16") and im.size == (1024, 1024)
            height = np.asarray(im).astype(np.float32) / np.float32(65535)
        with Image.open(ts.normal) as im:
            assert im.mode == "RGB" and im.size == (1024, 1024)
            normal = np.asarray(im)
        assert ts.strength == pytest.approx(textures.RELIEF[ts.name] * 1024)
        # decodes to unit vectors (8-bit quantisation) facing out of the surface
        raw = normalmap.decode_normal(normal, normalize=False)
        assert np.abs(np.linalg.norm(raw, axis=-1) - 1).max() < 0.015
        assert raw[..., 2].min() > 0
        # exactly the normal map `bake normal` makes from the stored height map
        expected = normalmap.encode_normal(normalmap.height_to_normal(height, strength=ts.strength), bits=8)
        np.testing.assert_array_equal(normal, expected)
        # and it has relief: a good share of texels tilted by more than 10 degrees
        assert np.mean(raw[..., 2] < np.cos(np.radians(10))) > 0.02


def test_texture_sets_regenerate_only_when_stale(tmp_path, capsys):
    root = tmp_path / "sets"
    assert textures.main(["--quiet", "--size", "64", "--root", str(root)]) == 0
    assert capsys.readouterr() == ("", "")
    folder = root / "tiles-64"
    stamp = json.loads((folder / "stamp.json").read_text())
    assert stamp["generator"] == textures.GENERATOR_VERSION and stamp["size"] == 64
    mtimes = {p.name: p.stat().st_mtime_ns for p in folder.iterdir()}
    digest = _sha(folder / "height.png")

    # up to date: nothing rewritten
    textures.texture_set("tiles", 64, root=root)
    assert {p.name: p.stat().st_mtime_ns for p in folder.iterdir()} == mtimes

    # a stamp from another generator version, or a missing file: regenerated, same bytes
    (folder / "stamp.json").write_text(json.dumps({**stamp, "generator": -1}))
    textures.texture_set("tiles", 64, root=root)
    assert json.loads((folder / "stamp.json").read_text()) == stamp
    (folder / "normal.png").unlink()
    ts = textures.texture_set("tiles", 64, root=root)
    assert ts.normal.is_file() and _sha(folder / "height.png") == digest

    # --force rewrites; the report names each set
    assert textures.main(["--force", "--size", "64", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert all(f"{name}: generated" in out for name in textures.TEXTURE_SETS)
    assert textures.main(["--size", "64", "--root", str(root)]) == 0
    assert "tiles: up to date" in capsys.readouterr().out
    assert not list(folder.glob("*.part"))


def test_texture_sets_fall_back_to_the_cache_when_assets_are_not_writable(tmp_path, monkeypatch):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the assets folder would be")
    monkeypatch.setattr("bumptool.resources.assets_dir", lambda: blocker)
    monkeypatch.setenv("BUMPTOOL_CACHE", str(tmp_path / "cache"))
    ts = textures.texture_set("bricks", 64)
    assert ts.diffuse.parent == tmp_path / "cache" / "textures" / "bricks-64"
    assert all(p.is_file() for p in (ts.diffuse, ts.height, ts.normal))
    assert os.stat(ts.diffuse.parent / "stamp.json").st_mode & 0o044  # readable by others
