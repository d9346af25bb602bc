"""Comparing techniques on the same pixels: compare mode, the A/B wipe, flicker switching, compare-cell cameras, label placement.

Pure Python and numpy (no window, no GL): the viewer feeds the window size, the scene's objects
and the panel rectangles; :class:`bumptool.viewer.scene_view.SceneView` draws what these decide.
:class:`Comparison` holds what is being compared and makes its changes (the Compare panel and
the 1-9 / T keys call it); the GUI only draws it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from bumptool.render.camera import Camera

if TYPE_CHECKING:  # pragma: no cover
    from bumptool.viewer.scene_view import SceneView

MAX_CELL_FOV = 150.0  # a compare cell never widens its field of view past this (degrees)
DIVIDER_GRAB_PX = 8.0  # how close (window pixels) a press must be to the wipe divider to drag it
MIN_VIEWPORTS, MAX_VIEWPORTS = 2, 6  # compare mode's viewports


def cell_camera(camera: Camera, frame_aspect: float, cell_aspect: float) -> Camera:
    """The camera for a compare cell of ``cell_aspect`` (w / h) that shows everything the same
    camera shows across the whole frame of ``frame_aspect``.

    A cell narrower than the frame keeps the frame's horizontal field of view (its vertical one
    widens, so nothing left or right is cropped); a cell as wide or wider keeps the camera as is.
    """
    if cell_aspect <= 0 or frame_aspect <= 0 or cell_aspect >= frame_aspect:
        return camera
    tan_v = math.tan(math.radians(camera.fov) / 2.0) * frame_aspect / cell_aspect
    fov = min(MAX_CELL_FOV, math.degrees(2.0 * math.atan(tan_v)))
    return camera.copy(fov=fov)


@dataclass
class Wipe:
    """An A/B wipe across the main view: ``left`` technique left of the divider, ``right`` right of it.

    ``position`` is the divider's place as a fraction of the view's width (0 = left edge).
    """

    left: str
    right: str
    position: float = 0.5
    dragging: bool = False

    def set_position(self, value: float) -> None:
        self.position = min(1.0, max(0.0, float(value)))

    def split(self, width: int) -> int:
        """The first pixel column (of ``width``) drawn with the right-hand technique."""
        return int(round(self.position * width))

    def near_divider(self, x: float, window_width: float) -> bool:
        return abs(x - self.position * window_width) <= DIVIDER_GRAB_PX

    def state(self, width: int) -> dict:
        return {"left": self.left, "right": self.right, "position": round(self.position, 6), "split_px": self.split(width)}


def parse_wipe(text: str) -> tuple[str, str]:
    """``"A,B"`` → (A, B); ValueError unless exactly two non-empty names."""
    names = [part.strip() for part in str(text).split(",")]
    if len(names) != 2 or not all(names):
        raise ValueError(f"expected two technique names A,B, got {text!r}")
    return names[0], names[1]


@dataclass
class Flicker:
    """Keys 1…9 put the n-th technique on the selected object (or on all of them); a toggle key
    swaps back and forth between the techniques before and after the last switch."""

    before: dict[int, str] = field(default_factory=dict)
    after: dict[int, str] = field(default_factory=dict)

    def assign(self, current: list[str], targets: list[int], name: str) -> dict[int, str]:
        """Remember ``current`` (every object's technique) and return the new technique per target."""
        self.before = {i: current[i] for i in targets}
        self.after = {i: name for i in targets}
        return dict(self.after)

    def toggle(self) -> dict[int, str]:
        """The assignment that undoes the last one (empty before any switch); the two swap places."""
        self.before, self.after = self.after, self.before
        return dict(self.after)


class Comparison:
    """What is compared and how: compare mode's viewports and their techniques, the A/B wipe,
    and flicker switching (keys 1-9 and T).

    ``scene`` is passed to each call (the viewer replaces it when a file is dropped).
    ``messages`` is the GUI's per-object message board, ``edit(index, action, *args)`` runs a
    scene edit for object ``index`` with its user errors shown there, and ``on_switch(on)`` is
    told when compare mode goes on or off (before it does: the GUI folds its panels away).
    """

    def __init__(self, techniques: list[str], wipe_choice: list[str], messages: dict[str, str],
                 edit: Callable[..., None], on_switch: Callable[[bool], None]):
        self.on = False  # compare mode
        self.techniques: list[str] = list(techniques)[:MAX_VIEWPORTS]
        self.count = MIN_VIEWPORTS
        self.wipe: Wipe | None = None
        self.wipe_choice: list[str] = list(wipe_choice)
        self.flicker = Flicker()
        self.messages = messages
        self._edit = edit
        self._on_switch = on_switch

    def set_compare(self, scene: SceneView, on: bool) -> None:
        """Compare mode on/off; the first time, the viewports get every technique that can run (up to 6)."""
        if on and len(self.techniques) < MIN_VIEWPORTS:
            names = scene.runnable_techniques() or scene.technique_names()
            chosen = self.techniques + [n for n in names if n not in self.techniques]
            while len(chosen) < MIN_VIEWPORTS:
                chosen.append(names[0])
            self.techniques = chosen[:MAX_VIEWPORTS]
            self.count = len(self.techniques)
        elif on:
            self.count = max(MIN_VIEWPORTS, min(MAX_VIEWPORTS, len(self.techniques)))
        if on != self.on:
            self._on_switch(on)
        self.on = on
        if on:
            self.wipe = None

    def set_wipe(self, scene: SceneView, on: bool) -> None:
        """The A/B wipe on/off (compare mode goes off); its two techniques are the last chosen,
        else the first two that can run."""
        if not on:
            self.wipe = None
            return
        names = scene.runnable_techniques() or scene.technique_names()
        choice = [n for n in self.wipe_choice if n in scene.technique_names()]
        choice += [n for n in names if n not in choice]
        while len(choice) < 2:
            choice.append(names[0])
        self.wipe_choice = choice[:2]
        if self.on:
            self.set_compare(scene, False)
        position = self.wipe.position if self.wipe is not None else 0.5
        self.wipe = Wipe(self.wipe_choice[0], self.wipe_choice[1], position)

    def flicker_to(self, scene: SceneView, n: int, selected: int, all_objects: bool) -> None:
        """Key n (1-9): the n-th technique for object ``selected`` (all objects with Shift)."""
        names = scene.technique_names()
        objects = scene.object_names()
        if not 1 <= n <= len(names) or not objects:
            return
        name = names[n - 1]
        ok, reason = scene.technique_status(name)
        if not ok:
            self.messages["flicker"] = f"{scene.technique_label(name)} cannot run: {reason.splitlines()[0]}"
            return
        self.messages.pop("flicker", None)
        targets = list(range(len(objects))) if all_objects else [min(selected, len(objects) - 1)]
        current = [scene.object_settings(i)["technique"] for i in range(len(objects))]
        self._apply_techniques(scene, self.flicker.assign(current, targets, name))

    def flicker_toggle(self, scene: SceneView) -> None:
        """Back to the techniques before the last 1-9 switch (and forth again on the next press)."""
        self._apply_techniques(scene, self.flicker.toggle())

    def _apply_techniques(self, scene: SceneView, assignment: dict[int, str]) -> None:
        for index, name in assignment.items():
            if index < len(scene.object_names()):
                self._edit(index, scene.set_technique, index, name)


def _overlaps(a, b) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def place_label(candidates, size, obstacles, bounds) -> tuple[float, float] | None:
    """The first of ``candidates`` (top-left corners) where a label of ``size`` (w, h) lies inside
    ``bounds`` (x, y, w, h) and overlaps none of ``obstacles`` (x, y, w, h rectangles); None if none fits."""
    w, h = size
    bx, by, bw, bh = bounds
    for x, y in candidates:
        rect = (x, y, w, h)
        if x < bx or y < by or x + w > bx + bw or y + h > by + bh:
            continue
        if not any(_overlaps(rect, o) for o in obstacles):
            return x, y
    return None


def label_candidates(cell, size, margin: float = 6.0) -> list[tuple[float, float]]:
    """Label corners to try in a cell (x, y, w, h in window pixels, y down): bottom centre, top
    centre, then the four corners, then bottom centre raised in steps up the cell."""
    x, y, w, h = cell
    lw, lh = size
    cx = x + (w - lw) / 2
    out = [(cx, y + h - lh - margin), (cx, y + margin), (x + margin, y + h - lh - margin),
           (x + w - lw - margin, y + h - lh - margin), (x + margin, y + margin), (x + w - lw - margin, y + margin)]
    step = lh + margin
    top = y + h - lh - margin - step
    while top > y + margin:
        out += [(cx, top), (x + margin, top), (x + w - lw - margin, top)]
        top -= step
    return out
