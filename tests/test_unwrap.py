"""UV unwrapping: the xatlas crash it works around, the cut into pieces, the worker's crash handling."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from bumptool.preprocess import unwrap


def icosphere(subdivisions: int):
    import trimesh

    mesh = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def grid(n: int = 40):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    positions = np.c_[x.ravel(), y.ravel(), np.zeros(n * n)]
    i = np.arange(n - 1)
    ii, jj = np.meshgrid(i, i)
    a = (jj * n + ii).ravel()
    faces = np.r_[np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]]
    return positions, faces


def boxes(count: int):
    import trimesh

    mesh = trimesh.util.concatenate(
        [trimesh.creation.box().apply_translation([2.0 * i, 0, 0]) for i in range(count)]
    )
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def signed_uv_area(uv, faces):
    t = uv.astype(np.float64)[faces.astype(np.int64)]
    return (t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1]) - (t[:, 2, 0] - t[:, 0, 0]) * (
        t[:, 1, 1] - t[:, 0, 1]
    )


def overlap_texels(uv, faces, resolution=512):
    """Texels covered by two or more charts (charts rasterised one by one, eroded by a texel)."""
    from PIL import Image, ImageDraw, ImageFilter

    face_chart, _ = unwrap.chart_labels(faces, len(uv))
    coverage = np.zeros((resolution, resolution), np.int32)
    pixels = uv[faces] * resolution
    for chart in np.unique(face_chart):
        image = Image.new("L", (resolution, resolution))
        draw = ImageDraw.Draw(image)
        for tri in pixels[face_chart == chart]:
            draw.polygon([tuple(p) for p in tri], fill=1)
        coverage += np.asarray(image.filter(ImageFilter.MinFilter(3)))
    return int((coverage >= 2).sum()), int((coverage >= 1).sum())


def check_unwrap_result(positions, faces, result):
    vmapping, out_faces, uvs, charts = result
    assert vmapping.dtype == np.int64 and out_faces.dtype == np.uint32 and uvs.dtype == np.float32
    assert out_faces.shape == faces.shape
    # every output corner is a copy of the input corner, in the input face order
    np.testing.assert_array_equal(vmapping[out_faces], faces)
    assert len(uvs) == len(vmapping)
    assert uvs.min() >= 0.0 and uvs.max() <= 1.0
    assert charts >= 1
    return vmapping, out_faces, uvs, charts


def _no_core_dump() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def test_raw_xatlas_segfaults_on_the_82k_icosphere(tmp_path):
    """The bug the worker process exists for (jpcy/xatlas#146), reproduced in a subprocess."""
    code = textwrap.dedent(
        """
        import numpy as np, trimesh, xatlas
        m = trimesh.creation.icosphere(subdivisions=6)
        xatlas.parametrize(m.vertices.astype(np.float32), m.faces.astype(np.uint32))
        print("finished")
        """
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                            cwd=tmp_path, preexec_fn=_no_core_dump)
    if result.returncode == 0:
        pytest.skip("this xatlas build no longer crashes on the 82k icosphere")
    assert result.returncode == -signal.SIGSEGV, (result.returncode, result.stderr[-500:])
    assert "finished" not in result.stdout


def test_cut_closed_sphere_into_open_pieces_with_narrow_normal_cones():
    positions, faces = icosphere(4)
    labels, closed = unwrap.cut_into_pieces(positions, faces)
    assert closed == 1
    assert labels.shape == (len(faces),)
    pieces = labels.max() + 1
    assert 20 <= pieces <= 40  # the 26 directions, give or take tiny islands
    normals = np.cross(
        positions[faces[:, 1]] - positions[faces[:, 0]], positions[faces[:, 2]] - positions[faces[:, 0]]
    )
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    welded = unwrap._weld(positions.astype(np.float32), faces)
    for piece in range(pieces):
        sel = labels == piece
        # no piece is closed: it has boundary edges, so xatlas never sees a closed surface
        _, boundary = unwrap.face_adjacency(welded[sel])
        assert boundary.any()
        # any two normals in a piece are < 90 degrees apart (no fold under a planar projection)
        piece_normals = normals[sel]
        assert (piece_normals @ piece_normals.T).min() > 0.3


def test_cut_keeps_open_meshes_whole_and_boxes_per_side():
    positions, faces = grid(30)
    labels, closed = unwrap.cut_into_pieces(positions, faces)
    assert closed == 0 and labels.max() == 0
    positions, faces = boxes(3)
    labels, closed = unwrap.cut_into_pieces(positions, faces)
    assert closed == 3
    assert labels.max() + 1 == 18  # six sides per box; a side's two triangles stay together
    assert np.all(np.bincount(labels) == 2)
    normals = np.cross(
        positions[faces[:, 1]] - positions[faces[:, 0]], positions[faces[:, 2]] - positions[faces[:, 0]]
    )
    order = np.argsort(labels, kind="stable")
    np.testing.assert_allclose(normals[order][0::2], normals[order][1::2], atol=1e-12)


def test_finest_cut_limits_piece_size():
    positions, faces = icosphere(5)
    labels, _ = unwrap.cut_into_pieces(positions, faces, level=2)
    sizes = np.bincount(labels)
    assert sizes.max() <= unwrap.FINEST_PIECE_FACES
    assert sizes.sum() == len(faces)


def test_unwrap_the_82k_icosphere_with_progress():
    positions, faces = icosphere(6)
    calls = []
    info = {}
    result = unwrap.unwrap(
        positions, faces, progress=lambda done, total, msg: calls.append((done, total)), info=info
    )
    vmapping, out_faces, uvs, charts = check_unwrap_result(positions, faces, result)
    assert 20 <= charts <= 60
    assert info["attempts"] == 1 and info["failures"] == []
    # no folded or mirrored UV triangle: all wind counter-clockwise like their faces
    area = signed_uv_area(uvs, out_faces)
    assert (area > 0).all()
    # progress: several steps, monotonic, ending at the face count
    done = [d for d, _ in calls]
    assert len(calls) >= 4 and done == sorted(done) and calls[-1] == (len(faces), len(faces))


def test_unwrapped_charts_do_not_overlap():
    positions, faces = icosphere(4)
    bumpy = positions * (1 + 0.1 * np.sin(7 * positions[:, :1]) * np.sin(5 * positions[:, 1:2]))
    vmapping, out_faces, uvs, charts = check_unwrap_result(bumpy, faces, unwrap.unwrap(bumpy, faces))
    overlap, covered = overlap_texels(uvs, out_faces)
    assert covered > 0.3 * 512 * 512  # the packing uses the square reasonably
    assert overlap == 0


def test_unwrap_open_grid_and_many_boxes():
    positions, faces = grid(40)
    _, _, uvs, charts = check_unwrap_result(positions, faces, unwrap.unwrap(positions, faces))
    assert charts == 1
    positions, faces = boxes(40)
    _, out_faces, uvs, charts = check_unwrap_result(positions, faces, unwrap.unwrap(positions, faces))
    assert charts == 240
    assert (signed_uv_area(uvs, out_faces) > 0).all()


def test_repack_unmirrors_and_keeps_relative_scale():
    # two triangles in texel units: a small one wound clockwise (mirrored), a big one CCW
    uv_px = np.array([[0, 0], [0, 10], [10, 0], [100, 100], [140, 100], [100, 140]], float)
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    uv, charts = unwrap.repack_charts(uv_px, faces)
    assert charts == 2
    area = signed_uv_area(uv, faces)
    assert (area > 0).all()
    assert area[1] / area[0] == pytest.approx(16.0, rel=1e-5)  # 40² / 10²
    assert uv.min() >= 0 and uv.max() <= 1


@pytest.mark.parametrize("hook, signal_name", [("segv:once", "SIGSEGV"), ("abort:once", "SIGABRT")])
def test_worker_crash_is_retried_with_a_finer_cut(monkeypatch, hook, signal_name):
    monkeypatch.setenv("BUMPTOOL_XATLAS_TEST_CRASH", hook)
    positions, faces = icosphere(3)
    info = {}
    result = unwrap.unwrap(positions, faces, info=info)
    check_unwrap_result(positions, faces, result)
    assert info["attempts"] == 2
    assert info["failures"] == [f"xatlas crashed ({signal_name})"]


def test_worker_crash_every_time_raises_a_clear_error(monkeypatch):
    monkeypatch.setenv("BUMPTOOL_XATLAS_TEST_CRASH", "abort")
    positions, faces = icosphere(2)
    with pytest.raises(unwrap.UnwrapError, match=r"xatlas crashed \(SIGABRT\), even after cutting"):
        unwrap.unwrap(positions, faces)


def test_worker_timeout_is_retried(monkeypatch):
    monkeypatch.setenv("BUMPTOOL_XATLAS_TEST_CRASH", "hang:once")
    monkeypatch.setenv("BUMPTOOL_UNWRAP_TIMEOUT", "1.5")
    positions, faces = icosphere(2)
    info = {}
    check_unwrap_result(positions, faces, unwrap.unwrap(positions, faces, info=info))
    assert info["failures"] == ["xatlas ran longer than 1.5 s on one batch"]
