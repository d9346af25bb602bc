"""Error types shared by every layer: a user error names the file and the problem and exits 2."""

from __future__ import annotations

import math
from pathlib import Path


class BumptoolError(Exception):
    """A problem with the user's input (exit code 2): one line naming the file and the problem."""

    exit_code = 2

    def __init__(self, message: str, path: str | Path | None = None):
        self.path = Path(path) if path is not None else None
        self.problem = message
        super().__init__(f"{self.path}: {message}" if self.path is not None else message)


class InputError(BumptoolError):
    """An input file is missing, unreadable, malformed or unusable."""


class OutputError(BumptoolError):
    """The output path is unusable (exists without --force, equals the input, ...)."""


def check_choice(name: str, value: object, choices: tuple) -> object:
    """``value`` if it is one of ``choices``, else ValueError: "unknown NAME VALUE (known: ...)"
    (the CLI turns it into an InputError naming its option; the scene reader has its own message,
    naming the key)."""
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r} (known: {', '.join(map(str, choices))})")
    return value


def check_number(
    name: str,
    value: float,
    *,
    above: float | None = None,
    at_least: float | None = None,
    nonzero: bool = False,
    what: str = "number",
    error: type[Exception] = ValueError,
) -> None:
    """Raise ``error`` unless ``value`` is finite and within its bound: "NAME must be a finite
    [non-zero] WHAT [> ABOVE | >= AT_LEAST], not VALUE". ``error`` is :class:`InputError` where
    the number is the user's (``name`` is then the option that set it)."""
    if (
        math.isfinite(value)
        and (above is None or value > above)
        and (at_least is None or value >= at_least)
        and not (nonzero and value == 0)
    ):
        return
    bound = f" > {above:g}" if above is not None else f" >= {at_least:g}" if at_least is not None else ""
    raise error(f"{name} must be a finite {'non-zero ' if nonzero else ''}{what}{bound}, not {value}")
