"""The viewer's panel layout: Dear ImGui docking columns beside the 3D view, kept in a layout file between runs.

The panels dock into a left and a right column of a dock space over the whole window; its
central node is left empty (pass-through) and is where the scene is drawn, so docked panels never
cover it. The user can resize the columns, tab or split panels, float them out and dock them back;
Dear ImGui writes all of that to ``imgui.ini`` in the user's config folder
(:func:`default_layout_file`) and reads it at the next start, and resizing the window keeps it
(the columns keep their widths, the 3D view takes the rest).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCKSPACE = "bumptool-dockspace"
LEFT_RATIO, RIGHT_RATIO = 0.20, 0.27  # the default columns' share of the window (and of what is left)
MIN_COLUMN, MAX_COLUMN = 210.0, 420.0  # window pixels (times the DPI scale)
MAX_SHARE = 0.3  # of the window width per column, so the 3D view keeps at least 40 %


def default_layout_file() -> Path:
    """``imgui.ini`` in the user's config folder: $XDG_CONFIG_HOME/bumptool (~/.config/bumptool),
    %APPDATA%\\bumptool on Windows, ~/Library/Application Support/bumptool on macOS."""
    if sys.platform == "win32":
        base = Path(os.environ.get("APPDATA", Path.home() / "AppData" / "Roaming"))
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Application Support"
    else:
        base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return base / "bumptool" / "imgui.ini"


def column_ratio(ratio: float, width: float, scale: float = 1.0) -> float:
    """``ratio`` of ``width`` clamped so the column is MIN_COLUMN..MAX_COLUMN pixels (times ``scale``)
    and never more than MAX_SHARE of the width; returned as a ratio again."""
    if width <= 0:
        return ratio
    pixels = min(max(ratio * width, MIN_COLUMN * scale), MAX_COLUMN * scale, MAX_SHARE * width)
    return pixels / width


class DockLayout:
    """The dock space each frame, the default columns when there is no saved layout, and the
    central node's rectangle (the 3D view)."""

    def __init__(self, left: tuple[tuple[str, float], ...], right: tuple[tuple[str, float], ...]):
        """``left``/``right``: the panels of each column, top first, with their share of its height."""
        self.left, self.right = left, right
        self.view_rect: tuple[float, float, float, float] | None = None  # window pixels, y down
        self.dock_id = 0

    def begin_frame(self, width: float, height: float, scale: float = 1.0) -> None:
        """Submit the dock space (call after ``new_frame``, before the panels); builds the default
        columns when the dock space has no saved layout."""
        from imgui_bundle import imgui

        internal = imgui.internal
        self.dock_id = imgui.get_id(DOCKSPACE)
        if internal.dock_builder_get_node(self.dock_id) is None and width > 0 and height > 0:
            self._build(width, height, scale)
        imgui.dock_space_over_viewport(self.dock_id, None, imgui.DockNodeFlags_.passthru_central_node)
        central = internal.dock_builder_get_central_node(self.dock_id)
        if central is None:
            self.view_rect = None
        else:
            self.view_rect = (central.pos.x, central.pos.y, central.size.x, central.size.y)

    def reset(self) -> None:
        """Throw the current docking away; the next frame builds the default columns again."""
        from imgui_bundle import imgui

        if self.dock_id and imgui.internal.dock_builder_get_node(self.dock_id) is not None:
            imgui.internal.dock_builder_remove_node(self.dock_id)

    def _build(self, width: float, height: float, scale: float) -> None:
        from imgui_bundle import imgui

        internal = imgui.internal
        internal.dock_builder_remove_node(self.dock_id)
        internal.dock_builder_add_node(self.dock_id, internal.DockNodeFlagsPrivate_.dock_space)
        internal.dock_builder_set_node_size(self.dock_id, imgui.ImVec2(width, height))
        left_ratio = column_ratio(LEFT_RATIO, width, scale)
        left, rest = internal.dock_builder_split_node_py(self.dock_id, imgui.Dir.left, left_ratio)[1:]
        right_ratio = column_ratio(RIGHT_RATIO, width, scale) / max(1e-3, 1.0 - left_ratio)
        right, _ = internal.dock_builder_split_node_py(rest, imgui.Dir.right, right_ratio)[1:]
        for column, panels in ((left, self.left), (right, self.right)):
            rest, left_share = column, 1.0
            for k, (name, share) in enumerate(panels):  # stack the column's panels, the first on top
                if k == len(panels) - 1:
                    internal.dock_builder_dock_window(name, rest)
                    break
                top, rest = internal.dock_builder_split_node_py(rest, imgui.Dir.up, share / left_share)[1:]
                left_share -= share
                internal.dock_builder_dock_window(name, top)
        internal.dock_builder_finish(self.dock_id)
