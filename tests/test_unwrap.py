"""UV unwrapping: the xatlas crash it works around, the cut into pieces, the worker's crash handling."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool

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
    assert info["attempts"] == 2, info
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


# ------------------------------------------------- zero-area faces, budgets, dying with the parent


def grid_with_zero_area_faces(count: int):
    """The 40x40 grid plus ``count`` zero-area faces: half on one new point, half on grid
    vertices (collinear triples along the first row and repeated corners)."""
    positions, faces = grid()
    half = count // 2
    point = np.r_[positions, [[0.5, 0.5, 1.0]]]
    on_point = np.full((half, 3), len(positions))
    row = np.arange(count - half) % 37
    on_grid = np.c_[row, row + 1, row + 2]  # three points of the grid's first row: collinear
    on_grid[::3, 2] = on_grid[::3, 0]  # and some with a repeated corner
    return point, np.r_[faces, on_point, on_grid]


def test_zero_area_faces_are_left_out_of_xatlas():
    positions, faces = grid_with_zero_area_faces(6000)
    flat = unwrap.degenerate_faces(positions, faces)
    assert flat.sum() == 6000 and not flat[: 2 * 39 * 39].any()
    info = {}
    vmapping, out_faces, uvs, charts = check_unwrap_result(positions, faces, unwrap.unwrap(positions, faces, info=info))
    assert info["degenerate_faces"] == 6000
    real = out_faces[~flat]
    assert (signed_uv_area(uvs, real) > 0).all() and charts == 1  # the grid is still one chart
    # zero-area faces on grid vertices reuse the grid's own output vertices; the lone point
    # (used by zero-area faces only) gets one new vertex at (0, 0)
    on_grid = out_faces[2 * 39 * 39 + 3000:]
    assert on_grid.max() < len(vmapping) - 1
    lone = np.flatnonzero(vmapping == len(positions) - 1)
    assert len(lone) == 1 and (uvs[lone] == 0).all()


def test_only_zero_area_faces_is_a_clear_error():
    positions = np.zeros((30, 3))
    with pytest.raises(unwrap.UnwrapError, match=r"only zero-area faces \(10\)"):
        unwrap.unwrap(positions, np.arange(30).reshape(-1, 3))


def test_many_zero_area_faces_through_the_cli(tmp_path):
    """The issue's case, scaled down: an OBJ of zero-area faces (all on one point) plus one real
    triangle; 333k such faces took 4 min 13 s in xatlas before they were left out."""
    count = 60_000
    lines = ["v 0 0 0", "v 1 0 0", "v 0 1 0", "v 2 2 2"] + ["f 4 4 4"] * count + ["f 1 2 3"]
    (tmp_path / "flat.obj").write_text("\n".join(lines) + "\n")
    result = run_bumptool(["bake", "mesh", "flat.obj", "-o", "flat.glb", "--unwrap", "always", "--json"],
                          cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stderr
    import json

    report = json.loads(result.stdout)
    assert any(f"left {count} zero-area faces out of the unwrap" in note for note in report["notes"]), report
    assert report["uv_charts"] == 1


@pytest.mark.parametrize("name", ["BUMPTOOL_UNWRAP_TIMEOUT", "BUMPTOOL_UNWRAP_TOTAL_TIMEOUT"])
@pytest.mark.parametrize("value", ["nan", "-1", "0", "inf", "soon"])
def test_bad_timeouts_are_refused_before_any_work(monkeypatch, name, value):
    monkeypatch.setenv(name, value)
    monkeypatch.setenv("BUMPTOOL_XATLAS_TEST_CRASH", "hang")  # would hang if a worker started
    positions, faces = grid(4)
    with pytest.raises(unwrap.InputError, match=f"{name}='{value}' must be a finite number of seconds > 0"):
        unwrap.unwrap(positions, faces)


def test_bad_timeout_through_the_cli_is_one_line(tmp_path):
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    for value in ("nan", "-1"):
        env = dict(__import__("os").environ, BUMPTOOL_UNWRAP_TIMEOUT=value)
        result = run_bumptool(["bake", "mesh", "t.obj", "-o", "t.glb", "--unwrap", "always"], cwd=tmp_path,
                              env=env, timeout=120)
        assert_refused(result, "BUMPTOOL_UNWRAP_TIMEOUT", absent=(tmp_path / "t.glb",))


def test_total_budget_stops_the_retries(monkeypatch, tmp_path):
    monkeypatch.setenv("BUMPTOOL_XATLAS_TEST_CRASH", "hang")  # every batch, every level
    monkeypatch.setenv("BUMPTOOL_UNWRAP_TIMEOUT", "1")
    monkeypatch.setenv("BUMPTOOL_UNWRAP_TOTAL_TIMEOUT", "1.5")
    monkeypatch.setattr(unwrap.tempfile, "tempdir", str(tmp_path))
    positions, faces = grid(6)
    info = {}
    with pytest.raises(unwrap.UnwrapError, match=r"past the total budget of 1.5 s .*0 of 50 faces done, 1 retries"):
        unwrap.unwrap(positions, faces, info=info)
    # the first batch timed out after 1 s; its retry was cut off by the total budget, before
    # the finest level would have been tried
    assert info["failures"] == ["xatlas ran longer than 1 s on one batch"]
    assert list(tmp_path.iterdir()) == []  # the temporary folder is gone
    assert _workers(tmp_path) == []


def _workers(folder) -> list[int]:
    """Pids of xatlas workers whose command line names ``folder`` (their job file is in it)."""
    import os

    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as handle:
                    cmdline = handle.read().decode(errors="replace")
                with open(f"/proc/{entry}/stat") as handle:
                    state = handle.read().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if "_xatlas_worker" in cmdline and str(folder) in cmdline and state != "Z":
                found.append(int(entry))
    return found


_HANGING_UNWRAP = textwrap.dedent("""
    import faulthandler, signal, sys
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # the test asks for stacks if it hangs
    import numpy as np
    from bumptool.preprocess import unwrap
    if sys.argv[1] == "raise":  # what the CLI does: SIGTERM raises, so finally blocks run
        def stop(number, frame):
            raise SystemExit(143)
        signal.signal(signal.SIGTERM, stop)
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    unwrap.unwrap(positions, np.array([[0, 1, 2]]))
""")


def _wait_for(predicate, seconds: float = 20.0):
    import time

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    return predicate()


@pytest.mark.parametrize(("how", "signal_number"), [
    ("raise", signal.SIGTERM), ("default", signal.SIGINT), ("default", signal.SIGKILL),
])
def test_worker_dies_with_its_parent_and_leaves_no_folder(tmp_path, how, signal_number):
    import os

    env = dict(os.environ, TMPDIR=str(tmp_path), BUMPTOOL_XATLAS_TEST_CRASH="hang")
    parent = subprocess.Popen([sys.executable, "-c", _HANGING_UNWRAP, how], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        workers = _wait_for(lambda: _workers(tmp_path))
        assert len(workers) == 1, "the worker did not start"
        parent.send_signal(signal_number)
        try:
            parent.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            parent.send_signal(signal.SIGUSR1)  # every thread's stack, to say where it hangs
            time.sleep(1)
            parent.kill()
            _, stderr = parent.communicate()
            pytest.fail(f"the parent did not stop within 60 s of {signal_number!r}:\n{stderr.decode(errors='replace')}")
        assert _wait_for(lambda: not _workers(tmp_path)), "the worker outlived its parent"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
    left = [p.name for p in tmp_path.iterdir()]
    if signal_number == signal.SIGKILL:
        # a killed parent cleans nothing; the next unwrap sweeps the folder of the dead process
        assert len(left) == 1 and left[0].startswith(f"bumptool-xatlas-{parent.pid}-")
        sweep = subprocess.run([sys.executable, "-c", textwrap.dedent("""
            import numpy as np
            from bumptool.preprocess import unwrap
            unwrap.unwrap(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2]]))
        """)], env=dict(env, BUMPTOOL_XATLAS_TEST_CRASH=""), capture_output=True, text=True, timeout=120)
        assert sweep.returncode == 0, sweep.stderr
        left = [p.name for p in tmp_path.iterdir()]
    assert left == []


def test_sweep_keeps_folders_of_live_processes(tmp_path, monkeypatch):
    import os

    monkeypatch.setattr(unwrap.tempfile, "tempdir", str(tmp_path))
    finished = subprocess.Popen([sys.executable, "-c", "pass"])
    finished.wait()  # reaped: its pid names no process now
    dead = tmp_path / f"bumptool-xatlas-{finished.pid}-x"
    live = tmp_path / f"bumptool-xatlas-{os.getppid()}-y"  # pytest's parent: alive
    other = tmp_path / "bumptool-xatlas-notapid-z"
    for folder in (dead, live, other):
        folder.mkdir()
        (folder / "job.npz").write_bytes(b"x")
    unwrap._sweep_stale_temp_dirs()
    assert not dead.exists() and live.exists() and other.exists()
