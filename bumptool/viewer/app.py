"""The interactive viewer: main loop, move_mode / GUI_mode event routing, screenshots, state dumps.

Every input — a real glfw callback (routed by :class:`bumptool.viewer.window.GlfwWindow`) or a
scripted event from ``--input-script`` — goes through the ``on_*`` handlers of :class:`Viewer`,
which route it either to the camera and lights (move_mode, the default) or to Dear ImGui
(GUI_mode, while SPACE is held). The two never both get an event. Which key does what is
:mod:`bumptool.viewer.keys`.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bumptool.viewer import events as ev
from bumptool.viewer import keys
from bumptool.viewer.controls import light_step

MOVE_MODE = "move_mode"
GUI_MODE = "GUI_mode"
TITLE = "bumptool"
DOUBLE_CLICK_S = 0.35
TIMING_SAMPLES = 240  # frames in the frame-time plot


@dataclass
class ViewerOptions:
    """What ``bumptool view`` was asked to do; see the CLI help for each option."""

    scene: Path | None = None
    width: int = 1280
    height: int = 720
    fps_cap: int = 480
    vsync: bool = False
    exit_after: int | None = None
    screenshot: Path | None = None
    input_script: Path | None = None
    dump_state: Path | None = None
    screenshot_dir: Path = field(default_factory=lambda: Path("."))
    technique: str | None = None
    compare: list[str] | None = None
    fixed_dt: float | None = None
    show_help: bool = False
    force: bool = False  # --force: --screenshot and --dump-state may replace existing files
    relief: tuple[float, float | None] | None = None  # --relief DEPTH[,MIDLEVEL] for every object
    preset: str | None = None  # --preset NAME (bumptool.render.scene.PRESETS)
    shading: str | None = None  # --shading NAME for every object (bumptool.render.scene.SHADING_MODELS)
    textures: dict[str, Path] = field(default_factory=dict)  # --texture ROLE=PATH for every object
    normal_convention: str | None = None  # of the --texture normal map
    wipe: tuple[str, str] | None = None  # --wipe A,B: start with the A/B wipe between these two
    hide_gui: bool = False  # --hide-gui: start with every panel and overlay hidden (H shows them)
    layout_file: Path | None = None  # imgui.ini: where the panel layout is kept between runs (None: not kept)
    watch: bool = True  # hot reload: watch the shader files and recompile on change (--no-watch: off)


def _rss_bytes() -> int | None:
    """Resident set size of this process, from /proc (None where there is no /proc)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as handle:
            return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return None


def _check_outputs(options: ViewerOptions, inputs: list[Path]) -> None:
    """Fail before the window opens, not after the last frame, when an output cannot be written:
    a missing folder, a directory, one of the inputs, an existing file without ``--force``, a
    screenshot that is not ``.png``, or both outputs on one path."""
    from bumptool.errors import OutputError
    from bumptool.fileio import check_output_path
    from bumptool.render.commands import check_out_path

    if options.screenshot is not None:
        check_out_path(Path(options.screenshot), inputs, options.force)
    if options.dump_state is not None:
        path = Path(options.dump_state)
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise OutputError("the output folder does not exist", folder)
        check_output_path(path, inputs, options.force)
        if options.screenshot is not None and os.path.abspath(path) == os.path.abspath(options.screenshot):
            raise OutputError("is both the --screenshot and the --dump-state output; choose two paths", path)
    if not Path(options.screenshot_dir).is_dir():
        raise OutputError("the screenshot folder does not exist", options.screenshot_dir)


class Viewer:
    """One viewer session; :meth:`run` drives the loop until Esc, close or ``exit_after`` frames."""

    def __init__(self, options: ViewerOptions):
        from imgui_bundle import imgui

        from bumptool.render.registry import default_registry
        from bumptool.viewer.scene_view import load_scene
        from bumptool.viewer.window import open_window

        self.options = options
        self.script = (
            ev.load_script(options.input_script, stop_frame=options.exit_after) if options.input_script else None
        )
        self._scene_data = load_scene(options, default_registry())  # file errors before any window
        from bumptool.render.commands import scene_inputs

        _check_outputs(options, scene_inputs(self._scene_data, options.scene, options.input_script))
        self.window = open_window(options.width, options.height, TITLE, vsync=options.vsync)
        try:
            self._setup(imgui)
        except BaseException:
            self.window.close()
            raise

    def _setup(self, imgui) -> None:
        options = self.options
        self.ctx = self.window.ctx
        self.imgui = imgui
        self._imgui_ctx = imgui.create_context()
        from imgui_bundle import implot

        self._implot_ctx = implot.create_context()  # the frame-time plot
        io = imgui.get_io()
        io.config_flags |= imgui.ConfigFlags_.docking_enable
        # The layout (docking, column widths, floating panels) lives in the user's config folder;
        # scripted runs use none unless --layout names one, so a replay never depends on the last run.
        self.layout_file = options.layout_file
        if self.layout_file is not None:
            try:
                Path(self.layout_file).parent.mkdir(parents=True, exist_ok=True)
            except OSError:
                self.layout_file = None
        io.set_ini_filename(str(self.layout_file) if self.layout_file is not None else None)
        style = imgui.get_style()
        style.set_color_(imgui.Col_.window_bg, imgui.ImVec4(0.06, 0.06, 0.07, 0.82))
        # a slim, half-transparent slider grab, so the value it sits on stays readable
        style.grab_min_size = 6.0
        grab = style.color_(imgui.Col_.slider_grab)
        style.set_color_(imgui.Col_.slider_grab, imgui.ImVec4(grab.x, grab.y, grab.z, 0.55))
        self.dpi_scale = self.window.content_scale()
        if self.dpi_scale > 1.0:  # a high-DPI monitor: bigger text and widgets
            style.scale_all_sizes(self.dpi_scale)
            io.font_global_scale = self.dpi_scale
        self.backend = self.window.imgui_renderer()
        self.window_size = self.window.window_size()
        self.fb_size = self.window.framebuffer_size()
        self.mode = MOVE_MODE
        self.frame_index = 0
        self.mode_history: deque[tuple[int, str]] = deque([(0, MOVE_MODE)], maxlen=50)
        self.should_close = False
        self.show_help = options.show_help
        self.held: set[int] = set()
        self.cursor: tuple[float, float] | None = None
        self.look_ref: tuple[float, float] | None = None
        self.gui_keys_down: set[int] = set()
        self.modifiers_down: set[int] = set()
        self.space_held = False
        self.dragged_light: int | None = None  # a light whose gizmo is being dragged (GUI_mode)
        self.buttons_down: set[int] = set()  # mouse buttons held in move_mode
        self._last_click: tuple[float, float, float] | None = None  # (clock, x, y) of the last left press
        self.pick_requests: list[tuple[float, float]] = []  # double-clicks waiting for the depth buffer
        self.picks: deque[dict] = deque(maxlen=20)  # what the last double-clicks found (for --dump-state)
        self.object_mask = None  # the last frame's surface pixels, read for --dump-state
        self.clock = 0.0  # seconds of (simulated, with --fixed-dt) time since the start
        self.screenshot_requests: list[Path | None] = []
        self.screenshots_written: list[str] = []
        self.gl_errors: list[dict] = []
        self.script_misses: deque[dict] = deque(maxlen=50)
        self.rss_samples: list[tuple[int, int]] = []
        self.fps = 0.0
        self.fps_history: deque[float] = deque(maxlen=200)
        self.camera_trace: deque[tuple[int, list[float]]] = deque(maxlen=100)
        self.light_trace: deque[tuple[int, int, list[float]]] = deque(maxlen=100)  # (frame, selected light, its position)
        self.cpu_history: deque[float] = deque(maxlen=300)
        self.timing_history: dict[str, deque[float]] = {}  # plot line -> its last TIMING_SAMPLES ms
        self.gpu_history: deque[float] = deque(maxlen=300)
        self.minimised_frames = 0
        self.title = TITLE
        self.cpu_ms = 0.0
        self._fps_window_start = time.perf_counter()
        self._fps_window_frames = 0
        self._next_deadline: float | None = None
        self._last_time: float | None = None
        self.panel_rects: dict[str, list[float]] = {}
        self.last_panel_rects: dict[str, list[float]] = {}
        self.widget_rects: dict[str, list[float]] = {}
        self.scene = self._make_scene()
        self.gui = self._make_gui()
        self.gui.scale = self.dpi_scale
        from bumptool.viewer.hot_reload import HotReload

        self.hot_reload = HotReload(self, options.watch)
        self.window.attach(self, user_input=self.script is None)
        self._set_cursor_mode()

    # ---------------------------------------------------------------- scene / gui
    def _make_scene(self):
        from bumptool.viewer.scene_view import SceneView

        return SceneView(self.ctx, self.options, self.window.gl_version, self._scene_data)

    def _make_gui(self):
        from bumptool.viewer.gui import Gui

        return Gui(self)

    # ---------------------------------------------------------------- input
    def apply_event(self, event: ev.InputEvent) -> None:
        """Feed one scripted event through the same handlers the glfw callbacks call."""
        if event.type in ("key_down", "key_up"):
            self.on_key(event.key, ev.PRESS if event.press else ev.RELEASE, 0)
        elif event.type == "mouse_move" and event.widget:
            rect = self.widget_rects.get(event.widget)
            if rect is None:
                self.script_misses.append({"frame": self.frame_index, "widget": event.widget})
                return
            # a widget scrolled out of its panel's visible part is scrolled into it first (the
            # panel scrolls this frame, the pointer goes where the widget will be)
            shift = self.gui.scroll_into_view(event.widget.split("/", 1)[0], rect[1], rect[1] + rect[3])
            self.on_cursor_pos(rect[0] + event.x * rect[4], rect[1] - shift + event.y * rect[3])
        elif event.type == "mouse_move":
            self.on_cursor_pos(event.x, event.y)
        elif event.type == "mouse_button":
            self.on_mouse_button(event.button, ev.PRESS if event.press else ev.RELEASE, 0)
        elif event.type == "scroll":
            self.on_scroll(event.x, event.y)
        elif event.type == "char":
            self.on_char(ord(event.char))
        elif event.type == "resize":
            self.resize(int(event.x), int(event.y))
        elif event.type == "drop":
            self.on_drop(list(event.paths))
        elif event.type == "wait_reload":
            if not self.hot_reload.wait_for_change(event.x):
                self.script_misses.append({"frame": self.frame_index, "wait_reload": "no shader change"})
        elif event.type == "wipe":
            if self.gui.comparison.wipe is None:
                self.script_misses.append({"frame": self.frame_index, "wipe": "the A/B wipe is off"})
            else:
                self.gui.comparison.wipe.set_position(event.x)

    # ---------------------------------------------------------------- handlers
    def _modifiers(self, key: int, action: int, mods: int) -> int:
        """``mods`` with the modifier keys held now (scripted key events carry no mods of their own)."""
        if key in ev.MODIFIER_BITS:
            if action == ev.RELEASE:
                self.modifiers_down.discard(key)
            else:
                self.modifiers_down.add(key)
        for held in self.modifiers_down:
            mods |= ev.MODIFIER_BITS[held]
        return mods

    def _viewer_key(self, key: int, action: int, mods: int) -> bool:
        """1-9 (Shift: all objects), T, H, C and F (Shift: all), in move_mode and in GUI_mode outside text fields."""
        if action != ev.PRESS or self.typing():
            return False
        techniques = [ev.KEY_CODES[name] for name in keys.TECHNIQUE_KEYS]
        if key in techniques:
            self.gui.comparison.flicker_to(
                self.scene, techniques.index(key) + 1, self.gui.selected_object, bool(mods & ev.MOD_SHIFT)
            )
            return True
        if key == ev.KEY_CODES[keys.FLICKER_TOGGLE]:
            self.gui.comparison.flicker_toggle(self.scene)
            return True
        if key == ev.KEY_CODES[keys.HIDE_GUI]:
            self.gui.hidden = not self.gui.hidden
            return True
        if key == ev.KEY_CODES[keys.CAMERA_MODE]:
            self.set_camera_mode("fly" if self.scene.camera_mode == "orbit" else "orbit")
            return True
        if key == ev.KEY_CODES[keys.FRAME]:
            fw, fh = self.fb_size
            self.scene.frame(None if mods & ev.MOD_SHIFT else self.gui.selected_object, self.view_aspect())
            return True
        return False

    def on_key(self, key: int, action: int, mods: int = 0) -> None:
        """A key event: SPACE switches mode; Esc/F1/F12 act in both modes; others go to one side only."""
        mods = self._modifiers(key, action, mods)
        if key == ev.KEY_CODES[keys.GUI_HOLD]:
            self.space_held = action != ev.RELEASE
            if self.typing():  # a space in the text field; GUI_mode stays until the field is left
                self._gui_key(key, action, mods)
            elif action == ev.PRESS:
                self.set_mode(GUI_MODE)
            elif action == ev.RELEASE:
                self.set_mode(MOVE_MODE)
            return
        if action == ev.PRESS and key == ev.KEY_CODES[keys.QUIT]:
            if self.typing():  # ESCAPE leaves the text field (ImGui drops the edit); it does not quit
                self._gui_key(key, action, mods)
            else:
                self.request_close()
            return
        if action == ev.PRESS and key == ev.KEY_CODES[keys.HELP]:
            self.show_help = not self.show_help
            return
        if action == ev.PRESS and key == ev.KEY_CODES[keys.RELOAD]:
            self.hot_reload.reload()
            return
        if action == ev.PRESS and key == ev.KEY_CODES[keys.SCREENSHOT]:
            self.screenshot_requests.append(None)
            return
        if self._viewer_key(key, action, mods):
            return
        if action == ev.RELEASE:
            self.held.discard(key)
        if self.mode == GUI_MODE:
            self._gui_key(key, action, mods)
            return
        if action == ev.PRESS:
            self.held.add(key)
            if key == ev.KEY_CODES[keys.RESET_CAMERA]:
                self.scene.reset_camera()

    def _gui_key(self, key: int, action: int, mods: int) -> None:
        if action == ev.PRESS:
            self.gui_keys_down.add(key)
        elif action == ev.RELEASE:
            self.gui_keys_down.discard(key)
        self.backend.keyboard_callback(self.window.handle, key, 0, action, mods)

    def _light_drag(self, action: int) -> bool:
        """GUI_mode: a press on a light's gizmo (not on a panel) grabs the light; True when the
        button event is the drag's."""
        if action == ev.RELEASE and self.dragged_light is not None:
            self.dragged_light = None
            return True
        if action != ev.PRESS or self.cursor is None or self.imgui.get_io().want_capture_mouse:
            return False
        ww, wh = self.window_size
        fw, fh = self.fb_size
        if not (ww and wh and fw and fh):
            return False
        index = self.scene.light_at(self.cursor[0] * fw / ww, self.cursor[1] * fh / wh)
        if index is None:
            return False
        self.dragged_light = self.scene.selected_light = index
        return True

    def save_scene(self, path) -> None:
        from bumptool.errors import BumptoolError

        try:
            notices = self.scene.save_scene(path)
        except BumptoolError as error:
            self.report(f"scene not saved: {error}")
            return
        self.report(f"scene saved: {Path(path).resolve()}")
        for notice in notices:
            self.report(f"notice: {notice}")

    def view_aspect(self) -> float:
        _, _, w, h = self.gui.overlays.view_rect()
        return w / h if w > 0 and h > 0 else 16 / 9

    def set_camera_mode(self, mode: str) -> None:
        self.scene.set_camera_mode(mode)
        self.buttons_down.clear()
        self.look_ref = self.cursor
        self._set_cursor_mode()

    def _object_mask(self):
        """(H, W) bool, top row first: the pixels the scene's surfaces cover (depth < 1), read
        after the scene is drawn and before the GUI is."""
        fw, fh = self.fb_size
        return self.scene.depth_image(fw, fh)[::-1] < 1.0

    def gui_coverage(self) -> dict[str, Any] | None:
        """How much of the scene's surfaces the GUI windows hide on the last frame: object pixels
        (from the depth buffer) and those under any panel or overlay, in total and per window."""
        mask = self.object_mask
        if mask is None:
            return None
        fh, fw = mask.shape
        ww, wh = self.window_size
        sx, sy = (fw / ww, fh / wh) if ww and wh else (1.0, 1.0)
        under = mask.copy()
        under[:] = False
        by_window = {}
        for name, rect in self.panel_rects.items():
            x0, y0 = max(0, int(rect[0] * sx)), max(0, int(rect[1] * sy))
            x1, y1 = min(fw, int((rect[0] + rect[2]) * sx)), min(fh, int((rect[1] + rect[3]) * sy))
            if x1 > x0 and y1 > y0:
                by_window[name] = int(mask[y0:y1, x0:x1].sum())
                under[y0:y1, x0:x1] = True
        total = int(mask.sum())
        covered = int((mask & under).sum())
        return {
            "object_pixels": total,
            "covered_pixels": covered,
            "covered_fraction": round(covered / total, 4) if total else 0.0,
            "by_window": by_window,
        }

    def _pick(self) -> None:
        """Double-clicks: the depth under each (read before the GUI is drawn) gives the orbit's new pivot."""
        fw, fh = self.fb_size
        ww, wh = self.window_size
        for x, y in self.pick_requests:
            px, py = int(x * fw / max(ww, 1)), int(y * fh / max(wh, 1))
            hit = None
            if 0 <= px < fw and 0 <= py < fh:
                depth = self.scene.depth_at(px, fh - 1 - py)  # the viewports' own depth buffers
                hit = self.scene.unproject(px + 0.5, py + 0.5, depth) if depth < 1.0 else None
            if hit is not None:
                self.scene.pivot_at(hit)
            self.picks.append({"frame": self.frame_index, "at": [x, y], "point": None if hit is None else [round(float(c), 6) for c in hit]})
        self.pick_requests.clear()

    def typing(self) -> bool:
        """A text field has the keyboard (GUI_mode): every key and character goes to it, SPACE and ESCAPE included."""
        return self.mode == GUI_MODE and bool(self.imgui.get_io().want_text_input or self.gui.text_field_active)

    def on_char(self, codepoint: int) -> None:
        # the character of the SPACE that holds GUI_mode is not typed; in a text field it is
        if self.mode == GUI_MODE and (codepoint != 32 or self.typing()):
            self.backend.char_callback(self.window.handle, codepoint)

    def on_cursor_pos(self, x: float, y: float) -> None:
        """Mouse look in move_mode (delta from the previous position); the GUI's pointer in GUI_mode."""
        previous, self.cursor = self.cursor, (float(x), float(y))
        if self.mode == GUI_MODE and self.dragged_light is not None and previous is not None:
            ww, wh = self.window_size
            fw, fh = self.fb_size
            sx, sy = (fw / ww, fh / wh) if ww and wh else (1.0, 1.0)
            self.scene.drag_light(self.dragged_light, (x - previous[0]) * sx, (y - previous[1]) * sy)
            return
        wipe = self.gui.comparison.wipe
        if self.mode == GUI_MODE and wipe is not None and wipe.dragging:
            if self.window_size[0]:
                vx, _, vw, _ = self.gui.overlays.view_rect()
                wipe.set_position((float(x) - vx) / vw if vw else 0.5)
            return
        if self.mode == GUI_MODE:
            self.imgui.get_io().add_mouse_pos_event(float(x), float(y))
            return
        if self.look_ref is not None:
            dx, dy = x - self.look_ref[0], y - self.look_ref[1]
            if (dx or dy) and self.scene.camera_mode == "fly":
                self.scene.look(dx, dy)
            elif dx or dy:
                self._orbit_drag(dx, dy)
        self.look_ref = (float(x), float(y))

    def _orbit_drag(self, dx: float, dy: float) -> None:
        """Orbit camera, move_mode: left-drag turns, Shift+left-drag or middle-drag pans."""
        left, middle = 0 in self.buttons_down, 2 in self.buttons_down
        if middle or (left and self.modifiers_down & ev.SHIFT_KEYS):
            self.scene.pan(dx, dy, self.window_size[1])
        elif left:
            self.scene.rotate(dx, dy)

    def on_mouse_button(self, button: int, action: int, mods: int = 0) -> None:
        if self.mode == GUI_MODE and button == 0 and self._light_drag(action):
            return
        wipe = self.gui.comparison.wipe
        if self.mode == GUI_MODE and wipe is not None and button == 0:
            if action == ev.RELEASE and wipe.dragging:
                wipe.dragging = False
                return
            over_gui = self.imgui.get_io().want_capture_mouse
            vx, _, vw, _ = self.gui.overlays.view_rect()
            if action == ev.PRESS and self.cursor and not over_gui and wipe.near_divider(self.cursor[0] - vx, vw):
                wipe.dragging = True  # the press grabs the divider; the panels never see it
                return
        if self.mode == GUI_MODE and 0 <= button < 5:
            self.imgui.get_io().add_mouse_button_event(button, action == ev.PRESS)
            return
        if action == ev.RELEASE:
            self.buttons_down.discard(button)
            return
        self.buttons_down.add(button)
        if button == 0 and self.cursor is not None and self.scene.camera_mode == "orbit":
            last, self._last_click = self._last_click, (self.clock, *self.cursor)
            if last is not None and self.clock - last[0] <= DOUBLE_CLICK_S and math.dist(last[1:], self.cursor) <= 4:
                self.pick_requests.append(self.cursor)  # orbit round the surface point under the cursor
                self._last_click = None

    def on_scroll(self, dx: float, dy: float) -> None:
        if self.mode == GUI_MODE:
            self.imgui.get_io().add_mouse_wheel_event(float(dx), float(dy))
        else:
            self.scene.zoom(float(dy))

    def on_drop(self, paths) -> None:
        """Files dropped on the window (or chosen in the file dialog): each is opened in turn."""
        for path in paths:
            self.open_path(path)

    def open_path(self, path) -> None:
        """A scene or mesh replaces what is shown; an image becomes a map of the selected object
        (normal/height by its name, else diffuse). Problems are reported, never fatal."""
        from bumptool.errors import BumptoolError
        from bumptool.viewer import files

        path = Path(path)
        kind = files.kind_of(path)
        if kind == "image":
            role = files.texture_role(path)
            index = self.gui.selected_object
            if not self.scene.object_names():
                self.report(f"cannot use {path}: the scene has no object for the {role} map")
                return
            try:
                self.scene.set_texture(index, role, str(path))
            except BumptoolError as error:
                self.report(f"cannot open {error}")
                return
            self.report(f"{path} is now the {role} map of {self.scene.object_names()[index]}")
            return
        if kind == "unknown":
            self.report(f"cannot open {path}: not a scene (.toml), mesh or image file")
            return
        try:
            self._replace_scene(path)
        except BumptoolError as error:
            self.report(f"cannot open {error}")
            return
        self.report(f"opened {path}")

    def _replace_scene(self, path: Path) -> None:
        from dataclasses import replace

        from bumptool.viewer.scene_view import SceneView, load_scene

        width, height = self.fb_size if self.fb_size[0] and self.fb_size[1] else (self.options.width, self.options.height)
        options = replace(self.options, scene=path, technique=None, width=width, height=height)
        data = load_scene(options, self.scene.registry)
        scene = SceneView(self.ctx, options, self.window.gl_version, data)
        self.scene.release()
        self.scene = self.gui.scene = scene
        self.gui.selected_object = 0
        self.gui.messages.clear()

    def on_window_size(self, width: int, height: int) -> None:
        size = (max(0, int(width)), max(0, int(height)))
        if size != self.window_size and size[0] > 0 and size[1] > 0:
            self.gui.relayout()
        self.window_size = size

    def on_framebuffer_size(self, width: int, height: int) -> None:
        self.fb_size = (max(0, int(width)), max(0, int(height)))

    def resize(self, width: int, height: int) -> None:
        """A scripted resize: 0 in either dimension minimises (the framebuffer becomes 0 x 0);
        each side is clamped to ``--size``'s limit and the GL viewport's maximum."""
        limit = min([ev.MAX_WINDOW_SIDE, *(int(v) for v in self.ctx.info.get("GL_MAX_VIEWPORT_DIMS", ()))])
        width, height = ev.clamp_window_size(width, height, limit)
        if width == 0 or height == 0:
            self.window.minimise()
            # A window manager may not honour iconify (Xvfb has none); report what a minimised
            # window reports, through the same handlers glfw calls.
            self.on_window_size(0, 0)
            self.on_framebuffer_size(0, 0)
            return
        self.window.set_size(width, height)
        self.on_window_size(*self.window.window_size())
        self.on_framebuffer_size(*self.window.framebuffer_size())

    def set_mode(self, mode: str) -> None:
        """Switch between move_mode and GUI_mode; the side that loses the input gets a clean release."""
        if mode == self.mode:
            return
        io = self.imgui.get_io()
        self.buttons_down.clear()
        if mode == GUI_MODE:
            self.held.clear()
            if self.cursor is not None:
                io.add_mouse_pos_event(*self.cursor)
        else:
            if self.gui.comparison.wipe is not None:
                self.gui.comparison.wipe.dragging = False
            for key in list(self.gui_keys_down):
                self.backend.keyboard_callback(self.window.handle, key, 0, ev.RELEASE, 0)
            self.gui_keys_down.clear()
            self.dragged_light = None
            for button in range(5):
                io.add_mouse_button_event(button, False)
            io.add_mouse_pos_event(-math.inf, -math.inf)
            self.look_ref = self.cursor
        self.mode = mode
        self.mode_history.append((self.frame_index, mode))
        self._set_cursor_mode()

    def _set_cursor_mode(self) -> None:
        # mouse look hides the cursor; the orbit camera is dragged with it
        self.window.capture_cursor(self.mode == MOVE_MODE and self.scene.camera_mode == "fly")

    def request_close(self) -> None:
        self.should_close = True

    # ---------------------------------------------------------------- per frame
    def _apply_held_keys(self, dt: float) -> None:
        if self.mode != MOVE_MODE or not self.held:
            return
        k = ev.KEY_CODES
        held = self.held

        def axes(pairs: tuple[tuple[str, str], ...]) -> list[float]:
            return [float(k[positive] in held) - float(k[negative] in held) for positive, negative in pairs]

        forward, strafe, up = axes(keys.FLY_AXES)
        if forward or strafe or up:
            self.scene.fly(forward, strafe, up, dt)
        lr, fb, ud = axes(keys.LIGHT_AXES)
        if lr or fb or ud:
            self.scene.move_selected_light(light_step(self.scene.camera, lr, fb, ud, self.scene.light_speed * dt))

    def _dt(self) -> float:
        now = time.perf_counter()
        if self.options.fixed_dt is not None:
            dt = self.options.fixed_dt
        else:
            dt = 0.0 if self._last_time is None else min(0.1, now - self._last_time)
        self._last_time = now
        return dt

    def _imgui_inputs(self, dt: float) -> None:
        from imgui_bundle import imgui

        io = imgui.get_io()
        ww, wh = self.window_size
        fw, fh = self.fb_size
        io.display_size = imgui.ImVec2(float(ww), float(wh))
        scale = (fw / ww, fh / wh) if ww and wh else (1.0, 1.0)
        io.display_framebuffer_scale = imgui.ImVec2(*scale)
        io.delta_time = dt if dt > 0 else 1.0 / 1000.0

    def frame(self) -> None:
        """One frame: events, controls, GUI, scene, GUI drawing, screenshots, error check, swap."""
        from imgui_bundle import imgui

        self.window.poll_events()
        if self.script is not None:
            for event in self.script.pop(self.frame_index):
                self.apply_event(event)
        self.hot_reload.poll()  # shader files changed: recompile before this frame draws
        if self.window.should_close():
            self.should_close = True
        dt = self._dt()
        self.clock += dt
        start = time.perf_counter()
        self._apply_held_keys(dt)
        self.scene.animate_lights(dt)
        self.scene.begin_frame()
        last = self.should_close or (
            self.options.exit_after is not None and self.frame_index + 1 >= self.options.exit_after
        )
        self._imgui_inputs(dt)
        imgui.new_frame()
        self.last_panel_rects = self.panel_rects
        self.panel_rects = {}
        self.widget_rects.clear()
        self.gui.draw()
        if self.mode == GUI_MODE and not self.space_held and not self.typing():
            self.set_mode(MOVE_MODE)  # the text field that kept GUI_mode after SPACE went up was left
        imgui.render()
        fw, fh = self.fb_size
        if fw > 0 and fh > 0:
            view = self.gui.overlays.view_rect_fb(fw, fh)
            self.scene.fit_home(view[2] / view[3])
            self.scene.draw(fw, fh, self.gui.overlays.compare_layout(fw, fh), wipe=self.gui.comparison.wipe, view=view)
            if self.pick_requests:
                self._pick()
            if last and self.options.dump_state is not None:
                self.object_mask = self._object_mask()
            self.ctx.screen.use()
            self.ctx.viewport = (0, 0, fw, fh)
            self.backend.render(imgui.get_draw_data())
            for target in self.screenshot_requests:
                self._write_screenshot(target)
            self.screenshot_requests.clear()
            if last and self.options.screenshot is not None:
                self._write_screenshot(self.options.screenshot)
        else:
            # Minimised: imgui still runs its frame (so the GUI state keeps ticking), nothing is drawn.
            self.minimised_frames += 1
            self.backend._update_textures()
        self._check_gl_error()
        self.cpu_ms = (time.perf_counter() - start) * 1000.0
        if fw > 0 and fh > 0:
            self.cpu_history.append(self.cpu_ms)
            gpu_ms = self.scene.frame_stats()["gpu_ms"]
            if gpu_ms is not None:  # None: a timer query saturated (a draw over 4.29 s)
                self.gpu_history.append(gpu_ms)
            self._record_timings()
        self.window.swap_buffers()
        if self.frame_index % 100 == 0:
            rss = _rss_bytes()
            if rss is not None:
                self.rss_samples.append((self.frame_index, rss))
        self.camera_trace.append((self.frame_index, list(self.scene.camera.position)))
        lights, selected = self.scene.lights(), self.scene.selected_light
        if 0 <= selected < len(lights):
            self.light_trace.append((self.frame_index, selected, list(lights[selected].position)))
        self.frame_index += 1
        self._update_title()
        if last:
            self.should_close = True
        self._cap_fps(minimised=not (fw > 0 and fh > 0))

    def _record_timings(self) -> None:
        """The frame-time plot's data: the whole frame's ms, and each viewport's GPU ms (one line
        per technique in compare mode and in the wipe); it starts over when the lines change."""
        samples = {"frame ms": self.cpu_ms}
        stats = self.scene.viewport_stats()
        for entry in stats:
            name = "GPU" if len(stats) == 1 else f"GPU {entry['technique']}"
            samples[name] = float("nan") if entry["gpu_ms"] is None else float(entry["gpu_ms"])
        if list(samples) != list(self.timing_history):
            self.timing_history = {name: deque(maxlen=TIMING_SAMPLES) for name in samples}
        for name, value in samples.items():
            self.timing_history[name].append(value)

    def _check_gl_error(self) -> None:
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            if len(self.gl_errors) < 20:
                self.gl_errors.append({"frame": self.frame_index, "error": error})

    def _update_title(self) -> None:
        self._fps_window_frames += 1
        now = time.perf_counter()
        elapsed = now - self._fps_window_start
        if elapsed >= 0.5:
            self.fps = self._fps_window_frames / elapsed
            self.fps_history.append(round(self.fps, 2))
            self._fps_window_frames = 0
            self._fps_window_start = now
            self.title = f"{TITLE} — {self.fps:.0f} FPS"
            self.window.set_title(self.title)

    def _cap_fps(self, minimised: bool) -> None:
        cap = self.options.fps_cap
        if minimised and self.script is None and self.options.exit_after is None:
            self.window.wait_events(0.05)  # nothing to draw: sleep until something happens
            return
        if cap <= 0:
            return
        now = time.perf_counter()
        period = 1.0 / cap
        if self._next_deadline is None or now - self._next_deadline > period:
            self._next_deadline = now
        self._next_deadline += period
        remaining = self._next_deadline - time.perf_counter()
        if remaining > 0.002:
            time.sleep(remaining - 0.001)
        while time.perf_counter() < self._next_deadline:
            pass

    # ---------------------------------------------------------------- outputs
    def _default_screenshot_path(self) -> Path:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        folder = Path(self.options.screenshot_dir)
        n = 0
        while True:
            path = folder / f"bumptool-{stamp}-{n:03d}.png"
            if not path.exists():
                return path
            n += 1

    def read_frame(self):
        """(H, W, 3) uint8 of the default framebuffer's back buffer, top row first."""
        import numpy as np
        from OpenGL import GL

        fw, fh = self.fb_size
        self.ctx.screen.use()
        # moderngl's screen.read() selects a colour attachment, which the default framebuffer
        # lacks (GL_INVALID_OPERATION); read the back buffer directly instead.
        GL.glReadBuffer(GL.GL_BACK)
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        data = GL.glReadPixels(0, 0, fw, fh, GL.GL_RGB, GL.GL_UNSIGNED_BYTE)
        return np.frombuffer(data, dtype=np.uint8).reshape(fh, fw, 3)[::-1]

    def _write_screenshot(self, target: Path | None) -> None:
        from PIL import Image

        from bumptool.errors import OutputError
        from bumptool.fileio import atomic_output

        path = Path(target) if target is not None else self._default_screenshot_path()
        image = Image.fromarray(self.read_frame().copy())
        try:
            # F12 picks a new name: never replace a file; --screenshot replaces one only with --force.
            with atomic_output(path, exclusive=target is None or not self.options.force) as tmp:
                image.save(tmp, format="PNG", compress_level=1)
        except OutputError as error:
            if target is not None:
                raise
            self.report(f"screenshot not saved: {error}")  # F12 into an unusable folder: keep running
            return
        if target is None:
            self.screenshots_written.append(str(path))
            self.report(f"screenshot saved: {path.resolve()}")

    def report(self, text: str) -> None:
        """One line for the user: on stderr, and for a few seconds on screen."""
        import sys

        print(text, file=sys.stderr, flush=True)
        self.gui.overlays.notify(text)

    def state(self) -> dict[str, Any]:
        """A JSON-ready snapshot: mode, panels and widget rectangles, camera, lights, objects, timings."""
        return {
            "frames": self.frame_index,
            "mode": self.mode,
            "mode_history": [list(m) for m in self.mode_history],
            "title": self.title,
            "fps": round(self.fps, 2),
            "fps_history": list(self.fps_history),
            "camera_trace": [[f, [round(float(c), 6) for c in p]] for f, p in self.camera_trace],
            "light_trace": [[f, i, [round(float(c), 6) for c in p]] for f, i, p in self.light_trace],
            "cpu_ms": round(self.cpu_ms, 3),
            "cpu_ms_median": round(statistics.median(self.cpu_history), 3) if self.cpu_history else None,
            "gpu_ms_median": round(statistics.median(self.gpu_history), 3) if self.gpu_history else None,
            "window_size": list(self.window_size),
            "framebuffer_size": list(self.fb_size),
            "gl_version": list(self.window.gl_version),
            "gl_renderer": self.ctx.info.get("GL_RENDERER", ""),
            "show_help": self.show_help,
            "panels": {name: rect for name, rect in self.panel_rects.items()},
            "widgets": dict(self.widget_rects),
            "screenshots": list(self.screenshots_written),
            "minimised_frames": self.minimised_frames,
            "gl_errors": list(self.gl_errors),
            "script_misses": list(self.script_misses),
            "rss_samples": [list(s) for s in self.rss_samples],
            "picks": list(self.picks),
            "timing_lines": {name: len(values) for name, values in self.timing_history.items()},
            "layout_file": str(self.layout_file) if self.layout_file is not None else None,
            "dpi_scale": self.dpi_scale,
            "gui_coverage": self.gui_coverage(),
            **self.scene.state(),
            **self.gui.state(),
            **self.hot_reload.state(),
        }

    def write_state(self, path: Path) -> None:
        from bumptool.fileio import atomic_output

        with atomic_output(path, exclusive=not self.options.force) as tmp:
            tmp.write_text(json.dumps(self.state(), indent=1), encoding="utf-8")

    # ---------------------------------------------------------------- loop
    def run(self) -> dict[str, Any]:
        """Run until Esc / close / ``exit_after``; SIGINT or SIGTERM ends it at a frame boundary
        (glfw callbacks would swallow an exception raised inside them) with nothing written."""
        from bumptool import interrupts

        try:
            with interrupts.deferred() as check_signal:
                while not self.should_close:
                    self.frame()
                    check_signal()
            state = self.state()
            if self.options.dump_state is not None:
                self.write_state(self.options.dump_state)
            return state
        finally:
            self.close()

    def close(self) -> None:
        if self.window.handle is None:
            return
        try:
            hot_reload = getattr(self, "hot_reload", None)
            if hot_reload is not None:
                hot_reload.close()
            self.scene.release()
            self.backend.shutdown()
            from imgui_bundle import implot

            implot.destroy_context(self._implot_ctx)
            self.imgui.destroy_context(self._imgui_ctx)
        finally:
            self.window.close()


def run_viewer(options: ViewerOptions) -> dict[str, Any]:
    """Open the viewer, run it until Esc / close / ``exit_after`` frames, return the final state."""
    return Viewer(options).run()
