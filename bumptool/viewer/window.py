"""The viewer's glfw window: an OpenGL 4.1+ core context (4.5 tried first, for tessellation) and moderngl on it."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from bumptool.errors import BumptoolError

# Tried in order; the first the driver grants wins. 4.0+ runs tessellation, 4.1 is the floor.
CONTEXT_VERSIONS = ((4, 6), (4, 5), (4, 3), (4, 1))


class DisplayError(BumptoolError):
    """No window can be opened here (no display, or no OpenGL 4.1 core context)."""


HEADLESS_HINT = "use `bumptool render` to render images headless"


@dataclass
class Window:
    """An open glfw window with its moderngl context."""

    handle: Any
    ctx: Any
    gl_version: tuple[int, int]

    def framebuffer_size(self) -> tuple[int, int]:
        import glfw

        return tuple(glfw.get_framebuffer_size(self.handle))

    def window_size(self) -> tuple[int, int]:
        import glfw

        return tuple(glfw.get_window_size(self.handle))

    def close(self) -> None:
        import glfw

        if self.handle is not None:
            glfw.destroy_window(self.handle)
            self.handle = None
        glfw.terminate()


def open_window(width: int, height: int, title: str, vsync: bool = False, visible: bool = True) -> Window:
    """Open a window with the highest of :data:`CONTEXT_VERSIONS` the driver grants.

    Raises :class:`DisplayError` (exit 2, one line) when there is no display or no 4.1 core
    context; the message points to ``bumptool render``.
    """
    import glfw

    errors: list[str] = []
    glfw.ERROR_REPORTING = "ignore"
    glfw.set_error_callback(lambda code, text: errors.append(text.decode() if isinstance(text, bytes) else str(text)))
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise DisplayError(f"no display available (DISPLAY is not set); {HEADLESS_HINT}")
    if not glfw.init():
        detail = errors[-1] if errors else "glfw could not initialise"
        raise DisplayError(f"no display available ({detail}); {HEADLESS_HINT}")
    handle = None
    for major, minor in CONTEXT_VERSIONS:
        glfw.default_window_hints()
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, major)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, minor)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.VISIBLE, visible)
        handle = glfw.create_window(int(width), int(height), title, None, None)
        if handle:
            break
    if not handle:
        detail = errors[-1] if errors else "no OpenGL 4.1 core context"
        glfw.terminate()
        raise DisplayError(f"cannot open an OpenGL 4.1 core window ({detail}); {HEADLESS_HINT}")
    glfw.make_context_current(handle)
    glfw.swap_interval(1 if vsync else 0)
    import moderngl

    try:
        ctx = moderngl.create_context(require=410)
    except Exception as error:  # noqa: BLE001 - driver-specific failure types
        glfw.destroy_window(handle)
        glfw.terminate()
        raise DisplayError(f"cannot use the window's OpenGL context ({error}); {HEADLESS_HINT}") from None
    code = ctx.version_code
    return Window(handle=handle, ctx=ctx, gl_version=(code // 100, (code // 10) % 10))
