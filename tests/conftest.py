"""Shared pytest fixtures. Keep each fixture small and documented; window tests use ``xvfb_env``."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session")
def xvfb_display():
    """A private Xvfb server (1600x1000x24) for the whole session; yields its DISPLAY string (":N")."""
    from bumptool.viewer.xvfb import start_xvfb, stop_xvfb, xvfb_available

    if not xvfb_available():
        pytest.skip("Xvfb is not installed (make setup installs it)")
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
