"""Shared pytest fixtures. Keep each fixture small and documented; window tests use ``xvfb_env``."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session")
def xvfb_display():
    """A private Xvfb server (1600x1000x24) for the whole session; yields its DISPLAY string (":N")."""
    from bumptool.viewer.xvfb import start_xvfb, stop_xvfb, xvfb_available

    if not xvfb_available():
        pytest.fail("Xvfb is not installed: run `make setup` (make test installs it)")
    process, display = start_xvfb()
    try:
        yield display
    finally:
        stop_xvfb(process)


@pytest.fixture(scope="session")
def xvfb_env(xvfb_display):
    """os.environ for a subprocess that should open its windows on the private Xvfb server."""
    env = dict(os.environ)
    env["DISPLAY"] = xvfb_display
    env.pop("WAYLAND_DISPLAY", None)
    return env


@pytest.fixture(scope="module")
def egl_renderer(tmp_path_factory):
    """The one EGL context of the GL tests: a :class:`bumptool.render.renderer.Renderer` on its
    own context for one test module, with derived normal maps cached in a temporary folder
    (BUMPTOOL_CACHE, restored afterwards). Every test that uses it, directly or through another
    fixture, must leave no GL error behind (``_no_gl_error_left``)."""
    from bumptool.render import headless
    from bumptool.render.renderer import Renderer

    old = os.environ.get("BUMPTOOL_CACHE")
    os.environ["BUMPTOOL_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    ctx = headless.create_context()
    renderer = Renderer(ctx)
    yield renderer
    renderer.release()
    ctx.release()
    if old is None:
        os.environ.pop("BUMPTOOL_CACHE", None)
    else:
        os.environ["BUMPTOOL_CACHE"] = old


@pytest.fixture(autouse=True)
def _no_gl_error_left(request):
    """After each test whose fixtures include ``egl_renderer``: no GL error is left on its context
    (the check runs after the test's own fixtures are torn down)."""
    yield
    if "egl_renderer" in request.fixturenames:
        assert request.getfixturevalue("egl_renderer").ctx.error == "GL_NO_ERROR"
