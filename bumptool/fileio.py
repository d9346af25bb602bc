"""Safe file output: write to a temporary file beside the target, then rename over it."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from bumptool.errors import InputError, OutputError


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success rename it to ``path``.

    On any exception (including KeyboardInterrupt) the temporary file is removed, so an
    interrupted write never leaves a partial file at ``path``.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError("the output folder does not exist", folder)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
    except OSError as error:
        raise OutputError(f"cannot write here ({error.strerror or error})", path) from error
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp makes 0600 files; give the result the permissions a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def check_input_file(path: str | Path) -> Path:
    """Return ``path`` if it is a readable, non-empty regular file, else raise InputError."""
    path = Path(path)
    try:
        return _check_input_file(path)
    except OSError as error:
        raise InputError(f"cannot be read ({error.strerror or error})", path) from error


def _check_input_file(path: Path) -> Path:
    if not path.exists():
        raise InputError("no such file", path)
    if path.is_dir():
        raise InputError("is a directory, not a file", path)
    if not os.access(path, os.R_OK):
        raise InputError("is not readable", path)
    if path.stat().st_size == 0:
        raise InputError("is empty (0 bytes)", path)
    return path


def check_output_path(output: str | Path, inputs: list[str | Path], force: bool) -> Path:
    """Validate an output path: not one of the inputs, and not existing unless ``force``."""
    output = Path(output)
    try:
        return _check_output_path(output, inputs, force)
    except OSError as error:
        raise OutputError(f"cannot be written ({error.strerror or error})", output) from error


def _check_output_path(output: Path, inputs: list[str | Path], force: bool) -> Path:
    for item in inputs:
        item = Path(item)
        if item.exists() and output.exists() and os.path.samefile(item, output):
            raise OutputError("the output path is the input file; choose another output", output)
        if output.resolve() == item.resolve():
            raise OutputError("the output path is the input file; choose another output", output)
    if output.is_dir():
        raise OutputError("the output path is a directory", output)
    if output.exists() and not force:
        raise OutputError("already exists (use --force to overwrite)", output)
    return output


def check_png_job(source: str | Path, out: str | Path, force: bool, command: str) -> tuple[Path, Path]:
    """Validate a one-image-in, one-PNG-out job before any work: ``source`` is a readable
    non-empty file, ``out`` ends in .png, is not ``source``, its folder exists and it does not
    exist unless ``force``. ``command`` names the command in the messages (``"bake height"``).
    Returns ``(source, out)`` as Paths; raises InputError / OutputError."""
    try:
        source = check_input_file(source)
    except OSError as error:  # e.g. a name too long to stat
        raise InputError(f"cannot be read ({error.strerror or error})", source) from None
    try:
        target = check_output_path(out, [source], force)
    except OSError as error:
        raise OutputError(f"cannot be written ({error.strerror or error})", out) from None
    if target.suffix.lower() != ".png":
        raise OutputError(f"the output must be a .png file ({command} writes PNG)", target)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"the output folder {folder} does not exist", target)
    return source, target
