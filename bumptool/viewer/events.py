"""Input events for the viewer: one record for real glfw callbacks and scripted (JSON lines) input.

A script (``--input-script FILE``) holds one JSON object per line, each applied at the start of
its frame (0-based, in file order within a frame) and fed through the very handlers the glfw
callbacks call::

    {"frame": 10, "type": "key_down", "key": "SPACE"}
    {"frame": 12, "type": "key_up", "key": "SPACE"}
    {"frame": 11, "type": "mouse_move", "x": 400, "y": 300}          # window pixels
    {"frame": 11, "type": "mouse_move", "widget": "Lights/Add light"}  # onto a GUI widget
    {"frame": 12, "type": "mouse_button", "button": "left", "action": "press"}   # or "release"
    {"frame": 13, "type": "scroll", "dy": 1}                           # "dx" too, default 0
    {"frame": 14, "type": "resize", "width": 640, "height": 360}       # 0 x 0 = minimise
    {"frame": 15, "type": "char", "char": "a"}                         # text input for the GUI
    {"frame": 16, "type": "wipe", "position": 0.25}                    # the A/B wipe's divider (0..1)
    {"frame": 17, "type": "drop", "paths": ["model.glb", "bricks_normal.png"]}   # files dropped on the window
    {"frame": 18, "type": "wait_reload", "timeout": 30}                # block until a watched shader changes

Key names are GLFW's without the ``KEY_`` prefix (W, SPACE, F12, ESCAPE, LEFT, PAGE_UP, ...).
A ``mouse_move`` may name a widget ("panel/label", as ``--dump-state`` lists them under
``widgets``) instead of x/y: the pointer goes to the widget as laid out in the previous frame,
at fractions ``fx``, ``fy`` (default 0.5) of its frame (a slider's track, without the label); a
widget scrolled out of its docked panel's visible part is first scrolled into it (the panel
scrolls in that frame, as a user would scroll it, and the pointer goes where the widget then is); an
unknown widget skips the event (counted in the state's ``script_misses``).
Blank lines and lines starting with ``#`` are skipped. A script file is streamed, never read
whole: with ``--exit-after N`` reading stops at the first event at frame N or later (the rest of
the file is not parsed), at most :data:`MAX_SCRIPT_EVENTS` events are kept and a line may hold
at most :data:`MAX_LINE_BYTES` bytes. This module is pure Python (no glfw, no GL).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from bumptool.errors import InputError
from bumptool.fileio import open_input_file
from bumptool.render.commands import (
    MAX_SIDE as MAX_WINDOW_SIDE,  # --size and scripted resizes, per side
)

EVENT_TYPES = (
    "key_down", "key_up", "mouse_move", "mouse_button", "scroll", "resize", "char", "wipe", "drop", "wait_reload",
)
MOUSE_BUTTONS = {"left": 0, "right": 1, "middle": 2}
MAX_SCRIPT_EVENTS = 250_000  # events kept from one script (measured: 67 MiB once parsed)
MAX_LINE_BYTES = 64 * 1024  # one event is a short JSON object; a longer line is not a script

# GLFW key codes (glfw/glfw3.h), so scripts can be parsed and validated without loading glfw.
_NAMED_KEYS = {
    "SPACE": 32, "APOSTROPHE": 39, "COMMA": 44, "MINUS": 45, "PERIOD": 46, "SLASH": 47,
    "SEMICOLON": 59, "EQUAL": 61, "LEFT_BRACKET": 91, "BACKSLASH": 92, "RIGHT_BRACKET": 93,
    "GRAVE_ACCENT": 96, "ESCAPE": 256, "ENTER": 257, "TAB": 258, "BACKSPACE": 259,
    "INSERT": 260, "DELETE": 261, "RIGHT": 262, "LEFT": 263, "DOWN": 264, "UP": 265,
    "PAGE_UP": 266, "PAGE_DOWN": 267, "HOME": 268, "END": 269, "CAPS_LOCK": 280,
    "SCROLL_LOCK": 281, "NUM_LOCK": 282, "PRINT_SCREEN": 283, "PAUSE": 284,
    "KP_DECIMAL": 330, "KP_DIVIDE": 331, "KP_MULTIPLY": 332, "KP_SUBTRACT": 333, "KP_ADD": 334,
    "KP_ENTER": 335, "KP_EQUAL": 336, "LEFT_SHIFT": 340, "LEFT_CONTROL": 341, "LEFT_ALT": 342,
    "LEFT_SUPER": 343, "RIGHT_SHIFT": 344, "RIGHT_CONTROL": 345, "RIGHT_ALT": 346,
    "RIGHT_SUPER": 347, "MENU": 348,
}
KEY_CODES: dict[str, int] = dict(_NAMED_KEYS)
KEY_CODES.update({chr(c): c for c in range(ord("A"), ord("Z") + 1)})
KEY_CODES.update({str(d): 48 + d for d in range(10)})
KEY_CODES.update({f"F{n}": 289 + n for n in range(1, 26)})
KEY_CODES.update({f"KP_{d}": 320 + d for d in range(10)})
KEY_NAMES: dict[int, str] = {code: name for name, code in KEY_CODES.items()}

# glfw action codes
RELEASE, PRESS, REPEAT = 0, 1, 2

# glfw modifier bits (GLFW_MOD_*) and the modifier keys that set them
MOD_SHIFT, MOD_CONTROL, MOD_ALT, MOD_SUPER = 0x1, 0x2, 0x4, 0x8
MODIFIER_BITS: dict[int, int] = {
    KEY_CODES[f"{side}_{name}"]: bit
    for name, bit in (("SHIFT", MOD_SHIFT), ("CONTROL", MOD_CONTROL), ("ALT", MOD_ALT), ("SUPER", MOD_SUPER))
    for side in ("LEFT", "RIGHT")
}
SHIFT_KEYS = frozenset(key for key, bit in MODIFIER_BITS.items() if bit == MOD_SHIFT)


def key_code(name: str) -> int:
    """The GLFW key code of a key name without the prefix (``"W"``, ``"PAGE_UP"``); KeyError if unknown."""
    upper = name.upper()
    if upper.startswith("KEY_"):
        upper = upper[4:]
    return KEY_CODES[upper]


def clamp_window_size(width: int, height: int, limit: int = MAX_WINDOW_SIDE) -> tuple[int, int]:
    """A requested window size with each side clamped to 1..``limit`` (0 x anything: minimise, kept)."""
    if width <= 0 or height <= 0:
        return 0, 0
    return min(int(width), limit), min(int(height), limit)


@dataclass(frozen=True, slots=True)
class InputEvent:
    """One input event, scripted or translated from a glfw callback.

    ``type`` is one of :data:`EVENT_TYPES`; the other fields are used by the types that need them
    (``key``: GLFW key code; ``button``: 0 left, 1 right, 2 middle; ``press``: bool for buttons;
    ``x``/``y``: window pixels for mouse moves, offsets for scrolls, size for resizes).
    """

    frame: int
    type: str
    key: int = -1
    button: int = -1
    press: bool = False
    x: float = 0.0
    y: float = 0.0
    char: str = ""
    widget: str = ""
    paths: tuple[str, ...] = ()


@dataclass
class InputScript:
    """Parsed events grouped by frame; :meth:`pop` hands out one frame's events in file order."""

    events: list[InputEvent] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._by_frame: dict[int, list[InputEvent]] = {}
        for event in self.events:
            self._by_frame.setdefault(event.frame, []).append(event)

    @property
    def last_frame(self) -> int:
        """The highest frame with an event (-1 for an empty script)."""
        return max(self._by_frame, default=-1)

    def pop(self, frame: int) -> list[InputEvent]:
        """The events of ``frame`` (removed from the script, so each is applied once)."""
        return self._by_frame.pop(frame, [])

    def __len__(self) -> int:
        return len(self.events)


def _number(obj: dict, key: str, where: str, default: float | None = None) -> float:
    value = obj.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: '{key}' must be a finite number")
    return float(value)


def parse_event(obj: object, where: str = "event") -> InputEvent:
    """One JSON object → :class:`InputEvent`; ValueError naming ``where`` and the problem."""
    if not isinstance(obj, dict):
        raise ValueError(f"{where}: expected a JSON object")
    frame = obj.get("frame")
    if isinstance(frame, bool) or not isinstance(frame, int) or frame < 0:
        raise ValueError(f"{where}: 'frame' must be an integer >= 0")
    kind = obj.get("type")
    if kind not in EVENT_TYPES:
        raise ValueError(f"{where}: 'type' must be one of {', '.join(EVENT_TYPES)}")
    if kind in ("key_down", "key_up"):
        name = obj.get("key")
        if not isinstance(name, str):
            raise ValueError(f"{where}: 'key' must be a GLFW key name such as \"SPACE\"")
        try:
            code = key_code(name)
        except KeyError:
            raise ValueError(f"{where}: unknown key {name!r} (GLFW names without KEY_)") from None
        return InputEvent(frame, kind, key=code, press=kind == "key_down")
    if kind == "mouse_move":
        widget = obj.get("widget")
        if widget is not None:
            if not isinstance(widget, str) or "/" not in widget:
                raise ValueError(f"{where}: 'widget' must be \"panel/label\" as --dump-state lists it")
            fx, fy = _number(obj, "fx", where, 0.5), _number(obj, "fy", where, 0.5)
            if not (0.0 <= fx <= 1.0 and 0.0 <= fy <= 1.0):
                raise ValueError(f"{where}: 'fx' and 'fy' must lie in [0, 1]")
            return InputEvent(frame, kind, x=fx, y=fy, widget=widget)
        return InputEvent(frame, kind, x=_number(obj, "x", where), y=_number(obj, "y", where))
    if kind == "mouse_button":
        button = obj.get("button", "left")
        if button not in MOUSE_BUTTONS:
            raise ValueError(f"{where}: 'button' must be left, right or middle")
        action = obj.get("action")
        if action not in ("press", "release"):
            raise ValueError(f"{where}: 'action' must be press or release")
        return InputEvent(frame, kind, button=MOUSE_BUTTONS[button], press=action == "press")
    if kind == "scroll":
        return InputEvent(
            frame, kind, x=_number(obj, "dx", where, 0.0), y=_number(obj, "dy", where, 0.0)
        )
    if kind == "char":
        text = obj.get("char")
        if not isinstance(text, str) or len(text) != 1:
            raise ValueError(f"{where}: 'char' must be a one-character string")
        return InputEvent(frame, kind, char=text)
    if kind == "drop":
        paths = obj.get("paths")
        if not isinstance(paths, list) or not paths or not all(isinstance(p, str) and p for p in paths):
            raise ValueError(f"{where}: 'paths' must be a list of file paths")
        return InputEvent(frame, kind, paths=tuple(paths))
    if kind == "wait_reload":
        timeout = _number(obj, "timeout", where, 30.0)
        if not 0.0 <= timeout <= 600.0:
            raise ValueError(f"{where}: 'timeout' must lie in [0, 600] seconds")
        return InputEvent(frame, kind, x=timeout)
    if kind == "wipe":
        position = _number(obj, "position", where)
        if not 0.0 <= position <= 1.0:
            raise ValueError(f"{where}: 'position' must lie in [0, 1] (a fraction of the view's width)")
        return InputEvent(frame, kind, x=position)
    width, height = _number(obj, "width", where), _number(obj, "height", where)
    if width < 0 or height < 0 or width != int(width) or height != int(height):
        raise ValueError(f"{where}: 'width' and 'height' must be integers >= 0")
    return InputEvent(frame, kind, x=width, y=height)


def _parse_lines(lines, source: str, stop_frame: int | None, max_events: int) -> InputScript:
    """Events from ``(number, text)`` pairs; reading stops at the first event at ``stop_frame`` or later."""
    events = []
    for number, line in lines:
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{source} line {number}" if source else f"line {number}"
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as error:
            raise ValueError(f"{where}: not valid JSON ({error.msg})") from None
        except RecursionError:
            raise ValueError(f"{where}: nested too deeply to be an input event") from None
        event = parse_event(obj, where)
        if stop_frame is not None and event.frame >= stop_frame:
            break  # past --exit-after: the rest is never applied, so it is not read
        if len(events) >= max_events:
            raise ValueError(
                f"{where}: more than {max_events:,} events"
                + (" before --exit-after" if stop_frame is not None else " (give --exit-after, or split the script)")
            )
        events.append(event)
    events.sort(key=lambda e: e.frame)  # stable: file order within a frame
    return InputScript(events)


def parse_script(
    text: str, source: str = "script", stop_frame: int | None = None, max_events: int = MAX_SCRIPT_EVENTS
) -> InputScript:
    """Parse JSON-lines text into an :class:`InputScript`; ValueError names the line.

    ``stop_frame`` (``--exit-after``): parsing stops at the first event at that frame or later."""
    return _parse_lines(enumerate(text.splitlines(), start=1), source, stop_frame, max_events)


def _file_lines(handle, path: Path):
    """``(number, text)`` for each line of a binary file, read one line at a time."""
    number = 0
    while True:
        raw = handle.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        number += 1
        if len(raw) > MAX_LINE_BYTES:
            raise InputError(f"line {number}: longer than {MAX_LINE_BYTES:,} bytes (expected JSON lines of input events)", path)
        try:
            yield number, raw.decode("utf-8")
        except UnicodeDecodeError:
            raise InputError(f"line {number}: is not UTF-8 text (expected JSON lines of input events)", path) from None


def load_script(
    path: str | Path, stop_frame: int | None = None, max_events: int = MAX_SCRIPT_EVENTS
) -> InputScript:
    """Stream and parse an input script file (an empty one is fine); InputError names the file and line.

    The file must be a regular file (a FIFO or a device such as /dev/zero is refused, never
    read); ``stop_frame`` (``--exit-after``) ends reading at the first event at that frame or later.
    """
    path = Path(path)
    with open_input_file(path, allow_empty=True) as handle:
        try:
            return _parse_lines(_file_lines(handle, path), "", stop_frame, max_events)
        except ValueError as error:
            raise InputError(str(error), path) from None
        except OSError as error:
            raise InputError(f"cannot be read ({error.strerror or error})", path) from None
