"""What the viewer draws over the 3D view rather than in panels, and where that view is.

The stats overlay, the key help, notices, the compare viewports' outlines and labels, the A/B
wipe's divider and labels, and the light markers; and the view's geometry the renderer draws
into (:meth:`Overlays.view_rect`, the compare cells of :meth:`Overlays.compare_layout`). The
panels are :mod:`bumptool.viewer.gui`'s; what is compared is :class:`~bumptool.viewer.compare.Comparison`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bumptool.viewer.compare import Comparison, Wipe, label_candidates, place_label
from bumptool.viewer.keys import KEY_HELP
from bumptool.viewer.layout import DockLayout
from bumptool.viewer.widgets import ms_text

STATS = "Stats"
HELP = "Key help"
NOTICES = "Notices"
COMPACT_VIEW = (480, 320)  # a 3D view smaller than this gets the two-line stats overlay
NOTICE_SECONDS = 4.0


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


class Overlays:
    """Draws the overlays each frame (after the panels) and keeps their state: the notices shown
    and the labels placed in the last frame.

    ``end(name)`` closes an ImGui window the way the GUI closes its panels (recording its rectangle).
    """

    def __init__(self, viewer, layout: DockLayout, comparison: Comparison, end: Callable[[str], None]):
        self.viewer = viewer
        self.layout = layout
        self.comparison = comparison
        self._end = end
        self.notices: list[tuple[str, float]] = []  # (text, viewer clock when it goes away)
        self.labels: list[dict[str, Any]] = []  # the viewport / wipe labels of the last frame

    @property
    def scene(self):
        return self.viewer.scene

    def draw(self, width: int, height: int) -> None:
        """The stats overlay at the top of the 3D view, the key help, labels, light markers and notices."""
        vx, vy, vw, _ = self.view_rect()
        self._stats_overlay((vx + vw / 2, vy + 8), max(100.0, vw - 16))
        if self.viewer.show_help:
            self._help_window(width, height)
        self._viewport_labels()
        self._light_markers()
        self._notices(width, height)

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
            for line in frame["facts"] if not self.comparison.on else []:  # compare mode: in each cell's label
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
        wipe = self.comparison.wipe
        if wipe is not None and not self.comparison.on:
            self._wipe_overlay(wipe)
        if not self.comparison.on:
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

    def _wipe_overlay(self, wipe: Wipe) -> None:
        """The wipe's divider (under the panels), its grip, and a label for each side beside it."""
        from imgui_bundle import imgui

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
        if not self.comparison.on:
            return None
        vx, vy, vw, vh = self.view_rect_fb(width, height)
        band = max(0, self.overlay_band(height) - (height - vy - vh))  # rows of the view under the overlay
        cells = compare_grid(self.comparison.count, vw, max(1, vh - band))
        return [((x + vx, y + vy, w, h), self.comparison.techniques[i]) for i, (x, y, w, h) in enumerate(cells)]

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
