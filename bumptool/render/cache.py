"""The derived-data cache: normal maps baked from height maps, verified on use, written
atomically, and bounded in size with least-recently-used eviction.

Entries live in ``cache_dir()/derived-normals/`` (:func:`bumptool.resources.cache_dir`:
``$BUMPTOOL_CACHE``, else ``$XDG_CACHE_HOME/bumptool``, else ``~/.cache/bumptool``) as
``normal-<blake2b of the height data and the bake settings>.png``. Before an entry is used its
PNG structure is checked (every chunk's CRC-32, the zlib stream's length and Adler-32, and a
header matching the height map's size), so a truncated or damaged entry is regenerated with a
notice instead of breaking every later render of that height map. A use refreshes the entry's
modification time; after each new entry, the oldest entries are removed until the folder holds
at most :func:`cache_cap` bytes (``BUMPTOOL_CACHE_MAX_MB``, default 512).
"""

from __future__ import annotations

import contextlib
import os
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from bumptool.errors import InputError
from bumptool.fileio import sweep_stale_parts

DERIVED_FOLDER = "derived-normals"
ENTRY_GLOB = "normal-*.png"
DEFAULT_CAP_MB = 512
CAP_ENV = "BUMPTOOL_CACHE_MAX_MB"


def cache_cap() -> int:
    """The size cap of the derived cache in bytes: ``BUMPTOOL_CACHE_MAX_MB`` (a number > 0,
    megabytes of 2^20 bytes) or :data:`DEFAULT_CAP_MB`; anything else is an InputError."""
    text = os.environ.get(CAP_ENV, "").strip()
    if not text:
        return DEFAULT_CAP_MB << 20
    try:
        megabytes = float(text)
    except ValueError:
        megabytes = float("nan")
    if not megabytes > 0 or megabytes == float("inf"):
        raise InputError(f"{CAP_ENV}={text!r} must be a positive number of megabytes")
    return max(1, int(min(megabytes, 2.0**40) * (1 << 20)))  # 2^40 MB: no cap in practice


def derived_folder(create: bool = True) -> Path:
    """The folder of derived normal maps; InputError (one line) when it, or the cache folder
    above it, exists as something other than a folder."""
    from bumptool.resources import cache_dir

    folder = cache_dir() / DERIVED_FOLDER
    if folder.exists() and not folder.is_dir():
        raise InputError("cannot be used as the derived-normals cache folder: it is a file", folder)
    if create:
        try:
            folder.mkdir(exist_ok=True)
        except OSError as error:
            raise InputError(f"cannot be used as the derived-normals cache folder "
                             f"({error.strerror or error})", folder) from None
    return folder


@dataclass(frozen=True)
class Entry:
    path: Path
    size: int
    used: float  # modification time: refreshed on every use


def entries(folder: Path) -> list[Entry]:
    """The cache's entries, least recently used first."""
    found = []
    for path in folder.glob(ENTRY_GLOB):
        with contextlib.suppress(OSError):  # removed by another process meanwhile
            stat = path.stat()
            found.append(Entry(path, stat.st_size, stat.st_mtime))
    return sorted(found, key=lambda entry: (entry.used, entry.path.name))


def verify_entry(path: Path, width: int, height: int) -> str | None:
    """Why the cached normal map at ``path`` cannot be used for a ``width`` x ``height`` height
    map, or None when it is sound (a complete 8-bit RGB PNG of that size, every CRC right)."""
    from bumptool.preprocess.imageio import check_png_structure

    try:
        with open(path, "rb") as handle:
            head = handle.read(26)
        if len(head) < 26 or head[12:16] != b"IHDR":
            return "it is not a PNG"
        size = struct.unpack(">II", head[16:24])
        if size != (width, height) or head[24:26] != b"\x08\x02":
            return f"it holds a {size[0]}x{size[1]} image, not the {width}x{height} 8-bit RGB map expected"
        check_png_structure(path, stream=True)
    except InputError as error:
        return error.problem
    except OSError as error:
        return f"it cannot be read ({error.strerror or error})"
    return None


def evict(folder: Path, cap: int, keep: Path | None = None) -> list[Path]:
    """Remove least recently used entries until the entries hold at most ``cap`` bytes; ``keep``
    (the entry in use) is never removed. Returns the removed paths."""
    listed = entries(folder)
    total = sum(entry.size for entry in listed)
    removed = []
    for entry in listed:
        if total <= cap:
            break
        if keep is not None and entry.path == keep:
            continue
        with contextlib.suppress(FileNotFoundError):
            entry.path.unlink()
            removed.append(entry.path)
        total -= entry.size
    return removed


def cached_entry(
    name: str, width: int, height: int, write: Callable[[Path], None],
    notice: Callable[[str], None] | None = None,
) -> Path:
    """The verified cache entry ``name`` for a ``width`` x ``height`` map, made with
    ``write(path)`` (which must write atomically) when missing or damaged. A damaged entry is
    reported through ``notice`` and regenerated; a use refreshes the entry's place in the LRU
    order; after a new entry, older ones are evicted down to :func:`cache_cap`."""
    cap = cache_cap()
    folder = derived_folder()
    path = folder / name
    if path.is_file():
        problem = verify_entry(path, width, height)
        if problem is None:
            with contextlib.suppress(OSError):
                os.utime(path)
            return path
        if notice is not None:
            notice(f"the cached normal map {path} was damaged ({problem}); regenerated it")
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
    elif path.exists():
        raise InputError("is in the way of a cache entry (not a regular file); run `bumptool cache clear`", path)
    sweep_stale_parts(folder, None)  # temporary entries of writers that were killed
    write(path)
    evicted = evict(folder, cap, keep=path)
    if notice is not None and evicted:
        notice(f"the derived-normals cache is over its cap of {cap >> 20} MB: removed "
               f"{len(evicted)} least recently used entr{'y' if len(evicted) == 1 else 'ies'}")
    return path


def info() -> dict:
    """``path``, ``entries``, ``bytes`` and ``cap_bytes`` of the derived cache (nothing created)."""
    folder = derived_folder(create=False)
    listed = entries(folder) if folder.is_dir() else []
    return {"path": str(folder), "entries": len(listed), "bytes": sum(e.size for e in listed),
            "cap_bytes": cache_cap()}


def clear() -> dict:
    """Remove every entry, and the temporary entry files of writers that died (a fresh one
    belongs to a render writing it right now); ``path``, ``removed`` and ``bytes`` freed."""
    folder = derived_folder(create=False)
    removed, freed = 0, 0
    if folder.is_dir():
        for path in folder.glob(ENTRY_GLOB):
            with contextlib.suppress(FileNotFoundError):
                size = path.stat().st_size
                path.unlink()
                removed += 1
                freed += size
        swept = sweep_stale_parts(folder, None)
        removed += len(swept)
        freed += sum(size for _, size in swept)
    return {"path": str(folder), "removed": removed, "bytes": freed}
