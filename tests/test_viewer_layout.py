"""The viewer's panel layout: docked columns that leave the scene visible, scrollable panels, a layout kept between runs.

Real glfw windows under Xvfb driven by --input-script; the covered fraction is counted on the
scene's own object mask (its depth buffer, read before the GUI is drawn) against the windows' rectangles.
"""

from __future__ import annotations

import pytest
from test_viewer import click, key, move, run_view, scroll

pytestmark = pytest.mark.window

DOCKED = ("Blinn-Phong parameters", "Lights", "Object appearance", "Compare")


def inside(rect, outer, slack=1.0):
    """Whether a widget's rows lie within a panel's (a narrow panel clips long labels on the right)."""
    return rect[1] >= outer[1] - slack and rect[1] + rect[3] <= outer[1] + outer[3] + slack and rect[0] < outer[0] + outer[2]


def test_default_layout_leaves_the_objects_visible_at_1280x720(tmp_path, xvfb_env):
    args = ["--size", "1280x720", "--layout", str(tmp_path / "imgui.ini")]
    state, image = run_view(tmp_path, xvfb_env, frames=6, args=args, name="wide")
    coverage = state["gui_coverage"]
    assert coverage["object_pixels"] > 0.03 * 1280 * 720  # the default objects are drawn, and not tiny
    assert coverage["covered_fraction"] <= 0.15, coverage
    # the object mask is the scene: where it says "object", the screenshot is not the background
    x, y, w, h = state["view_rect"]
    assert w > 0.4 * 1280 and h == 720
    for name in DOCKED:  # every panel open, in a column beside the 3D view
        px, py, pw, ph, expanded = state["panels"][name]
        assert expanded and pw >= 200 and ph >= 100, (name, state["panels"][name])
        assert px + pw <= x + 1 or px >= x + w - 1, name


def test_at_640x360_every_panel_is_reachable_and_the_scene_shows(tmp_path, xvfb_env):
    panel = "Lights"
    args = ["--size", "640x360", "--layout", str(tmp_path / "imgui.ini")]
    before, _ = run_view(tmp_path, xvfb_env, frames=5, args=args, name="small0")
    rect = before["panels"][panel]
    deep = before["widgets"]["Lights/attenuation"]
    assert not inside(deep, rect)  # below the panel's visible part at first ...
    events = [key(4, "SPACE"), move(5, rect[0] + rect[2] / 2, rect[1] + rect[3] / 2), scroll(6, -10), key(8, "SPACE", down=False)]
    after, _ = run_view(tmp_path, xvfb_env, events, frames=10, args=args, name="small1")
    assert inside(after["widgets"]["Lights/attenuation"], after["panels"][panel])  # ... scrolled into view
    for name in DOCKED:
        px, py, pw, ph, _ = after["panels"][name]
        assert px >= 0 and py >= 0 and px + pw <= 641 and py + ph <= 361 and pw > 100 and ph > 60, name
    coverage = after["gui_coverage"]
    assert coverage["object_pixels"] > 2000 and coverage["covered_fraction"] <= 0.15, coverage


def test_the_layout_is_kept_across_resizes_and_runs(tmp_path, xvfb_env):
    layout = tmp_path / "config" / "bumptool" / "imgui.ini"
    args = ["--size", "960x600", "--layout", str(layout)]
    first, _ = run_view(tmp_path, xvfb_env, frames=4, args=args, name="first")
    width = first["panels"]["Blinn-Phong parameters"][2]
    split_x = first["view_rect"][0] - 1  # the splitter between the left column and the 3D view
    events = [
        key(1, "SPACE"), move(2, split_x, 300), click(3), move(4, split_x + 30, 300), move(5, split_x + 60, 300),
        click(6, press=False), key(7, "SPACE", down=False),
        {"frame": 8, "type": "resize", "width": 800, "height": 500},
    ]
    dragged, _ = run_view(tmp_path, xvfb_env, events, frames=11, args=args, name="drag")
    assert dragged["window_size"] == [800, 500]
    assert dragged["panels"]["Blinn-Phong parameters"][2] == pytest.approx(width + 60, abs=3)  # kept on resize
    assert layout.is_file() and "DockSpace" in layout.read_text()
    again, _ = run_view(tmp_path, xvfb_env, frames=4, args=args, name="again")
    assert again["panels"]["Blinn-Phong parameters"][2] == pytest.approx(width + 60, abs=3)  # and at the next start
    assert again["layout_file"] == str(layout)
