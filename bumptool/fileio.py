"""Safe file output: write to a temporary file beside the target, then link or rename it into place."""

from __future__ import annotations

import contextlib
import errno
import os
import random
import stat
import time
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from bumptool import interrupts
from bumptool.errors import InputError, OutputError

# A temporary output is ``.NAME.XXXXXXXX.part`` (8 random characters, as tempfile.mkstemp's).
_random = random.SystemRandom()
_PART_CHARS = frozenset("abcdefghijklmnopqrstuvwxyz0123456789_")
_PART_RANDOM = 8
STALE_PART_SECONDS = 600.0  # a .part file of ours this old is left over from a killed write

# Outputs the user named, by absolute path: True when check_output_path found the path new and
# ``force`` was not given, so it must be created exclusively (a file that appears meanwhile wins).
_claims: dict[str, bool] = {}
_finished: list[Path] = []


def _key(path: Path) -> str:
    return os.path.abspath(path)


def finished_outputs() -> list[Path]:
    """The user-named outputs (checked with :func:`check_output_path`, or written with an explicit
    ``exclusive``) that this process has finished writing, in order."""
    return list(_finished)


def record_finished(path: str | Path) -> None:
    """Count ``path`` among :func:`finished_outputs`: an output another process (a batch worker)
    finished for this one."""
    _finished.append(Path(path))


def sweep_stale_parts(
    folder: Path, name: str | None, older_than: float = STALE_PART_SECONDS
) -> list[tuple[Path, int]]:
    """Remove ``.NAME.XXXXXXXX.part`` files of our own naming in ``folder`` left by a killed write
    (``name`` None: of any NAME, as in a cache folder whose every file is ours).

    Only regular files (not symlinks) owned by this user and not modified for ``older_than``
    seconds are removed; returns what was removed, with its size in bytes. Errors are ignored:
    sweeping is best effort.
    """
    removed: list[tuple[Path, int]] = []
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not (entry.name.startswith(".") and entry.name.endswith(".part")):
            continue
        stem, _, middle = entry.name[1 : -len(".part")].rpartition(".")
        if not stem or (name is not None and stem != name):
            continue
        if len(middle) != _PART_RANDOM or not set(middle) <= _PART_CHARS:
            continue
        try:
            info = entry.stat(follow_symlinks=False)
            if not stat.S_ISREG(info.st_mode) or info.st_uid != os.getuid():
                continue
            if now - info.st_mtime < older_than:
                continue
            os.unlink(entry.path)
        except OSError:
            continue
        removed.append((Path(entry.path), info.st_size))
    return removed


def _link_exclusively(tmp: Path, path: Path) -> None:
    """Put ``tmp`` at ``path`` only if nothing is there yet (OutputError if something is)."""
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise OutputError("already exists (another process created it meanwhile; use --force to overwrite)", path) from None
    except OSError as error:
        if error.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EMLINK, errno.EXDEV):
            raise
        # No hard links here (FAT, some network file systems): reserve the name, then rename onto it.
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        except FileExistsError:
            raise OutputError("already exists (another process created it meanwhile; use --force to overwrite)", path) from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


def _part_name(folder: Path, path: Path) -> Path:
    """A fresh ``.NAME.XXXXXXXX.part`` name beside ``path`` (8 random characters, as mkstemp's)."""
    chars = sorted(_PART_CHARS)
    return folder / f".{path.name}.{''.join(_random.choice(chars) for _ in range(_PART_RANDOM))}.part"


def current_umask() -> int:
    """This process's umask, read from ``/proc/self/status`` where there is one: ``os.umask``
    reads it only by setting it, which races with other threads creating files meanwhile."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def plain_mode(folder: bool = False) -> int:
    """The permissions a plain ``open()`` gives a new file (``0o666`` less the umask), or with
    ``folder`` the ones a plain ``mkdir()`` gives a new folder (``0o777`` less the umask)."""
    return (0o777 if folder else 0o666) & ~current_umask()


def _create_part(folder: Path, path: Path, held: list[Path]) -> Path:
    """Create a new empty ``.part`` file with the permissions a plain open() would give
    (:func:`plain_mode`), which the output keeps when it is moved into place.

    Each name is put in ``held`` before the file is made, so an interrupt at any point leaves
    the caller holding the name to remove (tempfile.mkstemp returns it only after creating it)."""
    mode = plain_mode()
    for _ in range(100):
        held.append(_part_name(folder, path))
        try:
            fd = os.open(held[-1], os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), mode)
        except FileExistsError:
            held.pop()  # someone else's: never ours to remove
            continue
        except OSError as error:
            held.pop()
            raise OutputError(f"cannot write here ({error.strerror or error})", path) from error
        os.close(fd)
        return held[-1]
    raise OutputError("cannot write here (no free temporary name)", path)


@contextlib.contextmanager
def atomic_output(path: str | Path, exclusive: bool | None = None) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success move it to ``path``.

    ``exclusive`` True: the result is hard-linked into place, which fails (OutputError) if
    ``path`` appeared meanwhile, so of several writers racing onto one new path exactly one
    wins. False: it is renamed over whatever is there. None (the default): exclusive when
    :func:`check_output_path` checked ``path`` without ``force``, else renamed.

    On any exception (including KeyboardInterrupt and :class:`~bumptool.interrupts.Interrupted`)
    the temporary file is removed, so an interrupted write never leaves a partial file at
    ``path``. Stale temporary files of our naming beside ``path`` are swept first.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError("the output folder does not exist", folder)
    user_output = exclusive is not None or _key(path) in _claims
    if exclusive is None:
        exclusive = _claims.get(_key(path), False)
    sweep_stale_parts(folder, path.name)
    held: list[Path] = []
    try:
        tmp_path = _create_part(folder, path, held)
        yield tmp_path
        interrupts.raise_if_received()  # a signal swallowed on the way commits nothing
        if exclusive:
            _link_exclusively(tmp_path, path)
        else:
            os.replace(tmp_path, path)
    except BaseException:
        for name in held:
            with contextlib.suppress(FileNotFoundError):
                name.unlink()
        raise
    if user_output:
        _finished.append(path)


def check_input_file(path: str | Path, allow_empty: bool = False) -> Path:
    """Return ``path`` if it is a readable regular file (non-empty unless ``allow_empty``), else
    raise InputError saying what it is instead (missing, a directory, a FIFO or device, a
    symlink loop or a dangling symlink, unreadable, empty)."""
    path = Path(path)
    try:
        return _check_input_file(path, allow_empty)
    except OSError as error:
        raise InputError(f"cannot be read ({error.strerror or error})", path) from error


_FILE_KINDS = (
    (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
)


def _not_regular(mode: int) -> str | None:
    """The problem with a file of ``mode`` as an input, or None for a regular file."""
    if stat.S_ISDIR(mode):
        return "is a directory, not a file"
    if stat.S_ISREG(mode):
        return None
    kind = next((name for test, name in _FILE_KINDS if test(mode)), "a special file")
    return f"is not a regular file ({kind})"


def _check_input_file(path: Path, allow_empty: bool = False) -> Path:
    try:
        info = os.stat(path)
    except FileNotFoundError:
        if os.path.islink(path):
            raise InputError(f"is a symlink to a missing file ({os.readlink(path)})", path) from None
        raise InputError("no such file", path) from None
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise InputError("is a symlink loop (too many levels of symbolic links)", path) from None
        if error.errno == errno.ENOTDIR:
            raise InputError("no such file (a folder on its path is a file)", path) from None
        raise
    problem = _not_regular(info.st_mode)
    if problem:
        raise InputError(problem, path)
    if not os.access(path, os.R_OK):
        raise InputError("is not readable", path)
    if info.st_size == 0 and not allow_empty:
        raise InputError("is empty (0 bytes)", path)
    return path


def open_input_file(path: str | Path, allow_empty: bool = False) -> BinaryIO:
    """Open ``path`` for streaming binary reads after :func:`check_input_file`'s checks.

    The file is opened without blocking and checked again on the open descriptor, so a path
    swapped for a FIFO or a device after the check is refused too, never read or waited on.
    """
    path = check_input_file(path, allow_empty)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as error:
        raise InputError(f"cannot be read ({error.strerror or error})", path) from None
    try:
        problem = _not_regular(os.fstat(fd).st_mode)
        if problem:
            raise InputError(problem, path)
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def check_output_path(output: str | Path, inputs: list[str | Path], force: bool) -> Path:
    """Validate an output path: not one of the inputs, and not existing unless ``force``.

    Without ``force`` the path is then written exclusively by :func:`atomic_output`: if another
    process creates it meanwhile, the write fails instead of replacing that file."""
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
    if os.path.lexists(output) and not force:
        raise OutputError("already exists (use --force to overwrite)", output)
    _claims[_key(output)] = not force  # atomic_output creates it exclusively unless forced
    return output


def check_png_job(source: str | Path, out: str | Path, force: bool, command: str,
                  suffixes: tuple[str, ...] = (".png",)) -> tuple[Path, Path]:
    """Validate a one-image-in, one-PNG-out job before any work: ``source`` is a readable
    non-empty file, ``out`` ends in .png (or one of ``suffixes``), is not ``source``, its folder exists and it does not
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
    if target.suffix.lower() not in suffixes:
        more = "".join(f", or {suffix[1:].upper()} to a {suffix} path" for suffix in suffixes[1:])
        raise OutputError(f"the output must be a {suffixes[0]} file ({command} writes PNG{more})", target)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"the output folder {folder} does not exist", target)
    return source, target


def confined_path(
    base_dir: str | Path, relative: str, source: str | Path | None = None, owner: str = "model",
    shown: str | None = None, absolute_ok: bool = False,
) -> Path:
    """``relative`` (a path a model or scene file names: a glTF URI, already percent-decoded, an
    OBJ ``mtllib``, an MTL map, a scene's mesh or texture) resolved inside ``base_dir``'s folder
    tree, symlinks followed. ``owner`` names the file kind in the messages ("model", "scene");
    ``shown`` is the path as the user wrote it, for the messages (default ``relative``).
    ``absolute_ok``: an absolute ``relative`` is allowed when it leads into the tree (a scene's
    own absolute paths); it is resolved like any other, symlinks before ``..``.

    Raises ``InputError`` naming ``relative`` (and the file ``source`` that named it) for an
    absolute path, a ``..`` or symlink escape from ``base_dir``, anything under ``/proc``, a NUL
    byte, or an existing target that is not a regular file (a device, FIFO, socket, folder).
    A target that does not exist is returned as is: the caller decides whether that is an
    error or a notice.
    """
    where = source if source is not None else base_dir
    text = str(relative)
    shown = shown or text
    if "\0" in text or not text.strip():
        raise InputError(f"names an invalid path {text!r}; refused", where)
    if not absolute_ok and (
        text.startswith(("/", "\\")) or (len(text) > 1 and text[1] == ":" and text[0].isalpha())
    ):
        raise InputError(
            f"names the absolute path '{shown}'; only paths inside the {owner}'s folder are read",
            where,
        )
    base = Path(base_dir).resolve()
    try:
        target = (base / text).resolve()
    except (OSError, RuntimeError) as error:  # a symlink loop
        raise InputError(f"names '{shown}', which cannot be resolved ({error})", where) from None
    if target != base and base not in target.parents:
        plain = Path(os.path.normpath(base / text))
        via = f" (it resolves to {target})" if plain != target else ""
        raise InputError(
            f"names '{shown}'{via}, which lies outside the {owner}'s folder {base}; refused",
            where,
        )
    if target.parts[1:2] == ("proc",):
        raise InputError(f"names '{shown}', which lies under /proc; refused", where)
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        return target
    except OSError as error:
        raise InputError(
            f"names '{shown}', which cannot be read ({error.strerror or error})", where
        ) from None
    import stat

    if not stat.S_ISREG(mode):
        kind = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device file" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
                else "not a regular file")
        raise InputError(f"names '{shown}', which is {kind}; refused", where)
    return target
