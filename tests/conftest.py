"""Shared pytest fixtures. Keep each fixture small and documented; window tests use ``xvfb_display``."""

from __future__ import annotations

import os
import shutil
import subprocess
import time

import pytest


def _start_xvfb(screen: str = "1600x1000x24") -> tuple[subprocess.Popen, str]:
    """Start Xvfb on a display number it picks itself (``-displayfd``), so parallel runs never collide."""
    read_fd, write_fd = os.pipe()
    process = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write_fd), "-screen", "0", screen, "-nolisten", "tcp", "-noreset"],
        pass_fds=(write_fd,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write_fd)
    number = b""
    deadline = time.monotonic() + 20.0
    try:
        while not number.endswith(b"\n") and time.monotonic() < deadline:
            chunk = os.read(read_fd, 16)
            if not chunk:
                break
            number += chunk
    finally:
        os.close(read_fd)
    if not number.strip().isdigit():
        process.kill()
        process.wait()
        raise RuntimeError("Xvfb did not report a display number")
    return process, f":{number.strip().decode()}"


@pytest.fixture(scope="session")
def xvfb_display():
    """A private Xvfb server (1600x1000x24) for the whole session; yields its DISPLAY string (":N")."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (make setup installs it)")
    process, display = _start_xvfb()
    try:
        yield display
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@pytest.fixture
def xvfb_env(xvfb_display):
    """os.environ for a subprocess that should open its windows on the private Xvfb server."""
    env = dict(os.environ)
    env["DISPLAY"] = xvfb_display
    env.pop("WAYLAND_DISPLAY", None)
    return env
