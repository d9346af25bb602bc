"""`bumptool view` in a real glfw window under Xvfb, driven by --input-script, --screenshot, --dump-state."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_contract import run_bumptool
from PIL import Image

pytestmark = pytest.mark.window

SIZE = (960, 600)


def run_view(
    tmp_path: Path, env: dict, events=(), frames: int = 8, args=(), name: str = "run", timeout=300, stderr=None
):
    """Run the viewer in a subprocess; return (state dict, screenshot as (H, W, 3) uint8).
    ``stderr``: a list that gets the run's stderr appended."""
    script = tmp_path / f"{name}.jsonl"
    script.write_text("".join(json.dumps(e) + "\n" for e in events))
    shot, state = tmp_path / f"{name}.png", tmp_path / f"{name}.json"
    command = [
        sys.executable, "-m", "bumptool", "view",
        "--size", f"{SIZE[0]}x{SIZE[1]}", "--fps-cap", "0",
        "--exit-after", str(frames), "--input-script", str(script),
        "--screenshot", str(shot), "--dump-state", str(state),
        "--screenshot-dir", str(tmp_path), *args,
    ]
    # forked from a server that has imported the viewer (tests/cli_contract.py; its `view` flavour)
    result = run_bumptool(command[3:], cwd=tmp_path, env=env, timeout=timeout, flavour="view")
    assert result.returncode == 0, result.stderr[-3000:]
    if stderr is not None:
        stderr.append(result.stderr)
    data = json.loads(state.read_text())
    assert data["gl_errors"] == [], data["gl_errors"]
    return data, np.asarray(Image.open(shot).convert("RGB"))


def key(frame, name, down=True):
    return {"frame": frame, "type": "key_down" if down else "key_up", "key": name}


def move(frame, x, y):
    return {"frame": frame, "type": "mouse_move", "x": x, "y": y}


def scroll(frame, dy):
    return {"frame": frame, "type": "scroll", "dy": dy}


def click(frame, button="left", press=True):
    return {"frame": frame, "type": "mouse_button", "button": button, "action": "press" if press else "release"}


def region(image, rect):
    x, y, w, h = (int(round(v)) for v in rect[:4])
    return image[y : y + h, x : x + w].astype(np.float64)


def scene_diff(a, b, *states):
    """Mean absolute difference of two screenshots over the pixels no panel of ``states`` covers."""
    keep = scene_area(np.ones(a.shape[:2] + (1,)), *states)[..., 0] > 0
    return float(np.abs(a.astype(np.float64) - b.astype(np.float64))[keep].mean())


def object_means(a, b, *states):
    """Mean brightness of two screenshots over the object pixels no panel covers: pixels of ``b``
    (the reference) that differ from its background by more than 10."""
    keep = scene_area(np.ones(a.shape[:2] + (1,)), *states)[..., 0] > 0
    background = np.median(b[keep].reshape(-1, 3), axis=0)
    objects = keep & (np.abs(b.astype(np.float64) - background).max(axis=2) > 10)
    return float(a[objects].mean()), float(b[objects].mean())


def scene_area(image, *states):
    """The image with every GUI panel of every given state blacked out: what the scene contributes.

    Pass all the states whose images will be compared, so the same pixels are masked in each.
    """
    out = image.astype(np.float64).copy()
    for state in states:
        for rect in state["panels"].values():
            x, y, w, h = (int(round(v)) for v in rect[:4])
            out[max(0, y - 2) : y + h + 2, max(0, x - 2) : x + w + 2] = 0
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("viewer")


@pytest.fixture(scope="module")
def baseline(run_dir, xvfb_env):
    """The default scene, no input, 8 frames: the reference state, layout and image."""
    return run_view(run_dir, xvfb_env, [], name="baseline")


@pytest.fixture(scope="module")
def gui_run(run_dir, xvfb_env):
    """SPACE held from frame 1 (released at 6, held again at 7), the mouse moved in GUI_mode, F12."""
    events = [
        key(1, "SPACE"), move(2, 480, 300), move(3, 560, 360), key(4, "F12"), scroll(4, 3),
        key(5, "W"), key(6, "W", down=False),
        key(6, "SPACE", down=False), key(7, "SPACE"),
    ]
    return run_view(run_dir, xvfb_env, events, frames=9, name="gui")


def test_no_display_is_one_clear_error(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = run_bumptool(["view", "--exit-after", "1"], env=env, timeout=60, cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0] and "bumptool render" in lines[0]
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(
    "args, problem",
    [
        (["--input-script", "{tmp}/bad.jsonl"], "bad.jsonl: line 2: unknown key 'HYPER'"),
        (["--input-script", "{tmp}/missing.jsonl"], "missing.jsonl: no such file"),
        (["--screenshot", "{tmp}/no/such/folder/x.png"], "folder: the output folder does not exist"),
        (["--dump-state", "{tmp}"], "the output path is a directory"),
        (["{tmp}/missing.toml"], "missing.toml: no such file"),
        (["--technique", "nope"], "unknown technique 'nope'"),
    ],
)
def test_bad_viewer_inputs_fail_before_any_window(tmp_path, args, problem):
    (tmp_path / "bad.jsonl").write_text('{"frame": 0, "type": "key_down", "key": "W"}\n{"frame": 1, "type": "key_down", "key": "HYPER"}\n')
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    command = ["view", "--exit-after", "1", *(a.replace("{tmp}", str(tmp_path)) for a in args)]
    result = run_bumptool(command, env=env, timeout=60, cwd=tmp_path)
    assert result.returncode == 2
    assert problem in result.stderr and "no display" not in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_window_opens_with_the_three_panels(baseline):
    state, image = baseline
    assert state["frames"] == 8 and state["mode"] == "move_mode"
    assert state["window_size"] == list(SIZE)
    assert state["gl_version"] >= [4, 1]
    assert image.shape == (SIZE[1], SIZE[0], 3)
    names = ("Blinn-Phong parameters", "Object appearance", "Lights")
    assert set(names) <= set(state["panels"])
    background = np.median(scene_area(image, state)[image.shape[0] // 2 :, :], axis=(0, 1))
    for name in names:
        x, y, w, h, expanded = state["panels"][name]
        assert expanded and w > 200 and h > 100, (name, state["panels"][name])
        assert 0 <= x and x + w <= SIZE[0] + 1 and 0 <= y
        # the panel is drawn: its pixels differ from the scene around it
        pixels = region(image, (x, y, w, min(h, 120, SIZE[1] - y)))  # title bar and first rows (docked panels fill their column)
        assert np.abs(pixels.mean(axis=(0, 1)) - background).max() > 10, name
    rects = [state["panels"][n] for n in names]
    for i in range(3):
        for j in range(i + 1, 3):
            a, b = rects[i], rects[j]
            overlap_x = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
            overlap_y = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
            assert overlap_x <= 0 or overlap_y <= 0, (names[i], names[j])
    # what the panels hold comes from the declarations: lighting constants, technique params, lights
    widgets = state["widgets"]
    for name in ("ambient", "diffuse", "specular", "shininess"):
        assert f"Blinn-Phong parameters/{name}" in widgets
    technique = state["objects"][0]["technique"]
    assert technique in state["techniques"]
    for param in state["objects"][0]["params"]:
        assert f"Object appearance/{param}" in widgets
    for label in ("Add light", "Remove light", "colour", "intensity", "position", "attenuation"):
        assert f"Lights/{label}" in widgets
    # the scene is drawn (not just the background) and its draw is timed
    assert scene_area(image, state).std() > 10
    assert state["primitives"] > 1000 and state["gpu_ms"] > 0
    assert len(state["overlay_facts"]) == len(state["objects"])


def test_holding_space_switches_mode(gui_run):
    state, _ = gui_run
    assert state["mode_history"] == [[0, "move_mode"], [1, "GUI_mode"], [6, "move_mode"], [7, "GUI_mode"]]
    assert state["mode"] == "GUI_mode"


def test_mouse_turns_the_camera_in_move_mode_only(run_dir, xvfb_env, baseline, gui_run):
    still, still_image = baseline
    turned, turned_image = run_view(
        run_dir, xvfb_env, [move(2, 480, 300), move(3, 640, 360), scroll(4, 2)], name="turned"
    )
    gui_state, gui_image = gui_run
    assert turned["camera"]["yaw"] != pytest.approx(still["camera"]["yaw"])
    assert turned["camera"]["pitch"] < still["camera"]["pitch"]  # mouse down looks down
    assert turned["camera"]["fov"] < still["camera"]["fov"]  # the wheel zooms in move_mode
    assert gui_state["camera"] == still["camera"]  # GUI_mode: no turn, no zoom, no W
    states = (still, turned, gui_state)
    moved = scene_diff(turned_image, still_image, *states)
    unmoved = scene_diff(gui_image, still_image, *states)
    assert moved > 2.0 and unmoved < 0.05, (moved, unmoved)


def test_f12_writes_a_png(run_dir, gui_run):
    state, _ = gui_run
    (written,) = state["screenshots"]
    shot = Image.open(written)
    assert shot.format == "PNG" and shot.size == SIZE
    assert Path(written).parent == run_dir
    assert np.asarray(shot.convert("RGB")).std() > 10


def test_keys_move_the_camera_r_resets_it_f1_shows_help(run_dir, xvfb_env, baseline):
    home = baseline[0]["camera"]
    events = [key(1, "W"), key(4, "W", down=False), key(6, "R"), key(6, "F1")]
    state, _ = run_view(run_dir, xvfb_env, events, name="wr")
    assert state["show_help"] is True and "Key help" not in baseline[0]["panels"]
    x, y, w, h, _ = state["panels"]["Key help"]
    assert w > 200 and h > 150
    trace = dict((f, np.asarray(p)) for f, p in state["camera_trace"])
    moved = trace[5] - np.asarray(home["position"])
    front = np.asarray(home["target"]) - np.asarray(home["position"])
    assert float(moved @ front) > 0.05  # forward, along the view direction
    assert np.linalg.norm(np.cross(moved, front)) < 1e-4 * np.linalg.norm(moved)
    assert state["camera"] == home


SETTLED = 4  # auto-sized panels take a few frames to reach their places; click after that


def gui_click(frame, widget, fx=0.5, fy=0.5):
    """Events: hold SPACE, move onto a widget (by name, at fractions of its frame), press, release, let go."""
    return [
        key(frame, "SPACE"),
        {"frame": frame + 1, "type": "mouse_move", "widget": widget, "fx": fx, "fy": fy},
        click(frame + 2),
        click(frame + 3, press=False),
        key(frame + 4, "SPACE", down=False),
    ]


def test_a_gui_slider_changes_the_image(run_dir, xvfb_env, baseline):
    before, before_image = baseline
    events = gui_click(SETTLED, "Blinn-Phong parameters/ambient", fx=0.95)
    after, after_image = run_view(run_dir, xvfb_env, events, frames=SETTLED + 7, name="slider")
    assert after["script_misses"] == []
    assert after["lighting"]["ambient"] > before["lighting"]["ambient"] + 0.3
    assert after["camera"] == before["camera"]  # the click did not reach the camera
    a, b = object_means(after_image, before_image, after, before)
    assert a > b + 10.0, (a, b)


def test_adding_a_light_adds_a_gizmo_and_brightens_the_scene(run_dir, xvfb_env, baseline):
    before, before_image = baseline
    events = gui_click(SETTLED, "Lights/Add light")
    after, after_image = run_view(run_dir, xvfb_env, events, frames=SETTLED + 7, name="light")
    assert after["script_misses"] == []
    assert len(after["lights"]) == len(before["lights"]) + 1
    assert after["selected_light"] == len(after["lights"]) - 1
    assert after["gizmos_drawn"] == before["gizmos_drawn"] + 1
    a, b = object_means(after_image, before_image, after, before)
    assert a > b + 5.0, (a, b)
    # the new light's gizmo: a small disc in the light's colour where the light projects
    x, y = after["light_screen"][-1]
    patch = after_image[int(y) - 2 : int(y) + 3, int(x) - 2 : int(x) + 3].astype(float)
    old_patch = before_image[int(y) - 2 : int(y) + 3, int(x) - 2 : int(x) + 3].astype(float)
    assert patch.mean() > 200 and np.abs(patch - old_patch).mean() > 20


def test_compare_mode_shows_distinct_viewports(run_dir, xvfb_env):
    state, image = run_view(run_dir, xvfb_env, frames=4, args=["--compare"], name="compare")
    assert state["compare"] is True
    techniques = state["compare_techniques"]
    assert 2 <= len(techniques) <= 6 and len(set(techniques)) == len(techniques)
    stats = state["viewports"]
    assert [v["technique"] for v in stats] == techniques
    assert all(v["primitives"] > 0 and not v["errors"] for v in stats)
    height, width = image.shape[:2]
    cells = []
    for v in stats:
        x, y, w, h = v["rect"]  # GL pixels, origin bottom-left
        cells.append(image[height - (y + h) : height - y, x : x + w].astype(np.float64))
    for i in range(len(cells)):
        assert cells[i].std() > 5
        for j in range(i + 1, len(cells)):
            h = min(cells[i].shape[0], cells[j].shape[0])
            w = min(cells[i].shape[1], cells[j].shape[1])
            assert np.abs(cells[i][:h, :w] - cells[j][:h, :w]).mean() > 1.0, (techniques[i], techniques[j])


def test_resizing_and_minimising_never_error(run_dir, xvfb_env):
    events = [
        {"frame": 2, "type": "resize", "width": 400, "height": 300},
        {"frame": 4, "type": "resize", "width": 0, "height": 0},
        {"frame": 5, "type": "mouse_move", "x": 10, "y": 10},
        {"frame": 7, "type": "resize", "width": 640, "height": 400},
    ]
    state, image = run_view(run_dir, xvfb_env, events, frames=9, args=["--compare"], name="resize")
    assert state["window_size"] == [640, 400]
    assert image.shape == (400, 640, 3)
    assert state["minimised_frames"] == 3  # frames 4, 5 and 6 drew nothing


FIXTURE_PLUGIN = """
from pathlib import Path

from bumptool import hookimpl
from bumptool.render.technique import Param, Technique
from bumptool.resources import shaders_dir

HERE = Path(__file__).parent


@hookimpl
def register_techniques(register):
    basic = shaders_dir() / "techniques" / "basic"
    register(Technique(
        name="future_gl", label="Future GL", description="needs a newer OpenGL than any here",
        shader_dir=basic, fragment="basic.frag", min_gl=460, order=900,
        params=(Param("glow", "float", 0.5, min=0.0, max=1.0, step=0.01, label="Glow"),),
    ))
    register(Technique(
        name="broken_shader", label="Broken shader", description="its fragment stage does not compile",
        shader_dir=HERE, vertex="broken.vert", fragment="broken.frag", order=901,
    ))
"""


def install_fixture_plugin(folder: Path) -> Path:
    """A third-party plugin the way pip installs one: a module and a dist-info with its entry point."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "viewer_fixture_plugin.py").write_text(FIXTURE_PLUGIN)
    (folder / "broken.vert").write_text('#version 410 core\n#include "lib/vertex.glsl"\nvoid main() { surface_vertex(); }\n')
    (folder / "broken.frag").write_text("#version 410 core\nout vec4 f_color;\nvoid main() { f_color = vec4(1.0) + ; }\n")
    info = folder / "viewer_fixture-1.0.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: viewer-fixture\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[bumptool]\nviewer_fixture = viewer_fixture_plugin\n")
    return folder


def test_techniques_that_cannot_run_are_greyed_out_with_the_reason(run_dir, xvfb_env):
    env = dict(xvfb_env)
    env["PYTHONPATH"] = str(install_fixture_plugin(run_dir / "plugins"))
    events = [
        key(1, "SPACE"),
        {"frame": SETTLED + 1, "type": "mouse_move", "widget": "Object appearance/technique"},
        click(SETTLED + 2), click(SETTLED + 3, press=False),
        # try to pick the one that needs a newer GL: nothing happens
        {"frame": SETTLED + 5, "type": "mouse_move", "widget": "Object appearance/technique:future_gl"},
        click(SETTLED + 6), click(SETTLED + 7, press=False),
    ]
    state, image = run_view(run_dir, env, events, frames=SETTLED + 9, name="plugins")
    status = state["technique_status"]
    assert status["future_gl"][0] is False and "needs OpenGL 4.6" in status["future_gl"][1]
    assert status["broken_shader"][0] is False and "compile" in status["broken_shader"][1]
    assert "broken.frag" in status["broken_shader"][1]  # the error names the file
    for name in ("basic", "normal", "parallax"):
        assert status[name] == [True, ""]
    assert state["objects"][0]["technique"] != "future_gl"
    # greyed out: the disabled entries' text is dimmer than an enabled entry's
    widgets = state["widgets"]

    def brightest(widget):
        x, y, w, h = widgets[f"Object appearance/technique:{widget}"][:4]
        return region(image, (x, y, w, h)).max(axis=2).max()

    assert brightest("basic") > 200
    assert brightest("future_gl") < brightest("basic") - 60
    assert brightest("broken_shader") < brightest("basic") - 60


def test_debug_views_and_uv_seams(run_dir, xvfb_env, baseline):
    before, before_image = baseline
    views = ["tangent", "handedness", "uv_seams"]
    # pick the sphere, frame it (F), orbit (C) half way round to face its seam meridian (at -z),
    # then each view in turn through the debug-view combo, F12 after each
    events = gui_click(SETTLED, "Object appearance/object") + gui_click(SETTLED + 6, "Object appearance/object:sphere")
    events += [key(SETTLED + 11, "F"), key(SETTLED + 11, "C"), move(SETTLED + 12, 100, 300), click(SETTLED + 13),
               move(SETTLED + 14, 700, 300), click(SETTLED + 15, press=False)]
    frame = SETTLED + 18
    for view in views:
        events += gui_click(frame, "Object appearance/debug view")
        events += gui_click(frame + 6, f"Object appearance/debug view:{view}")
        events.append(key(frame + 13, "F12"))
        frame += 14
    state, _ = run_view(run_dir, xvfb_env, events, frames=frame + 1, name="debug")
    assert state["script_misses"] == []
    assert state["selected_object"] == 1 and state["objects"][1]["debug_view"] == "uv_seams"
    assert len(state["screenshots"]) == len(views)
    images = {view: np.asarray(Image.open(path).convert("RGB")) for view, path in zip(views, state["screenshots"])}
    for view, image in images.items():
        assert scene_diff(image, before_image, state, before) > 1.0, view
    assert scene_diff(images["tangent"], images["handedness"], state) > 1.0
    # the seams view is the UV checker plus red seam lines: more pure-red pixels than the lit scene
    def red(image):
        return int(((image[..., 0] > 200) & (image[..., 1] < 80) & (image[..., 2] < 80)).sum())

    seams, lit = scene_area(images["uv_seams"], state, before), scene_area(before_image, state, before)
    assert red(seams) > red(lit) + 20, (red(seams), red(lit))


GUI_ACTIONS = [
    ["Lights/Add light"],
    ["Lights/Remove light"],
    ["Lights/gizmos"],
    ["Blinn-Phong parameters/ambient"],
    ["Blinn-Phong parameters/shininess"],
    ["Compare/compare mode"],
    ["Object appearance/technique", "Object appearance/technique:displacement"],
    ["Object appearance/technique", "Object appearance/technique:basic"],
    ["Object appearance/technique", "Object appearance/technique:parallax"],
    ["Object appearance/repetitions"],
    ["Lights/light 1"],
]


def soak_events(frames: int, seed: int = 7):
    """Random input for every frame (keys held and released, mouse moves, clicks, scrolls,
    resizes, minimising) and, every 150 frames, clicks on named GUI widgets at the base size."""
    rng = np.random.default_rng(seed)
    keys = ["W", "A", "S", "D", "Q", "E", "LEFT", "RIGHT", "UP", "DOWN", "PAGE_UP", "PAGE_DOWN", "R", "F1"]
    held: set[str] = set()
    out = []
    base = (640, 400)
    size = base
    # Warm-up tour: compare mode draws every technique once (programs compiled, tessellation
    # buffers and textures made), so growth measured after warm-up is a leak, not a first use.
    out += gui_click(10, "Compare/compare mode")
    out += gui_click(40, "Compare/compare mode")
    frame = 50
    while frame < frames - 60:
        if frame % 150 == 0:  # a GUI burst: back to the base size, then click through widgets
            for name in sorted(held):
                out.append(key(frame, name, down=False))
            held.clear()
            out.append({"frame": frame, "type": "resize", "width": base[0], "height": base[1]})
            size = base
            frame += 5  # let the panels settle into their places
            for widget in GUI_ACTIONS[int(rng.integers(len(GUI_ACTIONS)))]:
                out += gui_click(frame, widget, fx=float(rng.uniform(0.1, 0.9)))
                frame += 6
            continue
        roll = rng.random()
        if roll < 0.15:
            name = str(rng.choice(keys + ["SPACE"]))
            out.append(key(frame, name, down=name not in held))
            held ^= {name}
        elif roll < 0.55:
            out.append(move(frame, float(rng.uniform(0, size[0])), float(rng.uniform(0, size[1]))))
        elif roll < 0.65:
            out.append(click(frame, str(rng.choice(["left", "right"])), press=bool(rng.random() < 0.5)))
        elif roll < 0.72:
            out.append({"frame": frame, "type": "scroll", "dy": float(rng.choice([-1, 1]))})
        elif roll < 0.735:
            if rng.random() < 0.1:
                out.append({"frame": frame, "type": "resize", "width": 0, "height": 0})
            else:
                size = (int(rng.integers(120, 480)), int(rng.integers(90, 360)))
                out.append({"frame": frame, "type": "resize", "width": size[0], "height": size[1]})
        frame += 1
    out.append({"frame": frames - 50, "type": "resize", "width": base[0], "height": base[1]})
    return out


@pytest.mark.slow
def test_soak_random_input_leaks_nothing(tmp_path, xvfb_env):
    frames = 1200
    events = soak_events(frames)
    state, image = run_view(
        tmp_path, xvfb_env, events, frames=frames, args=["--size", "640x400"], name="soak", timeout=600
    )
    assert state["frames"] == frames and state["gl_errors"] == []
    assert image.shape == (400, 640, 3)
    # the GUI was really driven: most widget clicks found their widget
    clicks = sum(1 for e in events if e.get("widget"))
    assert len(state["script_misses"]) < clicks / 4, state["script_misses"]
    samples = dict((f, rss) for f, rss in state["rss_samples"])
    warm = samples[400]
    final = samples[max(samples)]
    assert max(samples) >= frames - 100
    # RSS holds within about 1 MB of 325 MB from frame 100 on here; 2 % over the 700 frames
    # after warm-up catches a leak of ~9 KB a frame, as 5 % over 1700 frames did.
    assert final < warm * 1.02, (warm, final, state["rss_samples"])
