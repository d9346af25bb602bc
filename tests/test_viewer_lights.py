"""Lights that show bump mapping off: in view at the start, new ones apart, a headlight, an orbiting light, gizmos dragged on screen.

Real glfw windows under Xvfb driven by --input-script; assertions on --dump-state and on pixels.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from test_viewer import click, gui_click, key, move, object_means, run_view

pytestmark = pytest.mark.window

SIZE = ["--size", "640x400"]


def in_rect(point, rect, margin=0.0):
    x, y, w, h = rect
    return x + margin <= point[0] <= x + w - margin and margin <= point[1] - (400 - y - h) <= h - margin


def test_lights_in_view_apart_headlight_and_orbit(tmp_path, xvfb_env):
    events = [key(3, "F12")] + gui_click(4, "Lights/headlight") + [key(10, "F12"), key(11, "SPACE")]
    for k in range(6):  # six new lights, one click each
        events += [{"frame": 12 + 3 * k, "type": "mouse_move", "widget": "Lights/Add light"}, click(13 + 3 * k), click(14 + 3 * k, press=False)]
    events += [key(31, "SPACE", down=False)] + gui_click(33, "Lights/orbit light")
    state, _ = run_view(tmp_path, xvfb_env, events, frames=60, args=SIZE, name="lights")
    assert state["script_misses"] == [] and state["headlight"] is True
    lights = np.array([light["position"] for light in state["lights"]])
    assert len(lights) == 8 and state["gizmos_drawn"] == 8  # the headlight has no gizmo
    pairwise = np.linalg.norm(lights[:, None] - lights[None], axis=2)[np.triu_indices(8, 1)]
    assert pairwise.min() > 0.5, pairwise.min()  # none on top of another
    for screen in state["light_screen"][:2]:  # the default lights start in view
        assert screen is not None and in_rect(screen, state["view_rect"], margin=4), (screen, state["view_rect"])
    # the headlight brightens what the camera sees
    before, after = (np.asarray(Image.open(p).convert("RGB")) for p in state["screenshots"])
    a, b = object_means(after, before, state)
    assert a > b + 5.0, (a, b)
    # the orbit: the selected light turns round the vertical axis through the scene's centre, 45 deg/s
    assert state["orbit_light"] == {"on": True, "speed": 45.0}
    trace = [(f, np.asarray(p)) for f, i, p in state["light_trace"] if i == 7 and f >= 45]
    assert len(trace) >= 10
    ys = [p[1] for _, p in trace]
    assert max(ys) - min(ys) < 1e-5
    # the points lie on a circle: fit its centre, then the angle between frames is 45 / 60 degrees
    xz = np.array([[p[0], p[2]] for _, p in trace])
    design = np.c_[2 * xz, np.ones(len(xz))]
    cx, cz, _ = np.linalg.lstsq(design, (xz ** 2).sum(axis=1), rcond=None)[0]
    radii = np.linalg.norm(xz - [cx, cz], axis=1)
    assert radii.std() < 1e-4 * radii.mean()
    angles = np.unwrap(np.arctan2(xz[:, 0] - cx, xz[:, 1] - cz))
    np.testing.assert_allclose(np.degrees(np.diff(angles)), 45.0 / 60.0, atol=1e-3)


def test_dragging_a_gizmo_moves_its_light_on_screen(tmp_path, xvfb_env):
    args = [*SIZE, "--hide-gui"]
    start, _ = run_view(tmp_path, xvfb_env, frames=2, args=args, name="start")
    x, y = start["light_screen"][1]
    events = [key(1, "SPACE"), move(2, x, y), click(3), move(4, x + 20, y + 10), move(5, x + 40, y + 20), click(6, press=False), key(7, "SPACE", down=False)]
    moved, _ = run_view(tmp_path, xvfb_env, events, frames=9, args=args, name="drag")
    assert moved["selected_light"] == 1
    np.testing.assert_allclose(moved["light_screen"][1], [x + 40, y + 20], atol=1.0)  # it followed the pointer
    assert moved["lights"][0] == start["lights"][0]  # the other light stayed
    assert moved["camera"] == start["camera"]  # GUI_mode: the drag did not reach the camera
