"""The plugin hooks bumptool calls: few, each an empty typed function (pluggy hookspecs)."""

from __future__ import annotations

from collections.abc import Callable

import pluggy

hookspec = pluggy.HookspecMarker("bumptool")


@hookspec
def register_techniques(register: Callable[..., None]) -> None:
    """Called once per plugin when the plugins are loaded.

    Call ``register(technique)`` once for each :class:`bumptool.render.technique.Technique`
    the plugin provides. The host validates every registration; an invalid one is recorded as
    the plugin's error and the plugin's other techniques are still registered. Return nothing.
    """
