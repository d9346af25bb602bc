"""Helpers for testing a technique plugin: a headless GL context, one-call renders, and a
plugin registered for one test only.

A plugin's test is a few lines::

    from bumptool.testing import render_technique

    def test_toon_renders():
        image = render_technique("toon", params={"bands": 4}, size=(128, 96))
        assert image.shape == (96, 128, 3)

With ``pytest_plugins = ["bumptool.testing"]`` in a ``conftest.py`` the fixtures below are
available too: ``bumptool_context`` (a session-wide EGL context, checked for GL errors after
each test) and ``bumptool_plugin`` (``bumptool_plugin(module_or_path)`` registers a plugin
for the test and returns the registry).

Rendering uses the process-wide registry (installed plugins, ``BUMPTOOL_PLUGIN_PATH`` and the
CLI's ``--plugin``) unless :func:`use_plugin` is active or ``registry=`` is given.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

_CONTEXT = None


def headless_context():
    """A standalone EGL context shared by every helper in this process (created on first use)."""
    global _CONTEXT
    if _CONTEXT is None:
        from bumptool.render import headless

        _CONTEXT = headless.create_context()
    return _CONTEXT


def render_technique(
    name: str,
    scene: Any = None,
    params: Mapping[str, Any] | None = None,
    size: tuple[int, int] = (128, 128),
    *,
    registry=None,
    ctx=None,
):
    """Render one frame with every object of ``scene`` drawn by technique ``name``.

    ``scene``: None (the default plane/sphere/teapot scene), a :class:`bumptool.render.scene.Scene`
    or a scene/mesh path. ``params`` are checked against the technique's declaration. Returns an
    (height, width, 3) uint8 array, row 0 at the top. Raises :class:`bumptool.BumptoolError` when
    the technique is unknown, failed to load (the message says which plugin and where) or cannot
    run (its shader log included), or when an object could not be drawn.
    """
    from bumptool.render.check import technique_frame
    from bumptool.render.programs import TechniqueUnavailable
    from bumptool.render.registry import default_registry
    from bumptool.render.renderer import make_renderer

    registry = registry if registry is not None else default_registry()
    registry.get(name)  # an InputError saying why the technique is missing
    renderer = make_renderer(ctx if ctx is not None else headless_context(), registry)
    try:
        usable, reason = renderer.technique_status(name)
        if not usable:
            raise TechniqueUnavailable(reason)
        result = technique_frame(renderer, name, scene, params, size)
        failed = [o for o in result.objects if o.get("error")]
        if failed:
            raise TechniqueUnavailable("; ".join(f"object {o['name']!r}: {o['error']}" for o in failed))
        return result.image
    finally:
        renderer.release()


@contextlib.contextmanager
def use_plugin(plugin: ModuleType | object | str | Path, name: str | None = None, *, entry_points: bool = True) -> Iterator:
    """Within the block, the process-wide registry is the installed plugins (unless
    ``entry_points=False``) plus ``plugin``: a module or object with hook implementations, or
    the path of a plugin module file or package folder. Yields the registry (its records show
    how the plugin loaded)."""
    from bumptool.render import registry as plugin_registry

    if isinstance(plugin, (str, Path)):
        registry = plugin_registry.load_plugins(paths=[plugin], entry_points=None if entry_points else [])
    else:
        label: str = name or getattr(plugin, "__name__", None) or type(plugin).__name__
        registry = plugin_registry.load_plugins(paths=[], extra=[(label, plugin)], entry_points=None if entry_points else [])
    saved = plugin_registry._DEFAULT
    plugin_registry._DEFAULT = registry
    try:
        yield registry
    finally:
        plugin_registry._DEFAULT = saved


pytest: ModuleType | None
try:  # pytest fixtures, when pytest is importable (``pytest_plugins = ["bumptool.testing"]``)
    import pytest
except ImportError:  # pragma: no cover - the helpers above work without pytest
    pytest = None

if pytest is not None:

    @pytest.fixture(scope="session")
    def _bumptool_session_context():
        return headless_context()

    @pytest.fixture
    def bumptool_context(_bumptool_session_context):
        """The shared EGL context; the test fails if it leaves a GL error behind."""
        ctx = _bumptool_session_context
        ctx.error  # noqa: B018 - reading clears a stale error
        yield ctx
        assert ctx.error == "GL_NO_ERROR"

    @pytest.fixture
    def bumptool_plugin():
        """``bumptool_plugin(module_or_path)`` registers a plugin for this test; returns the registry."""
        with contextlib.ExitStack() as stack:
            yield lambda plugin, name=None: stack.enter_context(use_plugin(plugin, name))


__all__ = ["headless_context", "render_technique", "use_plugin"]
