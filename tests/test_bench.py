"""`bumptool bench` (rows, ratios, p95, rounds, floor, plot, progress, the pyrender peer), the
headless frame timer and EGL device choice: real CLI in subprocesses, real EGL (llvmpipe here).

Sizes and frame counts are tiny: these check what the figures mean, never how fast anything is.
"""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool
from PIL import Image

from bumptool.render import headless, peer_pyrender
from bumptool.render.benchplot import PALETTE
from bumptool.render.headless import EglDevice, FrameTimer, choose_device
from bumptool.render.renderer import is_software

BUILTINS = ["basic", "blinn_bump", "normal", "parallax", "displacement"]


def installed_techniques() -> list[str]:
    """What bench times by default, in its order: the built-ins first, then every third-party
    technique installed here (make setup installs examples/bumptool-relief)."""
    from bumptool.render.registry import load_plugins

    names = load_plugins(entry_points=None).names()
    assert names[: len(BUILTINS)] == BUILTINS, names
    return names


TECHNIQUES = installed_techniques()


@pytest.fixture
def peer():
    """The pyrender peer venv's python; `make test` creates it (`make peers`), so its absence fails."""
    python = peer_pyrender.find_python()
    if python is None:
        pytest.fail("the pyrender peer venv is missing: run `make peers` (make test does)")
    return python


def cli(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    """``bumptool ARGS`` in a subprocess, text output captured."""
    return run_bumptool(args, cwd=cwd, env=env, timeout=300)


def passed(result: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert result.returncode == 0, result.stderr
    return result


@pytest.fixture(scope="module")
def env(tmp_path_factory) -> dict:
    environment = dict(os.environ)
    environment["BUMPTOOL_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    for name in ("BUMPTOOL_PLUGINS", "BUMPTOOL_BLOCK_PLUGINS", "BUMPTOOL_STRICT_PLUGINS", "BUMPTOOL_EGL_DEVICE"):
        environment.pop(name, None)
    return environment


@pytest.fixture(scope="module")
def bench_all(tmp_path_factory, env) -> tuple[list[dict], np.ndarray]:
    """Every technique, 2 frames x 2 interleaved rounds at 96x60, with --json and --plot."""
    folder = tmp_path_factory.mktemp("bench")
    result = passed(cli("bench", "--size", "96x60", "--frames", "2", "--rounds", "2", "--json", "--plot", "b.png", cwd=folder, env=env))
    with Image.open(folder / "b.png") as image:
        return json.loads(result.stdout), np.asarray(image.convert("RGB"))


def test_bench_rows_ratios_and_percentiles(bench_all):
    results, _ = bench_all
    assert [r["technique"] for r in results] == [*TECHNIQUES, "floor"]
    rows = {r["technique"]: r for r in results}
    basic, floor = rows["basic"], rows["floor"]
    assert basic["cpu_ratio"] == basic["frame_ratio"] == 1.0 and floor["floor_ratio"] == 1.0
    for entry in results:
        assert entry["frames"] == 4 and entry["rounds"] == 2 and len(entry["frame_ms_frames"]) == 4
        assert entry["baseline"] == "basic" and entry["primitives"] > 0 and len(entry["loadavg"]) == 3
        assert entry["fps_throughput"] is None  # only with --throughput
        frames = sorted(entry["frame_ms_frames"])
        assert entry["frame_ms_median"] == pytest.approx((frames[1] + frames[2]) / 2, abs=1e-3)
        assert entry["frame_ms_median"] <= entry["frame_ms_p95"] <= frames[-1] + 1e-3
        assert entry["frame_ratio"] == pytest.approx(entry["frame_ms_median"] / basic["frame_ms_median"])
        assert entry["floor_ratio"] == pytest.approx(entry["frame_ms_median"] / floor["frame_ms_median"])
        if "llvmpipe" in entry["gl_renderer"]:  # no meaningless GPU figures on software GL
            assert entry["gpu_ms_median"] is None and entry["gpu_ratio"] is None
            assert entry["gpu_ms_note"] == "n/a (software renderer)"
        else:
            assert entry["gpu_ms_median"] > 0 and entry["gpu_ms_note"] is None
    # the floor is one quad (2 triangles); tessellation makes many more primitives than the meshes
    assert floor["primitives"] == 2 and floor["objects"] == []
    # tessellation adds primitives; at this small size the screen-space LOD keeps most patch
    # levels near the budget's minimum, so not many (tests/test_tessellation.py checks the levels)
    assert rows["displacement"]["primitives"] > basic["primitives"]
    assert rows["displacement"]["primitives"] == sum(o["primitives"] for o in rows["displacement"]["objects"])


def _column_height(image: np.ndarray, colour, top: int = 60, bottom: int = 475) -> int:
    """Rows of the bar chart (y in top..bottom) holding a pixel of exactly ``colour``."""
    band = image[top:bottom]
    return int((band == np.asarray(colour, np.uint8)).all(axis=2).any(axis=1).sum())


def test_bench_plot_bars_follow_the_medians(bench_all):
    results, image = bench_all
    assert image.shape == (900, 1200, 3)
    heights = {r["technique"]: _column_height(image, PALETTE[i]) for i, r in enumerate(results[:5])}
    assert min(heights.values()) > 0
    tallest = max(results[:5], key=lambda r: r["frame_ms_median"])
    for entry in results[:5]:  # bar heights are proportional to the medians (1 px rounding each)
        expected = heights[tallest["technique"]] * entry["frame_ms_median"] / tallest["frame_ms_median"]
        assert abs(heights[entry["technique"]] - expected) <= 2 + 0.02 * expected
    # the per-frame series below the bars uses the same colours
    assert (image[560:850] == np.asarray(PALETTE[0], np.uint8)).all(axis=2).sum() > 20


def test_bench_techniques_table_and_errors(tmp_path, env):
    table = passed(cli("bench", "--size", "48x30", "--frames", "1", "--techniques", "normal,basic", cwd=tmp_path, env=env)).stdout
    lines = [line.split()[0] for line in table.splitlines() if line.strip().split(" ")[0] in ("normal", "basic", "floor")]
    assert lines == ["normal", "basic", "floor"] and "1.00x" in table and "parallax" not in table
    if "llvmpipe" in table:
        assert "n/a" in table and "not representative" in table
    assert_refused(cli("bench", "--techniques", "basic,toon", cwd=tmp_path, env=env), "--techniques", "toon", "basic")
    (tmp_path / "taken.png").write_bytes(b"x")
    assert_refused(cli("bench", "--plot", "taken.png", cwd=tmp_path, env=env), "taken.png")
    assert_refused(cli("bench", "--rounds", "0", cwd=tmp_path, env=env), "--rounds")
    missing = dict(env, BUMPTOOL_PYRENDER_PYTHON=str(tmp_path / "no-python"))
    assert_refused(cli("bench", "--vs-pyrender", cwd=tmp_path, env=missing), "--vs-pyrender", "make peers")


def _stderr_on_a_terminal(args: list[str], cwd: Path, env: dict) -> tuple[int, str, str]:
    """Run bumptool with stderr on a pseudo-terminal (so rich draws its bar); (rc, stdout, stderr)."""
    master, slave = pty.openpty()
    process = subprocess.Popen([sys.executable, "-m", "bumptool", *args], cwd=cwd, env=dict(env, COLUMNS="100"),
                               stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    stdout = process.stdout.read()
    process.wait(timeout=120)
    os.close(master)
    return process.returncode, stdout, b"".join(chunks).decode(errors="replace")


def test_bench_progress_bar_on_a_terminal_but_not_with_json(tmp_path, env):
    args = ["bench", "--size", "32x18", "--frames", "2", "--techniques", "basic"]
    rc, stdout, stderr = _stderr_on_a_terminal(args, tmp_path, env)
    assert rc == 0 and "bench basic" in stderr and "bench floor" in stderr
    rc, stdout, stderr = _stderr_on_a_terminal([*args, "--json", "--throughput"], tmp_path, env)
    assert rc == 0 and "bench" not in stderr
    rows = json.loads(stdout)
    assert [r["technique"] for r in rows] == ["basic", "floor"]
    # frames drawn back to back without read-back: a frame rate, the floor's far above basic's
    assert 0 < rows[0]["fps_throughput"] < rows[1]["fps_throughput"]


# ------------------------------------------------------------------------------- peer
def test_vs_pyrender_rows(tmp_path, env, peer):
    results = json.loads(passed(cli(
        "bench", "--size", "64x40", "--frames", "2", "--techniques", "basic,normal", "--vs-pyrender", "--json",
        cwd=tmp_path, env=env,
    )).stdout)
    assert [r["technique"] for r in results] == ["basic", "normal", "floor", "pyrender", "pyrender_normal"]
    basic = results[0]
    for entry in results[3:]:
        assert entry["error"] is None and entry["frames"] == 2 and len(entry["frame_ms_frames"]) == 2
        assert entry["frame_ms_median"] > 0 and entry["gl_renderer"] and entry["peer_version"]
        assert entry["frame_ratio"] == pytest.approx(entry["frame_ms_median"] / basic["frame_ms_median"])


def _objects(image: np.ndarray, background) -> np.ndarray:
    return np.abs(image.astype(float) - np.asarray(background, float)).max(axis=2) > 12


def test_pyrender_peer_sees_the_same_scene(tmp_path, peer):
    """The peer draws the same meshes from the same camera (its silhouettes match bumptool's
    basic render) and applies the normal maps (its normal variant differs inside them)."""
    from bumptool.render import commands
    from bumptool.render.assets import AssetCache
    from bumptool.render.registry import default_registry
    from bumptool.render.renderer import make_renderer

    size = (320, 180)
    registry = default_registry()
    scene, _ = commands.build_scene(commands.RenderRequest(technique="basic", size=size), registry)
    ctx = headless.create_context()
    renderer = make_renderer(ctx, registry, AssetCache())
    try:
        camera = commands.effective_camera(scene, renderer.assets, None, size)
        ours = headless.render_frames(renderer, scene, size, technique="basic", camera=camera).image
        job = peer_pyrender.export_job(scene, renderer, camera, size, 1, tmp_path, image_dir=tmp_path)
    finally:
        renderer.release()
        ctx.release()
    answer = peer_pyrender.run_job(job, peer_pyrender.find_python())
    assert [r["variant"] for r in answer["results"]] == ["plain", "normal"]
    plain, normal = np.load(tmp_path / "plain.npy"), np.load(tmp_path / "normal.npy")
    background = np.round(np.asarray(scene.background) * 255)
    mask_ours, mask_theirs = _objects(ours, background), _objects(plain, background)
    assert 0.1 < mask_ours.mean() < 0.9
    iou = (mask_ours & mask_theirs).sum() / (mask_ours | mask_theirs).sum()
    assert iou > 0.9, iou
    inside = mask_theirs & _objects(normal, background)
    assert (np.abs(plain.astype(float) - normal.astype(float)).max(axis=2)[inside] > 4).mean() > 0.25


# ------------------------------------------------------------------------- frame timer
def test_frame_timer_reads_each_frame_two_frames_late_in_order():
    import moderngl

    ctx = headless.create_context()
    try:
        program = ctx.program(
            vertex_shader="#version 410 core\nvoid main() { gl_Position = vec4(0.0, 0.0, 0.0, 1.0); }",
            fragment_shader="#version 410 core\nout vec4 c; void main() { c = vec4(1.0); }",
        )
        vao = ctx.vertex_array(program, [])
        fbo = ctx.simple_framebuffer((8, 8))
        fbo.use()
        timer = FrameTimer(ctx, lag=2)
        for frame in range(6):
            with timer.frame():
                vao.render(moderngl.TRIANGLES, vertices=3 * (frame + 1))  # frame i: i + 1 triangles
            assert len(timer.primitives) == max(0, frame - 2)  # nothing newer than 3 frames is read
        timer.finish()
        assert timer.primitives == [1, 2, 3, 4, 5, 6]
        # llvmpipe saturates a query object's first result (None); every other one is a time
        assert len(timer.gpu_ms) == 6 and sum(ms is not None and ms >= 0 for ms in timer.gpu_ms) >= 5
        timer.release()
        vao.release()
        program.release()
        assert ctx.error == "GL_NO_ERROR"
    finally:
        ctx.release()


def test_floor_is_a_full_screen_constant_quad():
    ctx = headless.create_context()
    try:
        result = headless.render_floor(ctx, (40, 24), frames=3)
        assert result.technique == "floor" and result.primitives == 2 and len(result.frame_ms) == 3
        assert result.image.shape == (24, 40, 3) and (np.abs(result.image.astype(int) - 128) <= 1).all()
        assert ctx.error == "GL_NO_ERROR"
    finally:
        ctx.release()


# ------------------------------------------------------------------------- EGL devices
SOFTWARE = EglDevice(0, ("EGL_MESA_device_software", "EGL_EXT_device_drm_render_node"))
HARDWARE = EglDevice(1, ("EGL_NV_device_cuda", "EGL_EXT_device_drm"), "/dev/dri/card1")


def test_choose_device_prefers_hardware_and_checks_the_index():
    assert choose_device([SOFTWARE, HARDWARE]) is HARDWARE
    assert choose_device([SOFTWARE]) is SOFTWARE and choose_device([]) is None
    assert choose_device([SOFTWARE, HARDWARE], 0) is SOFTWARE and choose_device([SOFTWARE, HARDWARE], " 1 ") is HARDWARE
    assert choose_device([SOFTWARE, HARDWARE], "") is HARDWARE  # an empty variable is no choice
    with pytest.raises(headless.InputError, match=r"BUMPTOOL_EGL_DEVICE: no EGL device 2 \(devices: 0 \(software\), 1 \(hardware\)\)"):
        choose_device([SOFTWARE, HARDWARE], 2, "BUMPTOOL_EGL_DEVICE")
    with pytest.raises(headless.InputError, match="--device: expected an EGL device index"):
        choose_device([SOFTWARE], "gpu0")
    with pytest.raises(headless.InputError, match="--device: no EGL device -1"):
        choose_device([SOFTWARE], -1)


def test_egl_devices_here_and_the_json_names_the_device(tmp_path, env):
    devices = headless.egl_devices()
    assert devices and [d.index for d in devices] == list(range(len(devices)))
    chosen = choose_device(devices)
    summary = json.loads(passed(cli("render", "--technique", "basic", "--size", "32x18", "--json", cwd=tmp_path, env=env)).stdout)
    assert summary["egl_device"]["index"] == chosen.index
    assert summary["egl_device"]["software"] == chosen.software == is_software(summary["gl_renderer"])
    assert_refused(cli("bench", "--device", str(len(devices)), cwd=tmp_path, env=env), "--device", f"no EGL device {len(devices)}")
    bad = dict(env, BUMPTOOL_EGL_DEVICE="99")
    assert_refused(cli("render", "--technique", "basic", "--json", cwd=tmp_path, env=bad), "BUMPTOOL_EGL_DEVICE", "99")
