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


def confined_path(base_dir: str | Path, relative: str, source: str | Path | None = None) -> Path:
    """``relative`` (a path a model file names: a glTF URI, already percent-decoded, an OBJ
    ``mtllib``, an MTL map) resolved inside ``base_dir``'s folder tree, symlinks followed.

    Raises ``InputError`` naming ``relative`` (and the file ``source`` that named it) for an
    absolute path, a ``..`` or symlink escape from ``base_dir``, anything under ``/proc``, a NUL
    byte, or an existing target that is not a regular file (a device, FIFO, socket, folder).
    A target that does not exist is returned as is: the caller decides whether that is an
    error or a notice.
    """
    where = source if source is not None else base_dir
    text = str(relative)
    if "\0" in text or not text.strip():
        raise InputError(f"names an invalid path {text!r}; refused", where)
    if text.startswith(("/", "\\")) or (len(text) > 1 and text[1] == ":" and text[0].isalpha()):
        raise InputError(
            f"names the absolute path '{text}'; only paths inside the model's folder are read",
            where,
        )
    base = Path(base_dir).resolve()
    try:
        target = (base / text).resolve()
    except (OSError, RuntimeError) as error:  # a symlink loop
        raise InputError(f"names '{text}', which cannot be resolved ({error})", where) from None
    if target != base and base not in target.parents:
        raise InputError(f"names '{text}', which lies outside the model's folder; refused", where)
    if target.parts[1:2] == ("proc",):
        raise InputError(f"names '{text}', which lies under /proc; refused", where)
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        return target
    except OSError as error:
        raise InputError(
            f"names '{text}', which cannot be read ({error.strerror or error})", where
        ) from None
    import stat

    if not stat.S_ISREG(mode):
        kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device file" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
                else "not a regular file")
        raise InputError(f"names '{text}', which is {kind}; refused", where)
    return target
