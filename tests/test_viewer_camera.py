"""The viewer's orbit camera beside the fly camera: drag, pan, dolly, double-click pivot, framing, mode switch.

Real glfw windows under Xvfb driven by --input-script; assertions on --dump-state.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from cli_contract import run_bumptool
from test_viewer import click, key, move, run_view, scroll
from test_viewer_compare import QUAD_OBJ

from bumptool.render.camera import OrbitCamera

pytestmark = pytest.mark.window

SIZE = ["--size", "320x240", "--hide-gui"]

ORBIT_SCENE = """
[camera]
mode = "orbit"
target = [0.5, 0.0, 0.0]
azimuth = 30
elevation = 20
distance = 7
fov = 40

[[objects]]
name = "floor"
mesh = "plane"
texture_set = "bricks"
"""



def test_orbit_scene_file_drag_turns_scroll_dollies_shift_drag_pans(tmp_path, xvfb_env):
    (tmp_path / "orbit.toml").write_text(ORBIT_SCENE)
    events = [
        move(1, 100, 100), click(2), move(3, 150, 100), move(4, 150, 120), click(5, press=False),  # turn
        scroll(6, 1),  # dolly in
        key(7, "LEFT_SHIFT"), click(8), move(9, 170, 120), click(10, press=False), key(11, "LEFT_SHIFT", down=False),
    ]
    state, _ = run_view(tmp_path, xvfb_env, events, frames=13, args=[*SIZE, str(tmp_path / "orbit.toml")], name="orbit")
    assert state["camera_mode"] == "orbit"
    orbit = state["orbit"]
    assert orbit["azimuth"] == pytest.approx(30 - 50 * 0.3)  # drag right: the scene turns right
    assert orbit["elevation"] == pytest.approx(20 + 20 * 0.3)  # drag down: seen from higher up
    assert orbit["distance"] == pytest.approx(7 * 0.9)
    assert orbit["fov"] == 40  # scrolling dollies, it does not zoom
    camera = OrbitCamera(target=(0.5, 0.0, 0.0), azimuth=orbit["azimuth"], elevation=orbit["elevation"], distance=orbit["distance"]).camera()
    delta = np.asarray(orbit["target"]) - [0.5, 0.0, 0.0]
    per_pixel = 2 * orbit["distance"] * math.tan(math.radians(40) / 2) / 240
    np.testing.assert_allclose(delta, -20 * per_pixel * camera.right, atol=1e-5)  # the pan follows the pointer
    expected = OrbitCamera(target=tuple(orbit["target"]), azimuth=orbit["azimuth"], elevation=orbit["elevation"], distance=orbit["distance"])
    np.testing.assert_allclose(state["camera"]["position"], expected.position, atol=1e-5)


def test_a_mesh_alone_orbits_double_click_pivots_f_frames_c_switches(tmp_path, xvfb_env):
    (tmp_path / "quad.obj").write_text(QUAD_OBJ)
    events = [
        move(1, 240, 120), click(2), click(3, press=False), click(4), click(5, press=False),  # double-click right of centre
        key(8, "F"),  # frame the selected object (the quad) again
        key(10, "C"),  # to the fly camera, from the same pose
    ]
    state, _ = run_view(tmp_path, xvfb_env, events, frames=12, args=[*SIZE, str(tmp_path / "quad.obj")], name="quad")
    trace = {f: np.asarray(p) for f, p in state["camera_trace"]}
    (pick,) = state["picks"]
    point = np.asarray(pick["point"])
    assert abs(point[2]) < 1e-3 and 0.2 < point[0] < 1.0 and abs(point[1]) < 0.3  # on the quad, right of its centre
    np.testing.assert_allclose(trace[5], trace[3], atol=1e-6)  # the pivot turns the camera, it does not move it
    assert np.linalg.norm(trace[8] - trace[5]) > 1e-3  # F moved it to frame the quad
    np.testing.assert_allclose(trace[10], trace[9], atol=1e-6)  # C: the view does not jump
    assert state["camera_mode"] == "fly"
    np.testing.assert_allclose(state["orbit"]["target"], [0.0, 0.0, 0.0], atol=1e-4)  # F centred the quad
    front = np.asarray(state["camera"]["target"]) - state["camera"]["position"]
    to_centre = -np.asarray(state["camera"]["position"])
    assert np.dot(front, to_centre) / np.linalg.norm(to_centre) == pytest.approx(1.0, abs=1e-4)


def test_a_saved_scene_renders_as_the_viewer_showed_it_and_reopens_in_the_same_pose(tmp_path, xvfb_env):

    from PIL import Image
    from test_viewer import gui_click

    events = gui_click(4, "Lights/gizmos") + [key(10, "W"), key(16, "W", down=False)]  # no gizmos; fly forward
    events += [key(18, "SPACE"), {"frame": 19, "type": "mouse_move", "widget": "Compare/save path"}, click(20), click(21, press=False),
               key(22, "SPACE", down=False)]
    frame = 24
    for char in "saved scene.toml":
        events += [key(frame, "SPACE"), {"frame": frame, "type": "char", "char": " "}, key(frame, "SPACE", down=False)] if char == " " \
            else [{"frame": frame, "type": "char", "char": char}]
        frame += 1
    events += [key(frame + 1, "ENTER"), key(frame + 2, "ENTER", down=False)]
    stderr: list[str] = []
    shown, image = run_view(tmp_path, xvfb_env, events, frames=frame + 6, args=["--size", "1280x720"], name="shown", stderr=stderr)
    saved = tmp_path / "saved scene.toml"
    assert f"scene saved: {saved.resolve()}" in stderr[0] and saved.is_file()
    assert shown["camera_mode"] == "fly" and shown["gizmos_drawn"] == 0
    # bumptool render of the saved file, at the 3D view's size, gives the viewer's pixels there
    x, y, w, h = shown["view_rect"]
    out = tmp_path / "rendered.png"
    result = run_bumptool(["render", str(saved), "--size", f"{w}x{h}", "--out", str(out)], timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    rendered = np.asarray(Image.open(out).convert("RGB")).astype(np.int16)
    view = image[720 - (y + h) : 720 - y, x : x + w].astype(np.int16)
    keep = np.ones((h, w), bool)
    for px, py, pw, ph, _ in shown["panels"].values():  # the overlay and notices float over the view
        keep[max(0, int(py) - 2) : int(py + ph) + 2, max(0, int(px) - x - 2) : max(0, int(px + pw) - x + 2)] = False
    assert keep.mean() > 0.6
    diff = np.abs(view - rendered).max(axis=2)[keep]
    assert diff.max() <= 4 and (diff > 0).mean() < 0.005, (diff.max(), (diff > 0).mean())  # a few rounding-level pixels
    assert (np.abs(view - view[0, 0]).max(axis=2)[keep] > 10).mean() > 0.02  # and there is a scene in it
    # the pose and mode come back with the file
    reopened, _ = run_view(tmp_path, xvfb_env, frames=2, args=["--size", "1280x720", "--hide-gui", str(saved)], name="reopened")
    assert reopened["camera_mode"] == "fly"
    np.testing.assert_allclose(reopened["camera"]["position"], shown["camera"]["position"], atol=1e-6)
    assert reopened["camera"]["yaw"] == pytest.approx(shown["camera"]["yaw"]) and reopened["objects"] == shown["objects"]
