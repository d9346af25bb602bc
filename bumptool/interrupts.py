"""SIGINT and SIGTERM: raised as :class:`Interrupted` so every ``finally`` cleans up, then exit 130 / 143.

The CLI calls :func:`install` first thing. From then on either signal raises
:class:`Interrupted` (a ``KeyboardInterrupt``) in the main thread, wherever it is: temporary
outputs are removed by :func:`bumptool.fileio.atomic_output`, worker processes are stopped by
their owners' ``finally`` blocks, and the CLI prints one line and exits ``128 + signal``.
Code that runs Python inside C callbacks (the viewer's glfw loop, where an exception raised
in a callback would be lost) uses :func:`deferred` and checks for a pending signal once a frame.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)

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
