"""A private Xvfb X server for window tests, benchmarks and screenshots on machines without a screen."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import time
from collections.abc import Iterator


def xvfb_available() -> bool:
    return shutil.which("Xvfb") is not None


def start_xvfb(screen: str = "1600x1000x24", timeout: float = 20.0) -> tuple[subprocess.Popen, str]:
    """Start Xvfb on a display number it picks itself (``-displayfd``), so parallel runs never collide.

    Returns the process and its DISPLAY string (":N"); RuntimeError if it does not come up.
    """
    read_fd, write_fd = os.pipe()
    process = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write_fd), "-screen", "0", screen, "-nolisten", "tcp", "-noreset"],
        pass_fds=(write_fd,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write_fd)
    number = b""
    deadline = time.monotonic() + timeout
    try:
        while not number.endswith(b"\n") and time.monotonic() < deadline:
            chunk = os.read(read_fd, 16)
            if not chunk:
                break
            number += chunk
    finally:
        os.close(read_fd)
    if not number.strip().isdigit():
        stop_xvfb(process)
        raise RuntimeError("Xvfb did not report a display number")
    return process, f":{number.strip().decode()}"


def stop_xvfb(process: subprocess.Popen) -> None:
    process.terminate()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


@contextlib.contextmanager
def xvfb(screen: str = "1600x1000x24") -> Iterator[str]:
    """Context manager: a private Xvfb for the block; yields its DISPLAY string."""
    process, display = start_xvfb(screen)
    try:
        yield display
    finally:
        stop_xvfb(process)
