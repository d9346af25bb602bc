"""The viewer's glfw window: an OpenGL 4.1+ core context (4.6 tried first; 4.0+ runs tessellation), moderngl on it, and the glfw plumbing (callbacks, cursor, sizes, swap) the viewer drives."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Protocol

from bumptool.errors import BumptoolError

# Tried in order; the first the driver grants wins. 4.0+ runs tessellation, 4.1 is the floor.
CONTEXT_VERSIONS = ((4, 6), (4, 5), (4, 3), (4, 1))


class DisplayError(BumptoolError):
    """No window can be opened here (no display, or no OpenGL 4.1 core context)."""


HEADLESS_HINT = "use `bumptool render` to render images headless"


class WindowHandlers(Protocol):
    """What :meth:`GlfwWindow.attach` routes glfw's callbacks to (the viewer's ``on_*`` handlers)."""

    def on_key(self, key: int, action: int, mods: int = 0) -> None: ...
    def on_char(self, codepoint: int) -> None: ...
    def on_cursor_pos(self, x: float, y: float) -> None: ...
    def on_mouse_button(self, button: int, action: int, mods: int = 0) -> None: ...
    def on_scroll(self, dx: float, dy: float) -> None: ...
    def on_drop(self, paths) -> None: ...
    def on_window_size(self, width: int, height: int) -> None: ...
    def on_framebuffer_size(self, width: int, height: int) -> None: ...
    def request_close(self) -> None: ...


@dataclass
class GlfwWindow:
    """An open glfw window with its moderngl context: the platform side the viewer drives
    (events in, frames out), with no viewer logic of its own."""

    handle: Any
    ctx: Any
    gl_version: tuple[int, int]

    def attach(self, handlers: WindowHandlers, user_input: bool = True) -> None:
        """Route glfw's callbacks to ``handlers``, without glfw's window argument (and scancode).

        ``user_input=False`` (an input script is the only input): keyboard, pointer, button,
        scroll and drop events are ignored, since real events, such as the warp glfw makes when
        it hides the cursor, would make a replay non-deterministic; size changes and close
        requests still arrive."""
        import glfw

        def user(callback):
            return callback if user_input else (lambda *args: None)

        handle = self.handle
        glfw.set_key_callback(handle, user(lambda w, key, sc, action, mods: handlers.on_key(key, action, mods)))
        glfw.set_char_callback(handle, user(lambda w, code: handlers.on_char(code)))
        glfw.set_cursor_pos_callback(handle, user(lambda w, x, y: handlers.on_cursor_pos(x, y)))
        glfw.set_mouse_button_callback(
            handle, user(lambda w, button, action, mods: handlers.on_mouse_button(button, action, mods))
        )
        glfw.set_scroll_callback(handle, user(lambda w, dx, dy: handlers.on_scroll(dx, dy)))
        glfw.set_window_size_callback(handle, lambda w, width, height: handlers.on_window_size(width, height))
        glfw.set_framebuffer_size_callback(handle, lambda w, width, height: handlers.on_framebuffer_size(width, height))
        glfw.set_window_close_callback(handle, lambda w: handlers.request_close())
        glfw.set_drop_callback(handle, user(lambda w, paths: handlers.on_drop(paths)))

    def imgui_renderer(self):
        """Dear ImGui's glfw renderer on this window; its input callbacks are left to :meth:`attach`'s handlers."""
        from imgui_bundle.python_backends.glfw_backend import GlfwRenderer

        return GlfwRenderer(self.handle, attach_callbacks=False)

    def content_scale(self) -> float:
        """The monitor's content (DPI) scale, at least 1."""
        import glfw

        return max(1.0, *glfw.get_window_content_scale(self.handle))

    def framebuffer_size(self) -> tuple[int, int]:
        import glfw

        return tuple(glfw.get_framebuffer_size(self.handle))

    def window_size(self) -> tuple[int, int]:
        import glfw

        return tuple(glfw.get_window_size(self.handle))

    def poll_events(self) -> None:
        """Deliver the pending events to the attached handlers."""
        import glfw

        glfw.poll_events()

    def wait_events(self, timeout: float) -> None:
        """Sleep until an event arrives or ``timeout`` seconds pass (nothing to draw meanwhile)."""
        import glfw

        glfw.wait_events_timeout(timeout)

    def should_close(self) -> bool:
        import glfw

        return bool(glfw.window_should_close(self.handle))

    def swap_buffers(self) -> None:
        import glfw

        glfw.swap_buffers(self.handle)

    def set_title(self, title: str) -> None:
        import glfw

        glfw.set_window_title(self.handle, title)

    def capture_cursor(self, captured: bool) -> None:
        """Hide the cursor and report unbounded (raw where supported) motion, or free it again."""
        import glfw

        glfw.set_input_mode(self.handle, glfw.CURSOR, glfw.CURSOR_DISABLED if captured else glfw.CURSOR_NORMAL)
        if captured and glfw.raw_mouse_motion_supported():
            glfw.set_input_mode(self.handle, glfw.RAW_MOUSE_MOTION, True)

    def minimise(self) -> None:
        import glfw

        glfw.iconify_window(self.handle)

    def set_size(self, width: int, height: int) -> None:
        """Restore a minimised window, then ask for ``width`` x ``height`` screen coordinates."""
        import glfw

        if glfw.get_window_attrib(self.handle, glfw.ICONIFIED):
            glfw.restore_window(self.handle)
        glfw.set_window_size(self.handle, int(width), int(height))

    def close(self) -> None:
        import glfw

        if self.handle is not None:
            glfw.destroy_window(self.handle)
            self.handle = None
        glfw.terminate()


def open_window(width: int, height: int, title: str, vsync: bool = False, visible: bool = True) -> GlfwWindow:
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
    return GlfwWindow(handle=handle, ctx=ctx, gl_version=(code // 100, (code // 10) % 10))
