"""The viewer's Dear ImGui panels: Blinn-Phong parameters, Object appearance, Lights, Compare, the stats overlay and key help.

Everything technique-specific comes from declarations: technique parameters and lighting
constants are drawn by :mod:`bumptool.viewer.widgets` from their ``Param`` records, technique
availability from the registry's status, overlay facts from the renderer's stats and the
technique's ``describe``. The panels talk to the scene only through :class:`SceneView`'s methods.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from bumptool.viewer import files
from bumptool.viewer.compare import Flicker, Wipe, label_candidates, place_label
from bumptool.viewer.keys import KEY_HELP
from bumptool.viewer.layout import DockLayout
from bumptool.viewer.legends import HEAT_STOPS, LIGHTING_HELP, legend
from bumptool.viewer.widgets import ms_text, param_block

BLINN_PHONG = "Blinn-Phong parameters"
APPEARANCE = "Object appearance"
LIGHTS = "Lights"
COMPARE = "Compare"
STATS = "Stats"
HELP = "Key help"
NOTICES = "Notices"
COMPACT_VIEW = (480, 320)  # a 3D view smaller than this gets the two-line stats overlay
NOTICE_SECONDS = 4.0
PANELS = (BLINN_PHONG, APPEARANCE, LIGHTS)
DOCKED = (BLINN_PHONG, APPEARANCE, LIGHTS, COMPARE)  # panels that live in the dock space's columns

MIN_VIEWPORTS, MAX_VIEWPORTS = 2, 6
PANEL_WIDTH = 330
APPEARANCE_WIDTH = 380  # room for the longer labels of technique parameters


def compare_grid(count: int, width: int, height: int) -> list[tuple[int, int, int, int]]:
    """``count`` viewports (x, y, w, h) in GL pixels (origin bottom-left), row-major from the top-left.

    2 and 3 side by side; 4 as 2 x 2; 5 and 6 as 3 x 2. Sizes differ by at most one pixel.
    """
    count = max(1, count)
    cols = count if count <= 3 else (2 if count == 4 else 3)
    rows = (count + cols - 1) // cols
    xs = [round(i * width / cols) for i in range(cols + 1)]
    ys = [round(j * height / rows) for j in range(rows + 1)]
    cells = []
    for index in range(count):
        row, col = divmod(index, cols)
        top, bottom = ys[row], ys[row + 1]
        cells.append((xs[col], height - bottom, xs[col + 1] - xs[col], bottom - top))
    return cells


class Gui:
    """Builds the panels each frame and keeps the GUI-only state (compare setup, open panels)."""

    def __init__(self, viewer):
        self.viewer = viewer
        self.scene = viewer.scene
        options = viewer.options
        self.compare = False
        self.compare_techniques: list[str] = list(options.compare or [])[:MAX_VIEWPORTS]
        self.compare_count = MIN_VIEWPORTS
        self.selected_object = 0
        self.texture_paths: dict[int, str] = {}
        self.file_roles: dict[int, int] = {}
        self.messages: dict[str, str] = {}
        self._layout_frames = 0
        self._collapse: dict[str, bool] = {}
        self.wipe: Wipe | None = None
        self.wipe_choice: list[str] = list(getattr(options, "wipe", None) or [])
        self.flicker = Flicker()
        self.hidden = bool(getattr(options, "hide_gui", False))  # H / --hide-gui: no panels, overlay or labels
        self.text_field_active = False  # a text field of this frame has the keyboard
        self.dialog = None  # a files.FileDialog while one is open
        self.save_path = ""
        self.dialog_program = files.dialog_program()
        self.layout = DockLayout(((BLINN_PHONG, 0.5), (LIGHTS, 0.5)), ((APPEARANCE, 0.68), (COMPARE, 0.32)))
        self.scale = 1.0  # the monitor's content scale (DPI); the viewer sets it
        self.notices: list[tuple[str, float]] = []  # (text, viewer clock when it goes away)
        self.labels: list[dict[str, Any]] = []  # the viewport / wipe labels of the last frame
        # per docked panel, as of the last frame: (top, bottom) of its visible content in window
        # pixels, its scroll and its largest scroll; and the scrolls asked for this frame
        self.panel_views: dict[str, tuple[float, float, float, float]] = {}
        self.scroll_requests: dict[str, float] = {}
        self.relayout()
        if options.compare is not None:
            self.set_compare(True)
        if getattr(options, "wipe", None):
            self.set_wipe(True)

    def set_compare(self, on: bool) -> None:
        """Compare mode on/off; the first time, the viewports get every technique that can run (up to 6)."""
        if on and len(self.compare_techniques) < MIN_VIEWPORTS:
            names = self.scene.runnable_techniques() or self.scene.technique_names()
            chosen = self.compare_techniques + [n for n in names if n not in self.compare_techniques]
            while len(chosen) < MIN_VIEWPORTS:
                chosen.append(names[0])
            self.compare_techniques = chosen[:MAX_VIEWPORTS]
            self.compare_count = len(self.compare_techniques)
        elif on:
            self.compare_count = max(MIN_VIEWPORTS, min(MAX_VIEWPORTS, len(self.compare_techniques)))
        if on != self.compare:
            # the viewports need the room: fold the three panels away (and back out after)
            self._collapse = {name: on for name in PANELS}
            self.relayout()
        self.compare = on
        if on:
            self.wipe = None

    def set_wipe(self, on: bool) -> None:
        """The A/B wipe on/off (compare mode goes off); its two techniques are the last chosen,
        else the first two that can run."""
        if not on:
            self.wipe = None
            return
        names = self.scene.runnable_techniques() or self.scene.technique_names()
        choice = [n for n in self.wipe_choice if n in self.scene.technique_names()]
        choice += [n for n in names if n not in choice]
        while len(choice) < 2:
            choice.append(names[0])
        self.wipe_choice = choice[:2]
        if self.compare:
            self.set_compare(False)
        position = self.wipe.position if self.wipe is not None else 0.5
        self.wipe = Wipe(self.wipe_choice[0], self.wipe_choice[1], position)

    def flicker_to(self, n: int, all_objects: bool) -> None:
        """Key n (1-9): the n-th technique for the selected object (all objects with Shift)."""
        names = self.scene.technique_names()
        objects = self.scene.object_names()
        if not 1 <= n <= len(names) or not objects:
            return
        name = names[n - 1]
        ok, reason = self.scene.technique_status(name)
        if not ok:
            self.messages["flicker"] = f"{self.scene.technique_label(name)} cannot run: {reason.splitlines()[0]}"
            return
        self.messages.pop("flicker", None)
        targets = list(range(len(objects))) if all_objects else [min(self.selected_object, len(objects) - 1)]
        current = [self.scene.object_settings(i)["technique"] for i in range(len(objects))]
        self._apply_techniques(self.flicker.assign(current, targets, name))

    def flicker_toggle(self) -> None:
        """Back to the techniques before the last 1-9 switch (and forth again on the next press)."""
        self._apply_techniques(self.flicker.toggle())

    def _apply_techniques(self, assignment: dict[int, str]) -> None:
        for index, name in assignment.items():
            if index < len(self.scene.object_names()):
                self._guarded(index, self.scene.set_technique, index, name)

    # ------------------------------------------------------------------ helpers
    def _begin(self, name: str, pos, width: float, flags: int = 0, pivot=(0.0, 0.0)) -> bool:
        from imgui_bundle import imgui

        if name in DOCKED:  # the dock space places and sizes it (and the user, by dragging)
            self._collapse.pop(name, None)
            scroll = self.scroll_requests.pop(name, None)
            if scroll is not None:
                imgui.set_next_window_scroll(imgui.ImVec2(-1.0, scroll))  # x < 0: left as it is
            expanded, _ = imgui.begin(name, None, flags)
            return expanded
        cond = imgui.Cond_.always if self._layout_frames > 0 else imgui.Cond_.first_use_ever
        imgui.set_next_window_pos(imgui.ImVec2(*pos), cond, imgui.ImVec2(*pivot))
        if name in self._collapse:
            imgui.set_next_window_collapsed(self._collapse.pop(name), imgui.Cond_.always)
        imgui.set_next_window_size_constraints(imgui.ImVec2(width, 0), imgui.ImVec2(width, 10_000))
        expanded, _ = imgui.begin(name, None, flags | imgui.WindowFlags_.always_auto_resize)
        return expanded

    @staticmethod
    def _width(preferred: float, share: float = 0.6) -> float:
        """An item width: ``preferred`` pixels where the panel has room, else ``share`` of its
        width (the label keeps the rest), so narrow docked panels do not clip their labels."""
        from imgui_bundle import imgui

        return max(40.0, min(float(preferred), imgui.get_content_region_avail().x * share))

    def _end(self, name: str) -> None:
        from imgui_bundle import imgui

        p, s = imgui.get_window_pos(), imgui.get_window_size()
        self.viewer.panel_rects[name] = [p.x, p.y, s.x, s.y, not imgui.is_window_collapsed()]
        clip = imgui.internal.get_current_window().inner_clip_rect
        self.panel_views[name] = (clip.min.y, clip.max.y, imgui.get_scroll_y(), imgui.get_scroll_max_y())
        imgui.end()

    def _track(self, panel: str, label: str) -> None:
        from imgui_bundle import imgui

        lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        # x, y, w, h of the whole item (label included), then the width of its frame (the slider
        # or box without the label), for scripted clicks at a given fraction of a slider
        frame = min(hi.x - lo.x, imgui.calc_item_width())
        self.viewer.widget_rects[f"{panel}/{label}"] = [lo.x, lo.y, hi.x - lo.x, hi.y - lo.y, frame]

    def scroll_into_view(self, panel: str, top: float, bottom: float) -> float:
        """Scroll ``panel`` (this frame) so that the rows ``top``..``bottom`` (window pixels, as laid
        out in the last frame) lie in its visible part, as a user scrolling it would; return how far
        its content moves up (0 where they are in view already or the panel cannot scroll)."""
        view = self.panel_views.get(panel)
        if view is None:
            return 0.0
        lo, hi, scroll, most = view
        if top >= lo and bottom <= hi:
            return 0.0
        target = min(max(0.0, scroll + (top + bottom) / 2 - (lo + hi) / 2), most)  # centred where it can be
        self.scroll_requests[panel] = target
        return target - scroll

    # ------------------------------------------------------------------ frame
    def relayout(self) -> None:
        """Put the panels back in their default places (at start and after a window resize)."""
        self._layout_frames = 3  # auto-sized windows settle their size over the first frames

    def notify(self, text: str, seconds: float = NOTICE_SECONDS) -> None:
        """Show ``text`` at the bottom of the window for ``seconds`` (newest last, at most four)."""
        self.notices = [*self.notices, (text, self.viewer.clock + seconds)][-4:]

    def _notices(self, width: float, height: float) -> None:
        from imgui_bundle import imgui

        self.notices = [(text, until) for text, until in self.notices if until > self.viewer.clock]
        if not self.notices:
            return
        flags = (
            imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_saved_settings
            | imgui.WindowFlags_.no_focus_on_appearing | imgui.WindowFlags_.no_nav | imgui.WindowFlags_.no_inputs
        )
        imgui.set_next_window_bg_alpha(0.8)
        imgui.set_next_window_pos(imgui.ImVec2(width / 2, height - 8), imgui.Cond_.always, imgui.ImVec2(0.5, 1.0))
        room = max(100.0, width - 16)
        widest = max(imgui.calc_text_size(text).x for text, _ in self.notices) + 2 * imgui.get_style().window_padding.x
        imgui.set_next_window_size_constraints(imgui.ImVec2(min(widest, room), 0), imgui.ImVec2(room, 10_000))
        imgui.begin(NOTICES, None, flags | imgui.WindowFlags_.always_auto_resize)
        imgui.push_text_wrap_pos(room - imgui.get_style().window_padding.x)
        for text, _ in self.notices:
            imgui.text_wrapped(text)
        imgui.pop_text_wrap_pos()
        self._end(NOTICES)

    def draw(self) -> None:
        self.text_field_active = False
        if self.dialog is not None:
            chosen = self.dialog.poll()
            if chosen is not None:
                self.dialog = None
                self.viewer.on_drop(chosen)
        if self.hidden:
            self.labels = []
            self.layout.view_rect = None
            return
        width, height = self.viewer.window_size
        self.layout.begin_frame(width, height, self.scale)
        rects = self.viewer.last_panel_rects
        right = max(8, width - APPEARANCE_WIDTH - 8)

        def below(name: str, default: float) -> float:
            rect = rects.get(name)
            return rect[1] + rect[3] + 8 if rect else default

        # left column: Blinn-Phong above Lights; right: Object appearance, and Compare in the
        # bottom-right corner; the stats overlay at the top between the columns.
        self._blinn_phong_panel((8, 8))
        self._lights_panel((8, below(BLINN_PHONG, 220)))
        self._appearance_panel((right, 8))
        self._compare_panel((max(8, width - 8), max(8, height - 8)))
        vx, vy, vw, _ = self.view_rect()
        self._stats_overlay((vx + vw / 2, vy + 8), max(100.0, vw - 16))
        if self.viewer.show_help:
            self._help_window(width, height)
        self._viewport_labels()
        self._light_markers()
        self._notices(width, height)
        self._layout_frames = max(0, self._layout_frames - 1)

    def _blinn_phong_panel(self, pos) -> None:
        from imgui_bundle import imgui

        if self._begin(BLINN_PHONG, pos, PANEL_WIDTH):
            imgui.push_item_width(self._width(150))
            changes = param_block(
                [replace(p, help=p.help or LIGHTING_HELP.get(p.name, "")) for p in self.scene.lighting_params()],
                self.scene.lighting_values(),
                track=lambda name: self._track(BLINN_PHONG, name),
            )
            imgui.pop_item_width()
            for name, value in changes.items():
                self.scene.set_lighting(name, value)
            if imgui.button("Defaults##lighting"):
                self.scene.reset_lighting()
            self._track(BLINN_PHONG, "Defaults")
            imgui.set_item_tooltip("back to the scene's Blinn-Phong constants")
        self._end(BLINN_PHONG)

    def _technique_combo(self, label: str, current: str, track_key: str, panel: str) -> str | None:
        """A combo of every registered technique; those the context cannot run are greyed out with the reason."""
        from imgui_bundle import imgui

        chosen = None
        preview = self.scene.technique_label(current)
        if imgui.begin_combo(label, preview, imgui.ComboFlags_.height_largest):
            for name in self.scene.technique_names():
                ok, reason = self.scene.technique_status(name)
                flags = 0 if ok else imgui.SelectableFlags_.disabled
                short = " ".join(reason.splitlines()[:2])
                text = self.scene.technique_label(name) + ("" if ok else f"  ({short})")
                clicked, _ = imgui.selectable(f"{text}##{name}", name == current, flags)
                self._track(panel, f"{track_key}:{name}")
                if not ok:
                    imgui.set_item_tooltip(reason)
                elif self.scene.technique_description(name):
                    imgui.set_item_tooltip(self.scene.technique_description(name))
                if clicked and ok:
                    chosen = name
            imgui.end_combo()
        self._track(panel, track_key)
        return chosen

    def _appearance_panel(self, pos) -> None:
        from imgui_bundle import imgui

        scene = self.scene
        if self._begin(APPEARANCE, pos, APPEARANCE_WIDTH):
            objects = scene.object_names()
            if not objects:
                imgui.text("(no objects)")
            else:
                self.selected_object = min(self.selected_object, len(objects) - 1)
                imgui.push_item_width(self._width(185))
                if imgui.begin_combo("object", objects[self.selected_object], imgui.ComboFlags_.height_largest):
                    for i, name in enumerate(objects):
                        clicked, _ = imgui.selectable(f"{name}##object{i}", i == self.selected_object)
                        self._track(APPEARANCE, f"object:{name}")
                        if clicked:
                            self.selected_object = i
                    imgui.end_combo()
                self._track(APPEARANCE, "object")
                imgui.set_item_tooltip('the object these settings apply to (keys 1-9 switch its technique)')
                self._object_widgets(self.selected_object)
                imgui.pop_item_width()
        self._end(APPEARANCE)

    def _object_widgets(self, index: int) -> None:
        from imgui_bundle import imgui

        scene = self.scene
        obj = scene.object_settings(index)
        imgui.push_id(f"object{index}")
        chosen = self._technique_combo("technique", obj["technique"], "technique", APPEARANCE)
        if chosen is not None:
            self._guarded(index, scene.set_technique, index, chosen)
            obj = scene.object_settings(index)
        ok, reason = scene.technique_status(obj["technique"])
        if not ok:
            imgui.text_colored(imgui.ImVec4(1.0, 0.45, 0.35, 1.0), f"cannot run: {reason}")
        if imgui.begin_combo("debug view", obj["debug_view"], imgui.ComboFlags_.height_largest):
            for view in scene.debug_views(index):
                clicked, _ = imgui.selectable(view, view == obj["debug_view"])
                self._track(APPEARANCE, f"debug view:{view}")
                if clicked:
                    scene.set_debug_view(index, view)
            imgui.end_combo()
        self._track(APPEARANCE, "debug view")
        self._legend(obj["debug_view"], obj["technique"])
        imgui.separator_text("textures")
        sets = ["(none)"] + scene.texture_sets()
        current = sets.index(obj["texture_set"]) if obj["texture_set"] in sets else 0
        changed, current = imgui.combo("texture set", current, sets)
        self._track(APPEARANCE, "texture set")
        imgui.set_item_tooltip('all three maps (diffuse, height, normal) from one generated set')
        if changed:
            self._guarded(index, scene.set_texture_set, index, None if current == 0 else sets[current])
        for role in scene.texture_roles():
            self._texture_row(index, role, obj["textures"].get(role))
        self._file_row(index)
        self._material_combos(index, obj)
        imgui.separator_text("mapping")
        changed, reps = imgui.drag_float2("repetitions", list(obj["repetitions"]), 0.05, 0.01, 1000.0, "%.2f")
        self._track(APPEARANCE, "repetitions")
        imgui.set_item_tooltip("how often the maps repeat across the object's UVs (u, v)")
        if changed:
            scene.set_repetitions(index, (max(0.01, reps[0]), max(0.01, reps[1])))
        self._relief_widgets(index, obj)
        params = [p for p in scene.technique_params(index) if not p.is_override]
        if params or obj["relief"]["overrides"]:
            imgui.separator_text(scene.technique_label(obj["technique"]))
            changes = param_block(params, obj["params"], track=lambda name: self._track(APPEARANCE, name))
            for name, value in changes.items():
                scene.set_param(index, name, value)
            if imgui.button("Defaults##params"):
                scene.reset_params(index)
            self._track(APPEARANCE, "Defaults")
            imgui.set_item_tooltip("back to the technique's declared defaults")
        facts = scene.describe(index)
        for key, value in facts.items():
            imgui.text_disabled(f"{key}: {value}")
        message = self.messages.get(f"object{index}")
        if message:
            imgui.text_colored(imgui.ImVec4(1.0, 0.45, 0.35, 1.0), message)
        imgui.pop_id()

    def _material_combos(self, index: int, obj: dict) -> None:
        """The object's lighting model and its normal map's green convention; under PBR its
        metallic and roughness factors."""
        from imgui_bundle import imgui

        from bumptool.render.scene import NORMAL_CONVENTIONS, SHADING_MODELS

        for key, label, choices in (("shading", "shading", SHADING_MODELS),
                                    ("normal_convention", "normal convention", NORMAL_CONVENTIONS)):
            current = choices.index(obj[key]) if obj[key] in choices else 0
            changed, current = imgui.combo(label, current, list(choices))
            self._track(APPEARANCE, label)
            if changed:
                self._guarded(index, self.scene.set_material_choice, index, key, choices[current])
        if obj["shading"] == "pbr":
            for key, label in (("metallic_factor", "metallic"), ("roughness_factor", "roughness")):
                changed, value = imgui.slider_float(label, obj[key], 0.0, 1.0, "%.2f")
                self._track(APPEARANCE, label)
                if changed:
                    self.scene.set_material_factor(index, key, value)

    def _relief_widgets(self, index: int, obj: dict) -> None:
        """The object's relief (depth, midlevel sliders) and the technique's override parameters:
        unset, a checkbox says the technique follows the relief (ticking it sets a value); set, its
        slider, marked as overriding, with a "follow" button that unsets it."""
        from imgui_bundle import imgui

        from bumptool.viewer.widgets import clamp_value, param_widget

        scene = self.scene
        imgui.separator_text("relief")
        relief = obj["relief"]
        changed, depth = imgui.slider_float("relief depth", relief["depth"], 0.0, 0.25, "%.3f")
        imgui.set_item_tooltip("D, world units: the surface is P + (h - midlevel) D N")
        self._track(APPEARANCE, "relief depth")
        if changed:
            scene.set_relief(index, depth=max(0.0, depth))
        changed, midlevel = imgui.slider_float("relief midlevel", relief["midlevel"], 0.0, 1.0, "%.2f")
        imgui.set_item_tooltip("the height that stays on the mesh: 1 carves the relief in, 0 raises it out")
        self._track(APPEARANCE, "relief midlevel")
        if changed:
            scene.set_relief(index, midlevel=min(1.0, max(0.0, midlevel)))
        for param in scene.technique_params(index):
            if not param.is_override:
                continue
            value = obj["params"].get(param.name)
            if value is None:
                ticked, _ = imgui.checkbox(f"{param.display_label}: follows the object##{param.name}", False)
                self._track(APPEARANCE, param.name)
                if ticked:  # a first value inside the declared range
                    lo = param.min if param.min is not None else 0.0
                    hi = param.max if param.max is not None else lo + 1.0
                    scene.set_param(index, param.name, clamp_value(param, lo + 0.1 * (hi - lo)))
                continue
            # the button first, the note wrapped after it: a note wider than a docked column would
            # push a button after it out of the panel, where nothing can reach it
            followed = imgui.small_button(f"follow##{param.name}")
            self._track(APPEARANCE, f"follow:{param.name}")
            imgui.same_line()
            imgui.push_style_color(imgui.Col_.text, imgui.ImVec4(1.0, 0.75, 0.3, 1.0))
            imgui.text_wrapped(f"{param.name} overrides the object's relief")
            imgui.pop_style_color()
            changed, new = param_widget(param, value)
            self._track(APPEARANCE, param.name)
            if followed:
                scene.follow_relief(index, param.name)
            elif changed:
                scene.set_param(index, param.name, new)

    def _legend(self, view: str, technique: str = "") -> None:
        """What the debug view's colours mean; a colour bar for the heat-map views."""
        from imgui_bundle import imgui

        registry = self.viewer.scene.registry
        text, heat = legend(view, registry.get(technique) if technique in registry else None)
        imgui.push_text_wrap_pos(0.0)
        imgui.text_disabled(text)
        imgui.pop_text_wrap_pos()
        if heat:
            draw = imgui.get_window_draw_list()
            lo = imgui.get_cursor_screen_pos()
            width = imgui.get_content_region_avail().x
            for (t0, c0), (t1, c1) in zip(HEAT_STOPS, HEAT_STOPS[1:], strict=False):
                a, b = (imgui.get_color_u32(imgui.ImVec4(*c, 1.0)) for c in (c0, c1))
                draw.add_rect_filled_multi_color(
                    imgui.ImVec2(lo.x + t0 * width, lo.y), imgui.ImVec2(lo.x + t1 * width, lo.y + 8), a, b, b, a
                )
            imgui.dummy(imgui.ImVec2(width, 10))
        self._track(APPEARANCE, "legend")

    def _texture_row(self, index: int, role: str, current: str | None) -> None:
        """One map: "(from set)", another set's map of this role, or a file typed in and loaded."""
        from imgui_bundle import imgui

        scene = self.scene
        choices = scene.texture_choices(role)
        labels = ["(from set)"] + [f"{name} {role}" for name in choices]
        values: list[str | None] = [None] + list(choices)
        position = 0
        if current:
            match = [i for i, name in enumerate(choices) if Path(current).parent.name.startswith(name)]
            if match and Path(current).stem == role:
                position = match[0] + 1
            else:
                labels.append(Path(current).name)
                values.append(current)
                position = len(labels) - 1
        changed, position = imgui.combo(f"{role} map", position, labels)
        self._track(APPEARANCE, f"texture:{role}")
        if changed:
            self._set_texture(index, role, values[position])

    def _file_row(self, index: int) -> None:
        """Load an image file as one of the maps: role, path, load."""
        from imgui_bundle import imgui

        roles = list(self.scene.texture_roles())
        role_index = self.file_roles.get(index, 0)
        imgui.set_next_item_width(self._width(80, share=0.3))
        changed, role_index = imgui.combo("##filerole", role_index, roles)
        self.file_roles[index] = role_index
        imgui.same_line()
        path = self.texture_paths.get(index, "")
        imgui.set_next_item_width(self._width(150, share=0.6))
        entered, path = imgui.input_text_with_hint(
            "##path", "image file", path, imgui.InputTextFlags_.enter_returns_true
        )
        self.text_field_active |= imgui.is_item_active()
        self._track(APPEARANCE, "file path")
        imgui.set_item_tooltip('an image file for the chosen map; ENTER or load reads it (dropping a file on the window works too)')
        self.texture_paths[index] = path
        imgui.same_line()
        if (imgui.button("load") or entered) and path.strip():
            self._set_texture(index, roles[role_index], path.strip())
        self._track(APPEARANCE, "load")
        imgui.set_item_tooltip('read the image file as the chosen map')
        imgui.begin_disabled(self.dialog_program is None or self.dialog is not None)
        if imgui.button("open a scene, mesh or image..."):
            self.dialog = files.FileDialog(Path.cwd())
        imgui.end_disabled()
        imgui.set_item_tooltip(
            files.NO_DIALOG if self.dialog_program is None
            else "a file dialog; dropping files on the window opens them too"
        )
        self._track(APPEARANCE, "open")

    def _set_texture(self, index: int, role: str, value: str | None) -> None:
        self._guarded(index, self.scene.set_texture, index, role, value)

    def _guarded(self, index: int, action, *args) -> None:
        """Run a scene edit; a user error (bad file, technique that cannot run) is shown in the panel."""
        from bumptool.errors import BumptoolError

        try:
            action(*args)
            self.messages.pop(f"object{index}", None)
        except BumptoolError as error:
            self.messages[f"object{index}"] = str(error)

    def _lights_panel(self, pos) -> None:
        from imgui_bundle import imgui

        scene = self.scene
        if self._begin(LIGHTS, pos, PANEL_WIDTH):
            imgui.begin_disabled(len(scene.lights()) >= scene.max_lights())
            if imgui.button("Add light"):
                scene.add_light()
            imgui.end_disabled()
            self._track(LIGHTS, "Add light")
            imgui.set_item_tooltip('a white light in view, away from the others (up to 8)')
            imgui.same_line()
            imgui.begin_disabled(not scene.lights())
            if imgui.button("Remove light"):
                scene.remove_light(scene.selected_light)
            imgui.end_disabled()
            self._track(LIGHTS, "Remove light")
            imgui.set_item_tooltip('remove the selected light')
            self._light_options()
            imgui.same_line()
            _, scene.show_gizmos = imgui.checkbox("gizmos", scene.show_gizmos)
            self._track(LIGHTS, "gizmos")
            imgui.set_item_tooltip('draw each light as a small sphere with its number; drag one in GUI_mode to move it')
            lights = scene.lights()
            imgui.text_disabled(f"{len(lights)} light(s); arrows move the selected one")
            for i, light in enumerate(lights):
                colour = imgui.ImVec4(*light.colour, 1.0)
                imgui.color_button(f"##swatch{i}", colour, imgui.ColorEditFlags_.no_tooltip, imgui.ImVec2(14, 14))
                imgui.same_line()
                clicked, _ = imgui.selectable(f"light {i + 1}##light{i}", i == scene.selected_light)
                self._track(LIGHTS, f"light {i + 1}")
                if clicked:
                    scene.selected_light = i
            if 0 <= scene.selected_light < len(lights):
                i = scene.selected_light
                light = lights[i]
                imgui.separator_text(f"light {i + 1}")
                imgui.push_item_width(self._width(190))
                changed, colour = imgui.color_edit3("colour", list(light.colour))
                self._track(LIGHTS, "colour")
                imgui.set_item_tooltip("the light's colour")
                if changed:
                    scene.set_light(i, colour=tuple(min(1.0, max(0.0, c)) for c in colour))
                changed, value = imgui.slider_float("intensity", float(light.intensity), 0.0, 10.0, "%.2f")
                self._track(LIGHTS, "intensity")
                imgui.set_item_tooltip("the light's brightness (scales its colour)")
                if changed:
                    scene.set_light(i, intensity=max(0.0, value))
                changed, position = imgui.drag_float3("position", list(light.position), 0.02, 0.0, 0.0, "%.2f")
                self._track(LIGHTS, "position")
                imgui.set_item_tooltip('world position (x, y, z); the arrow keys and PAGE_UP/DOWN move it too')
                if changed:
                    scene.set_light(i, position=tuple(position))
                changed, att = imgui.drag_float3(
                    "attenuation", list(light.attenuation), 0.001, 0.0, 10.0, "%.3f"
                )
                imgui.set_item_tooltip("constant, linear, quadratic: 1 / (c + l d + q d^2)")
                self._track(LIGHTS, "attenuation")
                if changed:
                    scene.set_light(i, attenuation=tuple(max(0.0, a) for a in att))
                imgui.pop_item_width()
        self._end(LIGHTS)

    def _light_options(self) -> None:
        """Headlight, and the orbiting-light animation with its speed."""
        from imgui_bundle import imgui

        scene = self.scene
        changed, on = imgui.checkbox("headlight", scene.headlight)
        imgui.set_item_tooltip("a white light at the camera, moving with it (not one of the scene's lights)")
        self._track(LIGHTS, "headlight")
        if changed:
            scene.headlight = on
        imgui.same_line()
        changed, on = imgui.checkbox("orbit light", scene.orbit_light)
        imgui.set_item_tooltip("the selected light circles the scene: the classic way to see relief")
        self._track(LIGHTS, "orbit light")
        if changed:
            scene.orbit_light = on
        if scene.orbit_light:
            imgui.set_next_item_width(self._width(150))
            changed, speed = imgui.slider_float("speed##orbit", scene.orbit_speed, -180.0, 180.0, "%.0f deg/s")
            self._track(LIGHTS, "orbit speed")
            if changed:
                scene.orbit_speed = float(speed)

    def _compare_panel(self, pos) -> None:
        from imgui_bundle import imgui

        if self._begin(COMPARE, pos, PANEL_WIDTH, pivot=(1.0, 1.0)):
            changed, on = imgui.checkbox("compare mode", self.compare)
            self._track(COMPARE, "compare mode")
            imgui.set_item_tooltip('2-6 viewports side by side, one technique each, same camera and lights')
            if changed:
                self.set_compare(on)
            if self.compare:
                imgui.push_item_width(self._width(220))
                changed, count = imgui.slider_int("viewports", self.compare_count, MIN_VIEWPORTS, MAX_VIEWPORTS)
                self._track(COMPARE, "viewports")
                imgui.set_item_tooltip('how many viewports')
                if changed:
                    self.compare_count = count
                names = self.scene.runnable_techniques() or self.scene.technique_names()
                while len(self.compare_techniques) < self.compare_count:
                    self.compare_techniques.append(names[len(self.compare_techniques) % len(names)])
                for slot in range(self.compare_count):
                    chosen = self._technique_combo(
                        f"view {slot + 1}", self.compare_techniques[slot], f"view {slot + 1}", COMPARE
                    )
                    if chosen is not None:
                        self.compare_techniques[slot] = chosen
                imgui.pop_item_width()
            self._wipe_widgets()
            self._camera_widgets()
            self._save_widgets()
            self._timing_plot()
        self._end(COMPARE)

    def _timing_plot(self) -> None:
        """Frame times (implot): the whole frame's ms and each viewport's GPU ms, one line per technique."""
        import numpy as np
        from imgui_bundle import imgui, implot

        opened = imgui.collapsing_header("frame times")
        self._track(COMPARE, "frame times")
        if not opened:
            return
        if self.scene.software_gl:
            imgui.text_colored(imgui.ImVec4(1.0, 0.7, 0.3, 1.0), "software renderer: GPU ms not representative")
        width = imgui.get_content_region_avail().x
        if implot.begin_plot("##frame times", imgui.ImVec2(width, max(120.0, width * 0.6))):
            auto = implot.AxisFlags_.auto_fit
            implot.setup_axes("frame", "ms", auto, auto)
            for name, values in self.viewer.timing_history.items():
                if values:
                    ys = np.asarray(values, dtype=np.float64)
                    implot.plot_line(name, np.arange(len(ys), dtype=np.float64), ys)
            implot.end_plot()
        self._track(COMPARE, "frame plot")

    def _save_widgets(self) -> None:
        """Save the scene as shown to a TOML file (``bumptool render`` of it gives this view)."""
        from imgui_bundle import imgui

        imgui.separator_text("scene file")
        imgui.set_next_item_width(self._width(200, share=0.65))
        entered, self.save_path = imgui.input_text_with_hint(
            "##save", "scene.toml", self.save_path, imgui.InputTextFlags_.enter_returns_true
        )
        self.text_field_active |= imgui.is_item_active()
        self._track(COMPARE, "save path")
        imgui.same_line()
        if (imgui.button("save scene") or entered) and self.save_path.strip():
            self.viewer.save_scene(self.save_path.strip())
        imgui.set_item_tooltip("write the scene, lights and camera as a new TOML file (never replaces one)")
        self._track(COMPARE, "save scene")

    def _camera_widgets(self) -> None:
        """Orbit or fly camera, and framing (the keys C, F and Shift+F do the same)."""
        from imgui_bundle import imgui

        imgui.separator_text("camera")
        for mode, label, tip in (
            ("orbit", "orbit", "turntable: drag turns, Shift/middle-drag pans, scroll dollies, double-click pivots (C)"),
            ("fly", "fly", "mouse looks, W/A/S/D/Q/E fly, scroll zooms (C)"),
        ):
            if imgui.radio_button(f"{label}##camera", self.scene.camera_mode == mode):
                self.viewer.set_camera_mode(mode)
            imgui.set_item_tooltip(tip)
            self._track(COMPARE, f"camera:{mode}")
            imgui.same_line()
        fw, fh = self.viewer.fb_size
        aspect = fw / fh if fw and fh else 16 / 9
        if imgui.button("frame object"):
            self.scene.frame(self.selected_object, aspect)
        imgui.set_item_tooltip("fit the selected object in view (F)")
        self._track(COMPARE, "frame object")
        imgui.same_line()
        if imgui.button("frame scene"):
            self.scene.frame(None, aspect)
        imgui.set_item_tooltip("fit the whole scene in view (Shift+F)")
        self._track(COMPARE, "frame scene")

    def _wipe_widgets(self) -> None:
        """A/B wipe: on/off, the technique on each side, the divider's position."""
        from imgui_bundle import imgui

        changed, on = imgui.checkbox("A/B wipe", self.wipe is not None)
        imgui.set_item_tooltip("left of the divider one technique, right of it another (drag the divider in GUI mode)")
        self._track(COMPARE, "A/B wipe")
        if changed:
            self.set_wipe(on)
        if self.wipe is None:
            return
        imgui.push_item_width(self._width(220))
        for side, label in ((0, "left (A)"), (1, "right (B)")):
            current = self.wipe.left if side == 0 else self.wipe.right
            chosen = self._technique_combo(label, current, label, COMPARE)
            if chosen is not None:
                self.wipe_choice[side] = chosen
                if side == 0:
                    self.wipe.left = chosen
                else:
                    self.wipe.right = chosen
        changed, position = imgui.slider_float("divider", self.wipe.position, 0.0, 1.0, "%.3f")
        self._track(COMPARE, "divider")
        if changed:
            self.wipe.set_position(position)
        imgui.pop_item_width()

    def _stats_overlay(self, pos, width: float) -> None:
        from imgui_bundle import imgui

        flags = (
            imgui.WindowFlags_.no_decoration
            | imgui.WindowFlags_.no_saved_settings
            | imgui.WindowFlags_.no_focus_on_appearing
            | imgui.WindowFlags_.no_nav
        )
        imgui.set_next_window_bg_alpha(0.55)
        # anchored to the top of the 3D view (it follows the view when panels or the window resize)
        imgui.set_next_window_pos(imgui.ImVec2(*pos), imgui.Cond_.always, imgui.ImVec2(0.5, 0.0))
        imgui.set_next_window_size_constraints(imgui.ImVec2(0, 0), imgui.ImVec2(width, 10_000))
        imgui.begin(STATS, None, flags | imgui.WindowFlags_.always_auto_resize | imgui.WindowFlags_.no_move)
        viewer = self.viewer
        frame = self.scene.frame_stats()
        _, _, view_w, view_h = self.view_rect()
        compact = view_w < COMPACT_VIEW[0] or view_h < COMPACT_VIEW[1]  # a small view: two lines, not seven
        imgui.push_text_wrap_pos(imgui.get_cursor_pos_x() + width - 16)
        imgui.text_wrapped(f"{viewer.fps:.1f} FPS  CPU {viewer.cpu_ms:.1f} ms  GPU {ms_text(frame['gpu_ms'])}")
        if self.scene.software_gl:
            imgui.text_colored(imgui.ImVec4(1.0, 0.7, 0.3, 1.0), "software renderer: GPU ms not representative")
        if not compact:
            imgui.text_disabled(f"renderer: {self.scene.renderer.gl_renderer}")
            imgui.text(f"primitives drawn: {frame['primitives']:,}")
            for line in frame["facts"] if not self.compare else []:  # compare mode: in each cell's label
                imgui.text_wrapped(line)
        imgui.text_disabled(self.mode_hint(short=compact))
        imgui.pop_text_wrap_pos()
        self._end(STATS)

    def mode_hint(self, short: bool = False) -> str:
        """The overlay's last line: how to get into, and out of, the mode the viewer is in."""
        viewer = self.viewer
        if viewer.typing():
            return "typing: ENTER/ESCAPE leaves the field" if short else "typing in a text field: ENTER or ESCAPE leaves it"
        if viewer.mode == "GUI_mode":
            return "GUI_mode: let go of SPACE" if short else "GUI_mode: the mouse drives the panels; let go of SPACE for move_mode"
        return "SPACE: GUI  F1: help" if short else f"{viewer.mode}: hold SPACE for the GUI, F1 help, H hides the GUI"

    def _help_window(self, width: int, height: int) -> None:
        from imgui_bundle import imgui

        imgui.set_next_window_pos(
            imgui.ImVec2(width / 2, height / 2), imgui.Cond_.always, imgui.ImVec2(0.5, 0.5)
        )
        imgui.set_next_window_bg_alpha(0.85)
        flags = imgui.WindowFlags_.no_collapse | imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_nav
        imgui.begin(HELP, None, flags | imgui.WindowFlags_.always_auto_resize)
        if imgui.begin_table("keys", 2):
            for keys, action in KEY_HELP:
                imgui.table_next_row()
                imgui.table_next_column()
                imgui.text(keys)
                imgui.table_next_column()
                imgui.text(action)
            imgui.end_table()
        self._end(HELP)

    def _viewport_labels(self) -> None:
        """An outline round each compare viewport and, at its bottom centre, its technique and GPU ms."""
        from imgui_bundle import imgui

        self.labels = []
        if self.wipe is not None and not self.compare:
            self._wipe_overlay()
        if not self.compare:
            return
        draw = imgui.get_foreground_draw_list()
        fb_w, fb_h = self.viewer.fb_size
        sx = self.viewer.window_size[0] / fb_w if fb_w else 1.0
        sy = self.viewer.window_size[1] / fb_h if fb_h else 1.0
        stats = self.scene.viewport_stats()
        facts = self.scene.frame_stats()["facts"]
        white = imgui.get_color_u32(imgui.ImVec4(1, 1, 1, 1))
        for slot, ((x, y, w, h), name) in enumerate(self.compare_layout(fb_w, fb_h) or []):
            top_left = imgui.ImVec2(x * sx, (fb_h - y - h) * sy)
            bottom_right = imgui.ImVec2((x + w) * sx, (fb_h - y) * sy)
            draw.add_rect(top_left, bottom_right, imgui.get_color_u32(imgui.ImVec4(0, 0, 0, 1)), 0.0, 2.0)
            entry = stats[slot] if slot < len(stats) else None
            label = self.scene.technique_label(name)
            ok, reason = self.scene.technique_status(name)
            if not ok:
                texts = [f"{label}: cannot run ({reason.splitlines()[0][:60]})", f"{label}: cannot run", name]
            elif entry is None:
                texts = [label, name]
            else:
                timing = f"{label}  {ms_text(entry['gpu_ms'], 2)} GPU"
                detail = facts[slot].split(": ", 1)[-1] if slot < len(facts) else ""
                texts = [f"{timing}  {detail}", timing, label, f"{name} {ms_text(entry['gpu_ms'], 1)}", name]
            cell = (top_left.x, top_left.y, bottom_right.x - top_left.x, bottom_right.y - top_left.y)
            self._label(texts, [cell], white)

    def _label(self, texts, cells, colour, candidates=None) -> None:
        """A text label with a dark box: the first of ``texts`` (longest first) that fits at a place in
        ``cells`` overlapping no panel and no other label; where none fits, the shortest goes under
        the panels (background draw list), clipped to its cell."""
        from imgui_bundle import imgui

        obstacles = [r[:4] for r in self.viewer.panel_rects.values()] + [lab["rect"] for lab in self.labels]
        spot = None
        for text in [texts] if isinstance(texts, str) else texts:
            size = imgui.calc_text_size(text)
            box = (size.x + 8, size.y + 4)
            for cell in cells:
                tries = candidates(cell, box) if candidates is not None else label_candidates(cell, box)
                spot = place_label(tries, box, obstacles, cell)
                if spot is not None:
                    break
            if spot is not None:
                break
        hidden = spot is None
        cell = cells[0]
        if hidden:
            spot = (cell[0] + max(0.0, (cell[2] - box[0]) / 2), cell[1] + cell[3] - box[1] - 6)
        draw = imgui.get_background_draw_list() if hidden else imgui.get_foreground_draw_list()
        x, y = spot
        if hidden:
            draw.push_clip_rect(imgui.ImVec2(cell[0], cell[1]), imgui.ImVec2(cell[0] + cell[2], cell[1] + cell[3]), True)
        draw.add_rect_filled(
            imgui.ImVec2(x, y), imgui.ImVec2(x + box[0], y + box[1]), imgui.get_color_u32(imgui.ImVec4(0, 0, 0, 0.7))
        )
        draw.add_text(imgui.ImVec2(x + 4, y + 2), colour, text)
        if hidden:
            draw.pop_clip_rect()
            box = (min(box[0], cell[0] + cell[2] - x), box[1])
        self.labels.append({"text": text, "rect": [float(x), float(y), float(box[0]), float(box[1])], "hidden": hidden})

    def _wipe_overlay(self) -> None:
        """The wipe's divider (under the panels), its grip, and a label for each side beside it."""
        from imgui_bundle import imgui

        wipe = self.wipe
        vx, vy, win_w, win_h = self.view_rect()
        if win_w < 1 or win_h < 1:
            return
        x = vx + wipe.position * win_w
        draw = imgui.get_background_draw_list()
        dark = imgui.get_color_u32(imgui.ImVec4(0, 0, 0, 0.8))
        light = imgui.get_color_u32(imgui.ImVec4(1.0, 0.85, 0.2, 1.0 if wipe.dragging else 0.85))
        draw.add_line(imgui.ImVec2(x, vy), imgui.ImVec2(x, vy + win_h), dark, 3.0)
        draw.add_line(imgui.ImVec2(x, vy), imgui.ImVec2(x, vy + win_h), light, 1.0)
        mid = vy + win_h / 2
        draw.add_rect_filled(imgui.ImVec2(x - 4, mid - 14), imgui.ImVec2(x + 4, mid + 14), light, 2.0)
        white = imgui.get_color_u32(imgui.ImVec4(1, 1, 1, 1))
        stats = self.scene.viewport_stats()
        for side, name in enumerate((wipe.left, wipe.right)):
            entry = stats[side] if side < len(stats) else None
            short = ("A  " if side == 0 else "B  ") + self.scene.technique_label(name)
            texts = [short, f"{'AB'[side]} {name}", "AB"[side]]
            if entry is not None:
                texts.insert(0, f"{short}  {ms_text(entry['gpu_ms'], 2)} GPU")
            cell = (vx, vy, x - vx, float(win_h)) if side == 0 else (x, vy, vx + win_w - x, float(win_h))

            def beside(cell, box, side=side):
                # along the divider from the bottom up, on this side of it
                cx, cy, cw, ch = cell
                left = cx + cw - box[0] - 8 if side == 0 else cx + 8
                return [(left, cy + ch - box[1] - 8 - k * (box[1] + 6)) for k in range(int(ch // (box[1] + 6)))]

            self._label(texts, [cell], white, candidates=beside)

    def _light_markers(self) -> None:
        """A ring and number beside each light's gizmo; the selected light's ring is bright."""
        from imgui_bundle import imgui

        scene = self.scene
        if not scene.show_gizmos:
            return
        fb_w, fb_h = self.viewer.fb_size
        win_w, win_h = self.viewer.window_size
        if not (fb_w and fb_h and win_w and win_h):
            return
        sx, sy = win_w / fb_w, win_h / fb_h
        cells = [cell for cell, _ in self.compare_layout(fb_w, fb_h) or [(self.view_rect_fb(fb_w, fb_h), None)]]
        draw = imgui.get_background_draw_list()
        for x, y, w, h in cells:
            for i, light in enumerate(scene.lights()):
                hit = scene.project(light.position, w, h)
                if hit is None or not -1.0 <= hit[2] <= 1.0:
                    continue
                px, py = (x + hit[0]) * sx, (fb_h - y - h + hit[1]) * sy
                if not (x * sx <= px <= (x + w) * sx and (fb_h - y - h) * sy <= py <= (fb_h - y) * sy):
                    continue
                selected = i == scene.selected_light
                edge = scene.project(scene.gizmo_edge(light.position), w, h)
                radius = (abs(edge[1] - hit[1]) * sy if edge is not None else 0.0) + (6.0 if selected else 4.0)
                colour = imgui.ImVec4(1.0, 0.85, 0.2, 1.0) if selected else imgui.ImVec4(0.8, 0.8, 0.8, 0.6)
                draw.add_circle(imgui.ImVec2(px, py), radius, imgui.get_color_u32(colour), 0, 2.0)
                draw.add_text(imgui.ImVec2(px + radius * 0.8, py - radius - 12), imgui.get_color_u32(colour), str(i + 1))

    # ------------------------------------------------------------------ queries
    def compare_layout(self, width: int, height: int):
        """The compare viewports with their techniques, or None when compare mode is off."""
        if not self.compare:
            return None
        vx, vy, vw, vh = self.view_rect_fb(width, height)
        band = max(0, self.overlay_band(height) - (height - vy - vh))  # rows of the view under the overlay
        cells = compare_grid(self.compare_count, vw, max(1, vh - band))
        return [((x + vx, y + vy, w, h), self.compare_techniques[i]) for i, (x, y, w, h) in enumerate(cells)]

    def view_rect(self) -> tuple[float, float, float, float]:
        """The 3D view in window pixels (x, y from the top-left, w, h): the dock space's free
        centre, or the whole window when the GUI is hidden."""
        ww, wh = self.viewer.window_size
        rect = self.layout.view_rect
        if rect is None or rect[2] < 1 or rect[3] < 1:
            return 0.0, 0.0, float(ww), float(wh)
        return rect

    def view_rect_fb(self, fb_w: int, fb_h: int) -> tuple[int, int, int, int]:
        """:meth:`view_rect` in framebuffer pixels with GL's origin (bottom-left), as the renderer draws."""
        ww, wh = self.viewer.window_size
        if not ww or not wh:
            return 0, 0, fb_w, fb_h
        x, y, w, h = self.view_rect()
        sx, sy = fb_w / ww, fb_h / wh
        x0, x1 = max(0, round(x * sx)), min(fb_w, round((x + w) * sx))
        top, bottom = max(0, round(y * sy)), min(fb_h, round((y + h) * sy))
        if x1 - x0 < 1 or bottom - top < 1:
            return 0, 0, fb_w, fb_h
        return x0, fb_h - bottom, x1 - x0, bottom - top

    def overlay_band(self, fb_height: int) -> int:
        """Framebuffer rows at the top that the stats overlay takes (compare cells start below it)."""
        rect = self.viewer.last_panel_rects.get(STATS)
        win_h = self.viewer.window_size[1]
        if rect is None or not win_h or not fb_height:
            return 0
        bottom = (rect[1] + rect[3] + 4) * fb_height / win_h
        return int(min(fb_height * 0.5, max(0.0, bottom)))

    def state(self) -> dict[str, Any]:
        return {
            "wipe": self.wipe.state(self.viewer.fb_size[0]) if self.wipe is not None else None,
            "labels": [dict(label) for label in self.labels],
            "gui_hidden": self.hidden,
            "renderer": self.scene.renderer.gl_renderer,
            "software_renderer": self.scene.software_gl,
            "notices": [text for text, _ in self.notices],
            "hint": self.mode_hint(),
            "typing": self.viewer.typing(),
            "file_dialog": self.dialog_program,
            "flicker": {
                "before": {str(i): n for i, n in self.flicker.before.items()},
                "after": {str(i): n for i, n in self.flicker.after.items()},
            },
            "compare": self.compare,
            "compare_techniques": list(self.compare_techniques[: self.compare_count]) if self.compare else [],
            "selected_object": self.selected_object,
        }
