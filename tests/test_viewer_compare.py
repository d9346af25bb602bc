"""Comparing techniques in the viewer: the A/B wipe, flicker keys, compare cells that frame their content, labels.

Real glfw windows under Xvfb, driven by --input-script; assertions on --dump-state and on pixels.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_contract import run_bumptool
from test_viewer import click, key, move, run_view

pytestmark = pytest.mark.window

SMALL = ["--size", "320x240", "--hide-gui"]


def test_wipe_halves_are_the_two_techniques_full_renders(tmp_path, xvfb_env):
    # the divider: set by a script event, then dragged in GUI_mode from 80 % to x = 100 px
    events = [
        {"frame": 1, "type": "wipe", "position": 0.8},
        key(2, "SPACE"), move(3, 256, 120), click(4), move(5, 100, 120), click(6, press=False),
        key(7, "SPACE", down=False),
    ]
    wiped, image = run_view(tmp_path, xvfb_env, events, frames=9, args=[*SMALL, "--wipe", "basic,parallax"], name="wipe")
    left, left_image = run_view(tmp_path, xvfb_env, frames=3, args=[*SMALL, "--technique", "basic"], name="basic")
    right, right_image = run_view(tmp_path, xvfb_env, frames=3, args=[*SMALL, "--technique", "parallax"], name="pom")
    assert wiped["wipe"]["left"] == "basic" and wiped["wipe"]["right"] == "parallax"
    assert wiped["gui_hidden"] is True and wiped["panels"] == {}  # --hide-gui: no panel, no overlay
    assert wiped["wipe"]["position"] == pytest.approx(100 / 320)
    split = wiped["wipe"]["split_px"]
    assert split == 100
    assert [v["technique"] for v in wiped["viewports"]] == ["basic", "parallax"]
    assert wiped["camera"] == left["camera"] == right["camera"]
    a, b, w = (im.astype(np.int16) for im in (left_image, right_image, image))
    # each side is exactly what its technique draws there on its own ...
    assert np.abs(w[:, :split] - a[:, :split]).max() <= 1
    assert np.abs(w[:, split:] - b[:, split:]).max() <= 1
    # ... and the two techniques differ on both sides (so the check above could fail)
    differs = np.abs(a - b).max(axis=2) > 10
    assert differs[:, :split].sum() > 100 and differs[:, split:].sum() > 100, (differs[:, :split].sum(), differs[:, split:].sum())


def test_wipe_needs_two_known_techniques(tmp_path):
    for value, problem in (("basic", "--wipe: expected two technique names A,B"), ("basic,nope", "--wipe: unknown technique 'nope'")):
        result = run_bumptool(["view", "--wipe", value, "--exit-after", "1"], timeout=60, cwd=tmp_path)
        assert result.returncode == 2 and problem in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr


def test_number_keys_switch_techniques_and_t_toggles_back(tmp_path, xvfb_env):
    # 1: the selected object (the plane) -> the 1st technique; Shift+5: every object -> the 5th; T: back
    events = [key(1, "1"), key(2, "LEFT_SHIFT"), key(3, "5"), key(4, "LEFT_SHIFT", down=False), key(5, "T")]
    events.append(key(5, "H"))  # and the GUI hidden by --hide-gui comes back
    state, _ = run_view(tmp_path, xvfb_env, events, frames=7, args=SMALL, name="flicker")
    assert state["gui_hidden"] is False and {"Lights", "Stats"} <= set(state["panels"])
    from bumptool.render.scene import default_scene

    names = list(state["techniques"])
    original = [o.technique for o in default_scene().objects]
    assert names[0] != original[0] and names[4] not in original  # each switch changes something
    final = [o["technique"] for o in state["objects"]]
    assert final == [names[0], *original[1:]]
    assert state["flicker"]["before"] == {str(i): names[4] for i in range(len(final))}
    assert state["flicker"]["after"] == {str(i): t for i, t in enumerate(final)}


def background_columns(cell):
    """How many of the cell's outermost pixel columns (left and right) are plain background."""
    bg = cell[0, 0].astype(np.int16)
    plain = np.abs(cell.astype(np.int16) - bg).max(axis=2).max(axis=0) <= 2
    return int(plain[:3].all()) + int(plain[-3:].all())


def test_compare_cells_frame_the_whole_view_and_keep_clear_of_the_overlay(tmp_path, xvfb_env):
    args = ["--size", "480x240", "--compare-techniques", "basic,normal,parallax", "--hide-gui"]
    state, image = run_view(tmp_path, xvfb_env, frames=3, args=args, name="cells")
    height = image.shape[0]
    for v in state["viewports"]:
        x, y, w, h = v["rect"]
        assert (w, h) == (160, 240)
        cell = image[height - (y + h) : height - y, x : x + w]
        # nothing of the scene touches the cell's left or right edge: the plane is not cropped
        assert background_columns(cell) == 2, v["technique"]
        assert (np.abs(cell.astype(np.int16) - cell[0, 0]).max(axis=2) > 10).mean() > 0.01  # the scene is in it
    # with the GUI: labels clear of the panels and of each other, cells below the stats overlay
    shown, _ = run_view(tmp_path, xvfb_env, frames=6, args=["--size", "640x360", "--compare"], name="cells_gui")
    panels = {k: v[:4] for k, v in shown["panels"].items()}
    stats_bottom = panels["Stats"][1] + panels["Stats"][3]
    for v in shown["viewports"]:
        x, y, w, h = v["rect"]
        assert 360 - (y + h) >= stats_bottom  # GL y up: the cell's top edge lies below the overlay
    labels = [lab["rect"] for lab in shown["labels"] if not lab["hidden"]]
    assert labels

    def overlap(a, b):
        return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]

    for i, rect in enumerate(labels):
        assert not any(overlap(rect, p) for p in panels.values()), rect
        assert not any(overlap(rect, other) for other in labels[i + 1 :])


def test_input_traps_text_field_spaces_escape_and_f12_confirms(tmp_path, xvfb_env):
    from PIL import Image
    from test_viewer import SETTLED

    (tmp_path / "my maps").mkdir()
    Image.new("RGB", (8, 8), (255, 0, 0)).save(tmp_path / "my maps" / "red.png")  # a plain red diffuse map
    field = {"type": "mouse_move", "widget": "Object appearance/file path"}

    def into_field(frame):
        # hold SPACE, click into the path field, let go of SPACE: the field keeps GUI_mode
        return [key(frame, "SPACE"), {**field, "frame": frame + 1}, click(frame + 2), click(frame + 3, press=False),
                key(frame + 4, "SPACE", down=False)]

    def typed(frame, text):
        out = []
        for char in text:
            if char == " ":  # as a keyboard sends it: the key, its character, the key up
                out += [key(frame, "SPACE"), {"frame": frame, "type": "char", "char": " "}, key(frame, "SPACE", down=False)]
            else:
                out.append({"frame": frame, "type": "char", "char": char})
            frame += 1
        return out

    t = SETTLED
    events = into_field(t) + typed(t + 6, "my maps/red.png") + [key(t + 22, "ENTER"), key(t + 23, "ENTER", down=False)]
    t += 26  # the texture is loaded; GUI_mode ends with the field
    events += into_field(t) + typed(t + 6, "xyz") + [key(t + 10, "ESCAPE"), key(t + 11, "ESCAPE", down=False)]
    events += [key(t + 14, "F12"), key(t + 18, "ESCAPE")]  # the first ESCAPE left the field; this one quits
    stderr: list[str] = []
    state, image = run_view(tmp_path, xvfb_env, events, frames=t + 40, name="traps", stderr=stderr)
    assert state["script_misses"] == []
    assert state["frames"] == t + 19  # ran past the ESCAPE in the field, stopped at the second one
    assert state["objects"][0]["textures"]["diffuse"] == "my maps/red.png"
    history = [frame for frame, mode in state["mode_history"]]
    modes = dict(state["mode_history"])
    # SPACE went up at SETTLED + 4, but GUI_mode lasted until ENTER left the field
    assert modes[SETTLED] == "GUI_mode" and min(f for f in history if f > SETTLED) >= SETTLED + 22
    assert state["mode"] == "move_mode" and state["typing"] is False
    assert "xyz" not in json.dumps(state)  # ESCAPE dropped the edit
    (written,) = state["screenshots"]
    assert f"screenshot saved: {Path(written).resolve()}" in stderr[0]
    assert any(n.startswith("screenshot saved: ") for n in state["notices"])
    red = (image[..., 0] > 120) & (image[..., 1] < 40) & (image[..., 2] < 40)
    assert red.sum() > 500  # the plane shows the red map


QUAD_OBJ = """v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""


def test_files_open_from_the_file_dialog_and_by_dropping(tmp_path, xvfb_env):
    from PIL import Image
    from test_viewer import SETTLED, gui_click

    (tmp_path / "quad.obj").write_text(QUAD_OBJ)
    Image.new("RGB", (8, 8), (255, 0, 0)).save(tmp_path / "red diffuse.png")
    # portable-file-dialogs runs zenity on Linux: a stand-in that answers with the mesh
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "zenity").write_text(f"#!/bin/sh\necho \"$@\" > {tmp_path}/dialog-args\necho {tmp_path}/quad.obj\n")
    (bin_dir / "zenity").chmod(0o755)
    env = dict(xvfb_env, PATH=f"{bin_dir}:{xvfb_env['PATH']}")
    events = gui_click(SETTLED, "Object appearance/open")
    t = SETTLED + 12
    events += [
        {"frame": t, "type": "drop", "paths": [str(tmp_path / "red diffuse.png"), "notes.txt", "missing.obj"]},
    ]
    stderr: list[str] = []
    state, image = run_view(tmp_path, env, events, frames=t + 3, name="files", stderr=stderr)
    assert state["script_misses"] == [] and state["file_dialog"] == "zenity"
    assert "--file-selection" in (tmp_path / "dialog-args").read_text()
    assert [o["name"] for o in state["objects"]] == ["quad"]
    assert state["objects"][0]["textures"]["diffuse"] == str(tmp_path / "red diffuse.png")
    lines = stderr[0].splitlines()
    assert f"opened {tmp_path / 'quad.obj'}" in lines
    assert any(line.startswith("cannot open notes.txt: not a scene") for line in lines)
    assert any(line.startswith("cannot open missing.obj: no such file") for line in lines), lines
    red = (image[..., 0] > 120) & (image[..., 1] < 40) & (image[..., 2] < 40)
    assert red.mean() > 0.05  # the quad, with the dropped map, fills a good part of the view


def test_a_heat_map_debug_view_gets_a_legend_with_its_colours(tmp_path, xvfb_env):
    from test_viewer import SETTLED, gui_click

    events = gui_click(SETTLED, "Object appearance/debug view") + gui_click(SETTLED + 6, "Object appearance/debug view:pom_layers")
    state, image = run_view(tmp_path, xvfb_env, events, frames=SETTLED + 14, args=["--size", "1280x720"], name="legend")
    assert state["script_misses"] == [] and state["objects"][0]["debug_view"] == "pom_layers"
    x, y, w, h, _ = state["widgets"]["Object appearance/legend"]
    bar = image[int(y) + 2 : int(y) + 6, int(x) : int(x + w)].astype(int)
    left, right = bar[:, 2].mean(axis=0), bar[:, -3].mean(axis=0)
    assert left[2] > 180 and left[0] < 80, left  # blue: fewest layers
    assert right[0] > 180 and right[2] < 80, right  # red: most


def test_the_frame_time_plot_has_a_line_per_compared_technique(tmp_path, xvfb_env):
    from test_viewer import SETTLED, scroll

    args = ["--size", "1280x720", "--compare-techniques", "basic,normal"]
    t = SETTLED
    events = [  # scroll the Compare panel down to its last section, open it
        key(t, "SPACE"), move(t + 1, 1100, 600), scroll(t + 2, -20),
        {"frame": t + 4, "type": "mouse_move", "widget": "Compare/frame times"}, click(t + 5), click(t + 6, press=False),
        move(t + 7, 1100, 600), scroll(t + 8, -20), key(t + 10, "SPACE", down=False),
    ]
    state, image = run_view(tmp_path, xvfb_env, events, frames=t + 14, args=args, name="plot")
    assert state["script_misses"] == []
    assert list(state["timing_lines"]) == ["frame ms", "GPU basic", "GPU normal"]
    assert all(n >= SETTLED for n in state["timing_lines"].values())
    x, y, w, h, _ = state["widgets"]["Compare/frame plot"]
    assert w > 150 and h > 100
    r, g, b = np.moveaxis(image[int(y) : int(y + h), int(x) : int(x + w)].astype(int), -1, 0)
    # implot's 2nd and 3rd default colours (orange, green): each technique's line runs across
    # the plot (its samples fill the auto-fitted x axis), while its legend swatch is ~10 columns
    # wide. Counting columns, not pixels, does not depend on how flat the timings were; a fifth
    # of the width (six swatches) leaves room for the green line hiding the orange where the two
    # times agree (190 and 218 of 315 columns in one run here, 103 and 169 in one under load).
    orange, green = (r > b + 80) & (r > g + 20), (g > r + 40) & (g > b + 40)
    spans = int(orange.any(axis=0).sum()), int(green.any(axis=0).sum())
    assert min(spans) > w / 5, (spans, w)
