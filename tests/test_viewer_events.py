"""The viewer's input-script parser and move-mode controls: pure Python, no window."""

from __future__ import annotations

import numpy as np
import pytest

from bumptool.errors import InputError
from bumptool.render.camera import Camera
from bumptool.viewer import events as ev
from bumptool.viewer.controls import FlyControls, camera_state, light_step


def test_key_codes_match_glfw():
    import glfw

    for name, code in ev.KEY_CODES.items():
        assert getattr(glfw, "KEY_" + name) == code, name
    assert ev.key_code("page_up") == glfw.KEY_PAGE_UP
    assert ev.key_code("KEY_F12") == glfw.KEY_F12


def test_parse_script_orders_by_frame_and_keeps_file_order_within_a_frame():
    text = "\n".join(
        [
            '{"frame": 12, "type": "mouse_button", "button": "left", "action": "press"}',
            "# a comment",
            "",
            '{"frame": 10, "type": "key_down", "key": "SPACE"}',
            '{"frame": 12, "type": "mouse_move", "x": 400, "y": 300}',
            '{"frame": 13, "type": "scroll", "dy": -2}',
            '{"frame": 14, "type": "resize", "width": 0, "height": 0}',
            '{"frame": 15, "type": "key_up", "key": "SPACE"}',
        ]
    )
    script = ev.parse_script(text)
    assert len(script) == 6
    assert script.last_frame == 15
    assert script.pop(11) == []
    (space,) = script.pop(10)
    assert space.type == "key_down" and space.key == 32 and space.press
    press, move = script.pop(12)
    assert press.type == "mouse_button" and press.button == 0 and press.press
    assert (move.x, move.y) == (400.0, 300.0)
    assert script.pop(12) == []  # each event is handed out once
    (scroll,) = script.pop(13)
    assert (scroll.x, scroll.y) == (0.0, -2.0)
    (resize,) = script.pop(14)
    assert (resize.x, resize.y) == (0.0, 0.0)


@pytest.mark.parametrize(
    "line, problem",
    [
        ('{"frame": -1, "type": "key_down", "key": "W"}', "'frame'"),
        ('{"frame": 1.5, "type": "key_down", "key": "W"}', "'frame'"),
        ('{"frame": 1, "type": "jump"}', "'type'"),
        ('{"frame": 1, "type": "key_down", "key": "KEY_NOPE"}', "unknown key"),
        ('{"frame": 1, "type": "mouse_move", "x": "a", "y": 1}', "'x'"),
        ('{"frame": 1, "type": "mouse_button", "button": "left", "action": "hold"}', "'action'"),
        ('{"frame": 1, "type": "resize", "width": -3, "height": 2}', "'width'"),
        ('{"frame": 1, "type": "wipe", "position": 1.5}', "'position'"),
        ('{"frame": 1, "type": "drop", "paths": []}', "'paths'"),
        ('{"frame": 1, "type": "drop", "paths": "a.png"}', "'paths'"),
        ('[1, 2]', "JSON object"),
        ('{"frame": 1,', "not valid JSON"),
    ],
)
def test_bad_script_lines_name_the_line(tmp_path, line, problem):
    path = tmp_path / "bad.jsonl"
    path.write_text('{"frame": 0, "type": "key_down", "key": "W"}\n' + line + "\n")
    with pytest.raises(InputError) as info:
        ev.load_script(path)
    assert "line 2" in str(info.value) and problem in str(info.value)
    assert info.value.path == path


def test_missing_script_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        ev.load_script(tmp_path / "nope.jsonl")


def test_fly_controls_look():
    camera = Camera.looking_at((0.0, 0.0, 0.0), (1.0, 1.0, 0.0))
    assert camera.yaw == pytest.approx(90.0) and camera.pitch == pytest.approx(45.0)
    controls = FlyControls(sensitivity=0.1)
    controls.look(camera, 100.0, 0.0)  # mouse right turns right
    assert camera.yaw == pytest.approx(100.0)
    controls.look(camera, 0.0, 10_000.0)  # mouse down looks down, clamped short of the pole
    assert camera.pitch == -89.0


def test_fly_controls_move_and_zoom():
    camera = Camera.looking_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0))
    controls = FlyControls(speed=2.0, zoom_step=2.0)
    controls.fly(camera, 1.0, 0.0, 0.0, 0.5)  # W for half a second
    np.testing.assert_allclose(camera.position, [0.0, 0.0, 4.0], atol=1e-12)
    controls.fly(camera, 0.0, 1.0, 1.0, 1.0)  # D + E
    np.testing.assert_allclose(camera.position, [2.0, 2.0, 4.0], atol=1e-12)
    controls.zoom(camera, 1.0)
    assert camera.fov == pytest.approx(43.0)
    controls.zoom(camera, -1000.0)
    assert camera.fov == 90.0
    state = camera_state(camera)
    np.testing.assert_allclose(state["target"], [2.0, 2.0, 3.0], atol=1e-6)


def test_light_step_is_camera_relative_and_horizontal():
    camera = Camera.looking_at((0.0, 3.0, 5.0), (0.0, 0.0, 0.0))  # looking down and along -Z
    np.testing.assert_allclose(light_step(camera, 1.0, 0.0, 0.0, 2.0), [2.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(light_step(camera, 0.0, 1.0, 0.0, 2.0), [0.0, 0.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(light_step(camera, 0.0, 0.0, -1.0, 2.0), [0.0, -2.0, 0.0], atol=1e-12)


def test_uv_seams_of_a_split_quad():
    from bumptool.viewer.seams import uv_seam_edges

    positions = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0], [1, 1, 0]], float)
    faces = np.array([[0, 1, 2], [4, 2, 3]])  # vertices 4 and 2 repeat 0 and 2's positions
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0], [1, 1]], float)
    assert uv_seam_edges(positions, faces, uvs).shape == (0, 2, 3)  # same UVs: no seam
    split = uvs.copy()
    split[4] = [0.5, 0.0]  # the second triangle maps the shared corner elsewhere
    faces_split = np.array([[0, 1, 2], [4, 5, 3]])
    edges = uv_seam_edges(positions, faces_split, split)
    assert edges.shape == (1, 2, 3)
    assert {tuple(p) for p in edges[0]} == {(0.0, 0.0, 0.0), (1.0, 1.0, 0.0)}


def test_uv_seams_of_the_uv_sphere_are_its_meridian_and_poles():
    from bumptool.preprocess.primitives import uv_sphere
    from bumptool.viewer.seams import uv_seam_edges

    mesh = uv_sphere(rings=8, segments=16)
    edges = uv_seam_edges(mesh.positions, mesh.faces, mesh.uvs)
    at_pole = (np.abs(np.abs(edges[:, :, 1]) - 1.0) < 1e-6).any(axis=1)
    assert at_pole.sum() == 2 * 16  # every pole triangle has its own pole UV
    meridian = edges[~at_pole]
    assert len(meridian) == 8 - 2  # the u = 0 / u = 1 cut, one edge per ring gap
    np.testing.assert_allclose(meridian[:, :, 0], 0.0, atol=1e-6)
    assert (meridian[:, :, 2] < 0).all()


@pytest.mark.parametrize("count, cols, rows", [(2, 2, 1), (3, 3, 1), (4, 2, 2), (5, 3, 2), (6, 3, 2)])
def test_compare_grid_tiles_the_window(count, cols, rows):
    from bumptool.viewer.overlays import compare_grid

    cells = compare_grid(count, 1279, 719)
    assert len(cells) == count
    assert len({c[0] for c in cells}) == cols and len({c[1] for c in cells}) == rows
    first = cells[0]
    assert first[0] == 0 and first[1] + first[3] == 719  # the first cell is the top-left one
    covered = np.zeros((719, 1279), int)
    for x, y, w, h in cells:
        assert abs(w - 1279 / cols) <= 1 and abs(h - 719 / rows) <= 1
        covered[y : y + h, x : x + w] += 1
    assert covered.max() == 1  # no overlap
    if count == cols * rows:
        assert covered.min() == 1  # and no gap when the grid is full


def test_param_helpers_group_and_clamp():
    from bumptool.render.technique import Param
    from bumptool.viewer.widgets import clamp_value, grouped

    params = [
        Param("a", "float", 0.5, min=0.0, max=1.0, group="Relief"),
        Param("b", "int", 3, min=1, max=8),
        Param("c", "bool", True, group="Relief"),
        Param("d", "choice", "x", choices=("x", "y"), group="Other"),
    ]
    groups = grouped(params)
    assert [g for g, _ in groups] == ["", "Relief", "Other"]
    assert [p.name for p in groups[1][1]] == ["a", "c"]
    assert clamp_value(params[0], 7.0) == 1.0 and clamp_value(params[0], -1.0) == 0.0
    assert clamp_value(params[1], 9.6) == 8 and isinstance(clamp_value(params[1], 2.4), int)
    assert clamp_value(params[2], False) is False


def test_parsing_stops_at_the_first_event_past_exit_after():
    lines = [
        '{"frame": 2, "type": "key_down", "key": "W"}',
        '{"frame": 0, "type": "key_down", "key": "A"}',
        '{"frame": 5, "type": "key_down", "key": "S"}',  # at --exit-after 5: reading ends here
        "not JSON, never parsed",
        '{"frame": 1, "type": "key_down", "key": "D"}',
    ]
    script = ev.parse_script("\n".join(lines), stop_frame=5)
    assert [(e.frame, ev.KEY_NAMES[e.key]) for e in script.events] == [(0, "A"), (2, "W")]
    with pytest.raises(ValueError, match="line 4: not valid JSON"):
        ev.parse_script("\n".join(lines))


def test_script_event_and_line_limits(tmp_path):
    path = tmp_path / "many.jsonl"
    path.write_text("".join(f'{{"frame": {f}, "type": "scroll", "dy": 1}}\n' for f in range(6)))
    assert len(ev.load_script(path, max_events=6)) == 6
    with pytest.raises(InputError, match="line 6: more than 5 events"):
        ev.load_script(path, max_events=5)
    assert len(ev.load_script(path, stop_frame=3, max_events=5)) == 3
    long = tmp_path / "long.jsonl"
    long.write_text('{"frame": 0, "type": "scroll", "dy": 1}\n' + " " * (ev.MAX_LINE_BYTES + 1) + "\n")
    with pytest.raises(InputError, match="line 2: longer than 65,536 bytes"):
        ev.load_script(long)
    (tmp_path / "empty.jsonl").write_bytes(b"")
    assert len(ev.load_script(tmp_path / "empty.jsonl")) == 0  # an empty script is fine
    (tmp_path / "latin1.jsonl").write_bytes(b'{"frame": 0, "type": "scroll"}\n# caf\xe9\n')
    with pytest.raises(InputError, match="line 2: is not UTF-8"):
        ev.load_script(tmp_path / "latin1.jsonl")


def test_a_fifo_script_is_refused_without_waiting_for_a_writer(tmp_path):
    import os

    fifo = tmp_path / "events.fifo"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match=r"is not a regular file \(a FIFO\)"):
        ev.load_script(fifo)


def test_window_sizes_clamp_to_the_size_limit():
    assert ev.clamp_window_size(32768, 32768) == (ev.MAX_WINDOW_SIDE, ev.MAX_WINDOW_SIDE)
    assert ev.clamp_window_size(20000, 300) == (16384, 300)
    assert ev.clamp_window_size(640, 360, limit=512) == (512, 360)
    assert ev.clamp_window_size(0, 500) == (0, 0)  # minimise


def test_a_missing_gpu_timing_is_not_summed_or_formatted_as_a_number():
    from bumptool.viewer.widgets import ms_text, total_ms

    assert total_ms([1.5, 2.25]) == 3.75 and total_ms([]) == 0.0
    assert total_ms([1.5, None]) is None  # a saturated timer query: the sum is unknown
    assert ms_text(None) == "n/a" and ms_text(3.14159) == "3.1 ms" and ms_text(3.14159, 2) == "3.14 ms"


def test_wipe_and_drop_events_parse():
    script = ev.parse_script(
        '{"frame": 3, "type": "wipe", "position": 0.25}\n{"frame": 4, "type": "drop", "paths": ["a b.png", "m.glb"]}'
    )
    (wipe,) = script.pop(3)
    (drop,) = script.pop(4)
    assert wipe.type == "wipe" and wipe.x == 0.25
    assert drop.type == "drop" and drop.paths == ("a b.png", "m.glb")


def test_compare_cell_camera_keeps_the_frames_horizontal_view():
    import math

    from bumptool.viewer.compare import cell_camera

    camera = Camera.looking_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), fov=40.0)
    narrow = cell_camera(camera, 16 / 9, 16 / 27)  # a third of the width
    half_h = math.tan(math.radians(camera.fov) / 2) * 16 / 9
    assert math.tan(math.radians(narrow.fov) / 2) * 16 / 27 == pytest.approx(half_h)
    assert narrow.position == camera.position and narrow.yaw == camera.yaw
    assert cell_camera(camera, 16 / 9, 2.5).fov == camera.fov  # a wider cell keeps the camera
    assert cell_camera(camera, 16 / 9, 0.01).fov == 150.0  # capped


def test_labels_are_placed_clear_of_obstacles():
    from bumptool.viewer.compare import label_candidates, place_label

    cell = (0.0, 0.0, 200.0, 100.0)
    size = (60.0, 16.0)
    first = place_label(label_candidates(cell, size), size, [], cell)
    assert first == (70.0, 100.0 - 16.0 - 6.0)  # bottom centre when nothing is in the way
    panel = (50.0, 60.0, 150.0, 40.0)  # covers the bottom centre and bottom right
    x, y = place_label(label_candidates(cell, size), size, [panel], cell)
    assert not (x < 200 and 50 < x + 60 and y < 100 and 60 < y + 16)
    assert place_label(label_candidates(cell, size), size, [cell], cell) is None
    assert place_label(label_candidates(cell, (300.0, 16.0)), (300.0, 16.0), [], cell) is None  # too wide


def test_flicker_toggles_between_the_last_two_assignments():
    from bumptool.viewer.compare import Flicker

    flicker = Flicker()
    assert flicker.toggle() == {}
    assert flicker.assign(["a", "b", "c"], [0, 1, 2], "x") == {0: "x", 1: "x", 2: "x"}
    assert flicker.toggle() == {0: "a", 1: "b", 2: "c"}
    assert flicker.toggle() == {0: "x", 1: "x", 2: "x"}


def test_dropped_files_are_sorted_by_kind_and_map_role():
    from bumptool.viewer.files import kind_of, texture_role

    assert [kind_of(p) for p in ("s.TOML", "m.glb", "m.obj", "t.PNG", "x.txt")] == [
        "scene", "mesh", "mesh", "image", "unknown"
    ]
    assert texture_role("bricks_normal.png") == "normal" and texture_role("Rock-NRM.jpg") == "normal"
    assert texture_role("wall height.png") == "height" and texture_role("disp_4k.tif") == "height"
    assert texture_role("albedo.png") == "diffuse" and texture_role("normalized.png") == "diffuse"


def test_int_values_land_on_their_step():
    from bumptool.render.technique import Param
    from bumptool.viewer.widgets import clamp_value

    layers = Param("layers", "int", 8, min=4, max=62, step=4)
    assert [clamp_value(layers, v) for v in (4, 5, 6, 9, 61, 62, 100)] == [4, 4, 8, 8, 60, 60, 60]
    assert clamp_value(Param("n", "int", 3, min=1, max=8, step=1), 5.4) == 5  # step 1: plain rounding


def test_every_debug_view_and_lighting_constant_is_explained():
    from bumptool.render.scene import LIGHTING_PARAMS
    from bumptool.render.technique import DEBUG_VIEWS
    from bumptool.viewer.legends import DEBUG_LEGENDS, LIGHTING_HELP, legend
    from bumptool.viewer.scene_view import SEAMS_VIEW

    assert set(DEBUG_VIEWS) | {SEAMS_VIEW} == set(DEBUG_LEGENDS)
    assert {p.name for p in LIGHTING_PARAMS} == set(LIGHTING_HELP)
    assert legend("pom_layers")[1] and not legend("tangent")[1]
    assert legend("a_future_view") == ("a future view", False)


def test_layout_columns_and_file(monkeypatch, tmp_path):
    from bumptool.viewer.layout import MAX_SHARE, MIN_COLUMN, column_ratio, default_layout_file

    assert column_ratio(0.2, 1280) == pytest.approx(256 / 1280)
    assert column_ratio(0.2, 640) * 640 == pytest.approx(MAX_SHARE * 640)  # 3D view keeps >= 40 %
    assert column_ratio(0.1, 1280) * 1280 == pytest.approx(MIN_COLUMN)
    assert column_ratio(0.1, 2560, scale=2.0) * 2560 == pytest.approx(2 * MIN_COLUMN)  # a high-DPI monitor
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert default_layout_file() == tmp_path / "bumptool" / "imgui.ini"
