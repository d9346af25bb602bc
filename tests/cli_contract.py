"""The CLI's contract for a user error (../shared/STYLE.md, CLI), checked in one place: exit
code 2, exactly one line on stderr, ``error: ...`` naming the file and the problem, no traceback;
nothing written (no output, no temporary file beside it) and every input left as it was."""

from __future__ import annotations

import hashlib
import os
import stat
import subprocess
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Snapshot:
    """A folder's contents at one moment: relative name -> SHA-256 of the bytes (regular files)
    or the file type (anything else: folders, links, FIFOs, devices, never opened)."""

    folder: Path
    contents: dict[str, str | int]


def snapshot(folder: Path) -> Snapshot:
    contents: dict[str, str | int] = {}
    for path in sorted(folder.rglob("*")):
        mode = path.lstat().st_mode
        contents[str(path.relative_to(folder))] = (
            hashlib.sha256(path.read_bytes()).hexdigest() if stat.S_ISREG(mode) else stat.S_IFMT(mode)
        )
    return Snapshot(folder, contents)


def assert_refused(result: subprocess.CompletedProcess, *words: str, unchanged: Snapshot | None = None,
                   absent: Iterable[Path] = (), stdout: str | None = None) -> str:
    """Assert that the command ``result`` was refused as a user error: exit code 2, one stderr
    line starting ``error: `` and holding every one of ``words``, no traceback on either stream;
    with ``unchanged``, its folder holds exactly what it held then; no path of ``absent`` exists;
    with ``stdout``, that was the whole standard output. Returns the line."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    for word in words:
        assert word in lines[0], (word, lines[0])
    if stdout is not None:
        assert result.stdout == stdout
    for path in absent:  # (lexists: a dangling link counts; a name too long to exist does not)
        assert not os.path.lexists(path), f"{path} was left behind"
    if unchanged is not None:
        assert snapshot(unchanged.folder) == unchanged, "a refused command changed its folder"
    return lines[0]
