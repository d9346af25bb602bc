"""The viewer's Dear ImGui panels: Blinn-Phong parameters, Object appearance, Lights, Compare; and each frame's drawing order.

Everything technique-specific comes from declarations: technique parameters and lighting
constants are drawn by :mod:`bumptool.viewer.widgets` from their ``Param`` records, technique
availability from the registry's status, overlay facts from the renderer's stats and the
technique's ``describe``. The panels talk to the scene only through :class:`SceneView`'s methods.
What is drawn over the 3D view (stats, key help, notices, labels, wipe divider, light markers) is
:mod:`bumptool.viewer.overlays`'; what is being compared is :class:`~bumptool.viewer.compare.Comparison`'s.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from bumptool.viewer import files
from bumptool.viewer.compare import MAX_VIEWPORTS, MIN_VIEWPORTS, Comparison
from bumptool.viewer.layout import DockLayout
from bumptool.viewer.legends import HEAT_STOPS, LIGHTING_HELP, legend
from bumptool.viewer.overlays import Overlays
from bumptool.viewer.widgets import param_block

BLINN_PHONG = "Blinn-Phong parameters"
APPEARANCE = "Object appearance"
LIGHTS = "Lights"
COMPARE = "Compare"
PANELS = (BLINN_PHONG, APPEARANCE, LIGHTS)
DOCKED = (BLINN_PHONG, APPEARANCE, LIGHTS, COMPARE)  # panels that live in the dock space's columns

PANEL_WIDTH = 330
APPEARANCE_WIDTH = 380  # room for the longer labels of technique parameters


class Gui:
    """Builds the panels each frame and keeps the GUI-only state (open panels, selected object,
    text fields); owns the :class:`Comparison` its Compare panel edits and the :class:`Overlays`."""

    def __init__(self, viewer):
        self.viewer = viewer
        self.scene = viewer.scene
        options = viewer.options
        self.selected_object = 0
        self.texture_paths: dict[int, str] = {}
        self.file_roles: dict[int, int] = {}
        self.messages: dict[str, str] = {}
        self._layout_frames = 0
        self._collapse: dict[str, bool] = {}
        self.comparison = Comparison(
            list(options.compare or []), list(getattr(options, "wipe", None) or []),
            self.messages, self._guarded, self._fold_panels,
        )
        self.hidden = bool(getattr(options, "hide_gui", False))  # H / --hide-gui: no panels, overlay or labels
        self.text_field_active = False  # a text field of this frame has the keyboard
        self.dialog = None  # a files.FileDialog while one is open
        self.save_path = ""
        self.dialog_program = files.dialog_program()
        self.layout = DockLayout(((BLINN_PHONG, 0.5), (LIGHTS, 0.5)), ((APPEARANCE, 0.68), (COMPARE, 0.32)))
        self.scale = 1.0  # the monitor's content scale (DPI); the viewer sets it
        self.overlays = Overlays(viewer, self.layout, self.comparison, self._end)
        # per docked panel, as of the last frame: (top, bottom) of its visible content in window
        # pixels, its scroll and its largest scroll; and the scrolls asked for this frame
        self.panel_views: dict[str, tuple[float, float, float, float]] = {}
        self.scroll_requests: dict[str, float] = {}
        self.relayout()
        if options.compare is not None:
            self.comparison.set_compare(self.scene, True)
        if getattr(options, "wipe", None):
            self.comparison.set_wipe(self.scene, True)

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

    def _fold_panels(self, compare: bool) -> None:
        """Compare mode going on: the viewports need the room, fold the three panels away (and back out after)."""
        self._collapse = {name: compare for name in PANELS}
        self.relayout()

    def draw(self) -> None:
        self.text_field_active = False
        if self.dialog is not None:
            chosen = self.dialog.poll()
            if chosen is not None:
                self.dialog = None
                self.viewer.on_drop(chosen)
        if self.hidden:
            self.overlays.labels = []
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
        # bottom-right corner; then what is drawn over the 3D view between the columns.
        self._blinn_phong_panel((8, 8))
        self._lights_panel((8, below(BLINN_PHONG, 220)))
        self._appearance_panel((right, 8))
        self._compare_panel((max(8, width - 8), max(8, height - 8)))
        self.overlays.draw(width, height)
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

        from bumptool.preprocess.choices import CONVENTIONS
        from bumptool.render.scene import SHADING_MODELS

        for key, label, choices in (("shading", "shading", SHADING_MODELS),
                                    ("normal_convention", "normal convention", CONVENTIONS)):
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
            comparison = self.comparison
            changed, on = imgui.checkbox("compare mode", comparison.on)
            self._track(COMPARE, "compare mode")
            imgui.set_item_tooltip('2-6 viewports side by side, one technique each, same camera and lights')
            if changed:
                comparison.set_compare(self.scene, on)
            if comparison.on:
                imgui.push_item_width(self._width(220))
                changed, count = imgui.slider_int("viewports", comparison.count, MIN_VIEWPORTS, MAX_VIEWPORTS)
                self._track(COMPARE, "viewports")
                imgui.set_item_tooltip('how many viewports')
                if changed:
                    comparison.count = count
                names = self.scene.runnable_techniques() or self.scene.technique_names()
                while len(comparison.techniques) < comparison.count:
                    comparison.techniques.append(names[len(comparison.techniques) % len(names)])
                for slot in range(comparison.count):
                    chosen = self._technique_combo(
                        f"view {slot + 1}", comparison.techniques[slot], f"view {slot + 1}", COMPARE
                    )
                    if chosen is not None:
                        comparison.techniques[slot] = chosen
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

        comparison = self.comparison
        changed, on = imgui.checkbox("A/B wipe", comparison.wipe is not None)
        imgui.set_item_tooltip("left of the divider one technique, right of it another (drag the divider in GUI mode)")
        self._track(COMPARE, "A/B wipe")
        if changed:
            comparison.set_wipe(self.scene, on)
        wipe = comparison.wipe
        if wipe is None:
            return
        imgui.push_item_width(self._width(220))
        for side, label in ((0, "left (A)"), (1, "right (B)")):
            current = wipe.left if side == 0 else wipe.right
            chosen = self._technique_combo(label, current, label, COMPARE)
            if chosen is not None:
                comparison.wipe_choice[side] = chosen
                if side == 0:
                    wipe.left = chosen
                else:
                    wipe.right = chosen
        changed, position = imgui.slider_float("divider", wipe.position, 0.0, 1.0, "%.3f")
        self._track(COMPARE, "divider")
        if changed:
            wipe.set_position(position)
        imgui.pop_item_width()

    def state(self) -> dict[str, Any]:
        comparison = self.comparison
        return {
            "wipe": comparison.wipe.state(self.viewer.fb_size[0]) if comparison.wipe is not None else None,
            "labels": [dict(label) for label in self.overlays.labels],
            "gui_hidden": self.hidden,
            "renderer": self.scene.renderer.gl_renderer,
            "software_renderer": self.scene.software_gl,
            "notices": [text for text, _ in self.overlays.notices],
            "hint": self.overlays.mode_hint(),
            "typing": self.viewer.typing(),
            "file_dialog": self.dialog_program,
            "flicker": {
                "before": {str(i): n for i, n in comparison.flicker.before.items()},
                "after": {str(i): n for i, n in comparison.flicker.after.items()},
            },
            "compare": comparison.on,
            "compare_techniques": list(comparison.techniques[: comparison.count]) if comparison.on else [],
            "selected_object": self.selected_object,
        }
