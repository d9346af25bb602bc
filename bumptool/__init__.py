"""bumptool: preprocess assets for bump mapping and compare the classic techniques side by side.

The names a technique plugin needs are this package's public API (``__all__``); plugins import
them from here and never from internal modules::

    from bumptool import Param, Technique, hookimpl

They are imported lazily (a module ``__getattr__``), so ``import bumptool`` and ``bumptool
--help`` stay instant.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# The plugin API version. Bumped when a change can break an existing plugin: a Technique or
# Param field removed or changing meaning, the hook's signature, a host uniform, attribute,
# varying or shader-library function removed or changed (bumptool.render.contract). Adding
# optional fields, uniforms or library functions does not bump it.
PLUGIN_API = 1

# name -> (module, attribute); attribute None: the module itself.
_LAZY = {
    "hookimpl": ("bumptool.render.hookspecs", "hookimpl"),
    "Technique": ("bumptool.render.technique", "Technique"),
    "Param": ("bumptool.render.technique", "Param"),
    "DebugView": ("bumptool.render.technique", "DebugView"),
    "TechniqueError": ("bumptool.render.technique", "TechniqueError"),
    "BumptoolError": ("bumptool.errors", "BumptoolError"),
    "contract": ("bumptool.render.contract", None),
    "testing": ("bumptool.testing", None),
}

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs
    from bumptool import testing
    from bumptool.errors import BumptoolError
    from bumptool.render import contract
    from bumptool.render.hookspecs import hookimpl
    from bumptool.render.technique import DebugView, Param, Technique, TechniqueError


def __getattr__(name: str) -> Any:
    try:
        module_name, attribute = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'bumptool' has no attribute {name!r}") from None
    module = importlib.import_module(module_name)
    value = module if attribute is None else getattr(module, attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "PLUGIN_API",
    "BumptoolError",
    "DebugView",
    "Param",
    "Technique",
    "TechniqueError",
    "__version__",
    "contract",
    "hookimpl",
    "testing",
]
