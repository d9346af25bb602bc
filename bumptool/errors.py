"""Error types shared by every layer: a user error names the file and the problem and exits 2."""

from __future__ import annotations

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
