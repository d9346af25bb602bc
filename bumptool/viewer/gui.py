"""The viewer's Dear ImGui panels (phase 1 skeleton)."""

from __future__ import annotations

from typing import Any

PANELS = ("Blinn-Phong parameters", "Object appearance", "Lights")


class Gui:
    def __init__(self, viewer):
        self.viewer = viewer
        self.compare = False

    def _begin(self, name: str, pos, width: float) -> bool:
        from imgui_bundle import imgui

        imgui.set_next_window_pos(imgui.ImVec2(*pos), imgui.Cond_.first_use_ever)
        imgui.set_next_window_size(imgui.ImVec2(width, 0), imgui.Cond_.first_use_ever)
        expanded, _ = imgui.begin(name, None, imgui.WindowFlags_.always_auto_resize)
        p, s = imgui.get_window_pos(), imgui.get_window_size()
        self.viewer.panel_rects[name] = [p.x, p.y, s.x, s.y, bool(expanded)]
        return expanded

    def _track(self, panel: str, label: str) -> None:
        from imgui_bundle import imgui

        lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        self.viewer.widget_rects[f"{panel}/{label}"] = [lo.x, lo.y, hi.x - lo.x, hi.y - lo.y]

    def draw(self) -> None:
        from imgui_bundle import imgui

        width = self.viewer.window_size[0]
        if self._begin(PANELS[0], (8, 8), 300):
            imgui.text("placeholder")
        imgui.end()
        if self._begin(PANELS[1], (max(8, width - 348), 8), 340):
            imgui.text("placeholder")
        imgui.end()
        if self._begin(PANELS[2], (8, 300), 300):
            imgui.text("placeholder")
        imgui.end()

    def compare_layout(self, width: int, height: int):
        return None

    def after_render(self) -> None:
        pass

    def state(self) -> dict[str, Any]:
        return {"compare": self.compare}
