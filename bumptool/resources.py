"""Where the installed shaders, built-in plugins and assets live, in a wheel or an editable install."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path


def _package_dir(name: str) -> Path:
    return Path(str(resources.files(name)))


def shaders_dir() -> Path:
    """The shared GLSL folder (``shaders/`` in the repository, with ``lib/`` inside)."""
    return _package_dir("bumptool.shaders")


def assets_dir() -> Path:
    """The bundled assets folder (``assets/`` in the repository)."""
    return _package_dir("bumptool.assets")


def cache_dir() -> Path:
    """A writable folder for generated data (texture sets, derived normal maps)."""
    base = os.environ.get("BUMPTOOL_CACHE") or os.environ.get("XDG_CACHE_HOME")
    root = Path(base) if base else Path.home() / ".cache"
    folder = root / "bumptool" if not os.environ.get("BUMPTOOL_CACHE") else root
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:  # a file where the folder (or one above it) should be, no permission
        from bumptool.errors import InputError

        what = ("it, or a folder above it, is a file" if isinstance(error, (FileExistsError, NotADirectoryError))
                else error.strerror or str(error))
        raise InputError(f"cannot be used as the cache folder ({what}; set BUMPTOOL_CACHE to a folder)",
                         folder) from None
    return folder
