"""The plugin hooks bumptool calls: few, each an empty typed function (pluggy hookspecs)."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:  # pragma: no cover
    from bumptool.render.technique import Technique

hookspec = pluggy.HookspecMarker("bumptool")
hookimpl = pluggy.HookimplMarker("bumptool")  # re-exported as bumptool.hookimpl


@hookspec
def register_techniques(register: Callable[[Technique], None]) -> None:
    """Called once per plugin when the plugins are loaded (in a worker thread, bounded by
    ``BUMPTOOL_PLUGIN_TIMEOUT``).

    Call ``register(technique)`` once for each :class:`bumptool.Technique` the plugin
    provides. The host validates every registration; an invalid one is recorded as the
    plugin's error and the plugin's other techniques are still registered. Return nothing.
    """
