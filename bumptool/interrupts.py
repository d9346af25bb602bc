"""SIGINT and SIGTERM: raised as :class:`Interrupted` so every ``finally`` cleans up, then exit 130 / 143.

The CLI calls :func:`install` first thing. From then on either signal raises
:class:`Interrupted` (a ``KeyboardInterrupt``) in the main thread, wherever it is: temporary
outputs are removed by :func:`bumptool.fileio.atomic_output`, worker processes are stopped by
their owners' ``finally`` blocks, and the CLI prints one line and exits ``128 + signal``.
Code that runs Python inside C callbacks (the viewer's glfw loop, where an exception raised
in a callback would be lost) uses :func:`deferred` and checks for a pending signal once a frame.
Code that waits in the main thread for another thread or process waits in :func:`slices`, so a
signal the kernel handed to some other thread still interrupts it at once (see :func:`check`).
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Callable, Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)
SLICE = 0.1  # seconds: the longest a wait in :func:`slices` leaves a signal unhandled

_state: dict[str, object] = {"installed": False, "received": None, "defer": False}


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived; ``exit_code`` is 128 + the signal number (130, 143)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
        self.exit_code = 128 + signum


def _handler(signum: int, frame) -> None:
    _state["received"] = signum
    if not _state["defer"]:
        raise Interrupted(signum)


def install() -> None:
    """Handle SIGINT and SIGTERM alike from now on (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for signum in SIGNALS:
        signal.signal(signum, _handler)
    _state["installed"] = True


def received() -> int | None:
    """The signal that arrived since :func:`install` (the last one), or None."""
    return _state["received"]  # type: ignore[return-value]


def raise_if_received() -> None:
    """Raise :class:`Interrupted` if a signal arrived since :func:`install`, even one that code
    catching ``BaseException`` (a library's loader) swallowed: call it before committing a result."""
    if _state["installed"] and _state["received"] is not None:
        raise Interrupted(_state["received"])  # type: ignore[arg-type]


@contextlib.contextmanager
def deferred() -> Iterator[Callable[[], None]]:
    """Within the block a signal is only recorded; call the yielded ``check()`` at safe points,
    which raises :class:`Interrupted` once one has arrived. A signal recorded before the block
    is raised on entry. Without :func:`install` (library use) nothing is changed."""

    def check() -> None:
        if _state["installed"] and _state["received"] is not None:
            raise Interrupted(_state["received"])  # type: ignore[arg-type]

    check()
    previous = _state["defer"]
    _state["defer"] = True
    try:
        yield check
    finally:
        _state["defer"] = previous
    check()


def check() -> None:
    """Run the Python handler of a signal that arrived on another thread (in the main thread;
    elsewhere a no-op).

    A SIGINT sent to the process goes to any of its threads that does not block it: a plugin's
    or a reader thread, a native library's worker, or whichever thread runs while the main thread
    briefly blocks signals (around ``fork`` or a thread's creation). That thread's C handler only
    marks the signal pending: on POSIX, CPython (3.11) neither wakes the main thread nor tells
    its loop to look, so a main thread blocked on a lock or a queue would miss a Ctrl-C for as long
    as it waits. ``signal.pthread_sigmask`` runs pending handlers on its way out, so this raises
    :class:`Interrupted` (or KeyboardInterrupt, without :func:`install`) here."""
    if hasattr(signal, "pthread_sigmask") and threading.current_thread() is threading.main_thread():
        signal.pthread_sigmask(signal.SIG_BLOCK, ())  # blocks nothing; runs what is pending
    # (Windows has no pthread_sigmask, and needs none: CPython there always tells the main
    # thread's loop about a signal, whichever thread received it.)


def slices(timeout: float | None) -> Iterator[float]:
    """The pieces, of at most :data:`SLICE` seconds, of a wait of ``timeout`` seconds (None:
    for ever), calling :func:`check` before each: ``for piece in slices(t): if event.wait(piece):
    break`` (its ``else`` runs when the time is up)."""
    deadline = None if timeout is None else time.monotonic() + timeout
    first = True
    while True:
        check()
        left = None if deadline is None else deadline - time.monotonic()
        if left is not None and left <= 0 and not first:
            return
        first = False  # a wait of 0 s (or less) still looks once, as ``event.wait(0)`` does
        yield SLICE if left is None else max(0.0, min(SLICE, left))
