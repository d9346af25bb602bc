"""The viewer's key bindings and their help, in one place: the handlers, the F1 panel and ``bumptool view --help`` read them here.

Key names are GLFW's without the ``KEY_`` prefix (as :data:`bumptool.viewer.events.KEY_CODES`
and input scripts spell them). Pure Python with no imports, so the CLI can build its help from
:data:`KEY_HELP` without loading the viewer.
"""

from __future__ import annotations

# Both modes, even while a text field has the keyboard (there SPACE and ESCAPE go to the field).
GUI_HOLD = "SPACE"  # held: GUI_mode; released: move_mode
QUIT = "ESCAPE"
HELP = "F1"
RELOAD = "F5"
SCREENSHOT = "F12"
# Both modes, outside text fields.
TECHNIQUE_KEYS = tuple("123456789")  # the n-th technique for the selected object (Shift: all)
FLICKER_TOGGLE = "T"
HIDE_GUI = "H"
CAMERA_MODE = "C"
FRAME = "F"  # Shift+F: the whole scene
# move_mode only.
RESET_CAMERA = "R"
# Held keys, as (positive, negative) pairs per axis, applied every move_mode frame.
FLY_AXES = (("W", "S"), ("D", "A"), ("E", "Q"))  # forward, right, up
LIGHT_AXES = (("RIGHT", "LEFT"), ("UP", "DOWN"), ("PAGE_UP", "PAGE_DOWN"))  # camera-relative right, forward; world up

# (keys, what they do): the F1 help panel's rows and the key list of `bumptool view --help`,
# spelled from the bindings above so that a changed binding changes its help.
(_FORWARD, _BACK), (_RIGHT, _LEFT), (_UP, _DOWN) = FLY_AXES
(_L_RIGHT, _L_LEFT), (_L_FORWARD, _L_BACK), (_L_UP, _L_DOWN) = LIGHT_AXES
KEY_HELP = (
    (f"{GUI_HOLD} (hold)", "GUI_mode: the mouse drives the panels"),
    ("mouse", "look around (move_mode)"),
    (f"{_FORWARD} / {_BACK}", "move forward / back"),
    (f"{_LEFT} / {_RIGHT}", "move left / right"),
    (f"{_DOWN} / {_UP}", "move down / up"),
    ("scroll", "zoom (field of view)"),
    ("arrows" if {_L_RIGHT, _L_LEFT, _L_FORWARD, _L_BACK} == {"RIGHT", "LEFT", "UP", "DOWN"}
     else f"{_L_LEFT} / {_L_RIGHT} / {_L_FORWARD} / {_L_BACK}", "move the selected light (camera-relative)"),
    (f"{_L_UP} / {_L_DOWN}", "move the selected light up / down"),
    ("drag a light's gizmo", "move that light (GUI_mode)"),
    (RESET_CAMERA, "reset the camera"),
    (CAMERA_MODE, "orbit camera / fly camera"),
    ("orbit: drag", "turn round the target (Shift+drag or middle-drag: pan; scroll: dolly)"),
    ("orbit: double-click", "orbit round the point under the cursor"),
    (f"{FRAME} / Shift+{FRAME}", "frame the selected object / the whole scene"),
    (f"{TECHNIQUE_KEYS[0]} ... {TECHNIQUE_KEYS[-1]}", "the n-th technique for the selected object (Shift: all objects)"),
    (FLICKER_TOGGLE, f"toggle between the last two techniques (after {TECHNIQUE_KEYS[0]} ... {TECHNIQUE_KEYS[-1]})"),
    ("drag the divider", "move the A/B wipe (GUI_mode)"),
    (HIDE_GUI, "hide / show all GUI (panels, overlay, labels)"),
    (HELP, "show / hide this help"),
    (RELOAD, "recompile the shaders of the techniques in use (edits are picked up by themselves unless --no-watch)"),
    (SCREENSHOT, "save a screenshot PNG"),
    (QUIT, "quit"),
)


def key_help_text(indent: str = "  ") -> str:
    """:data:`KEY_HELP` as aligned lines of plain text, one key (or gesture) per line."""
    width = max(len(keys) for keys, _ in KEY_HELP)
    return "\n".join(f"{indent}{keys.ljust(width)}  {action}" for keys, action in KEY_HELP)
