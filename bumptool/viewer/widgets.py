"""ImGui widgets generated from parameter declarations (:class:`bumptool.render.technique.Param`).

The viewer has no technique-specific GUI code: every technique parameter, and every lighting
constant, is drawn by :func:`param_widget` from its declared type, range, step, label and help.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any


def _range(param) -> tuple[float | None, float | None]:
    lo, hi = getattr(param, "min", None), getattr(param, "max", None)
    if lo is not None and hi is not None and math.isfinite(lo) and math.isfinite(hi) and hi > lo:
        return float(lo), float(hi)
    return lo, hi


def _float_format(param) -> str:
    step = getattr(param, "step", None)
    lo, hi = _range(param)
    span = (hi - lo) if lo is not None and hi is not None else None
    smallest = step or (span / 1000.0 if span else 0.001)
    digits = max(0, min(6, int(math.ceil(-math.log10(smallest))) if smallest > 0 else 3))
    return f"%.{digits}f"


def param_widget(param, value: Any, label: str | None = None) -> tuple[bool, Any]:
    """Draw one widget for ``param`` showing ``value``; return (changed, new value).

    float/int with both bounds → slider (logarithmic when the range spans > 3 decades and is
    positive), otherwise a drag box with ``step`` as its speed; bool → checkbox; colour →
    colour editor; choice → combo. ``help`` becomes the tooltip. The new value is coerced by the
    declaration (so it always lies inside [min, max]).
    """
    from imgui_bundle import imgui

    text = label if label is not None else getattr(param, "display_label", param.name)
    widget_label = f"{text}##{param.name}"
    kind = param.type
    changed, new = False, value
    if kind == "float":
        lo, hi = _range(param)
        fmt = _float_format(param)
        if lo is not None and hi is not None:
            flags = 0
            if lo > 0 and hi / lo > 1000:
                flags = imgui.SliderFlags_.logarithmic
            changed, new = imgui.slider_float(widget_label, float(value), lo, hi, fmt, flags)
        else:
            speed = float(param.step) if getattr(param, "step", None) else 0.01
            changed, new = imgui.drag_float(
                widget_label, float(value), speed, lo if lo is not None else 0.0,
                hi if hi is not None else 0.0, fmt,
            )
    elif kind == "int":
        lo, hi = _range(param)
        if lo is not None and hi is not None:
            changed, new = imgui.slider_int(widget_label, int(value), int(lo), int(hi))
        else:
            speed = float(param.step) if getattr(param, "step", None) else 1.0
            changed, new = imgui.drag_int(
                widget_label, int(value), speed, int(lo) if lo is not None else 0,
                int(hi) if hi is not None else 0,
            )
    elif kind == "bool":
        changed, new = imgui.checkbox(widget_label, bool(value))
    elif kind == "colour":
        changed, new = imgui.color_edit3(widget_label, [float(c) for c in value])
        new = tuple(min(1.0, max(0.0, float(c))) for c in new)
    elif kind == "choice":
        choices = list(param.choices)
        index = choices.index(value) if value in choices else 0
        changed, index = imgui.combo(widget_label, index, choices)
        new = choices[index]
    else:  # an unknown type from a newer declaration: show it, read-only
        imgui.text(f"{text}: {value!r}")
        return False, value
    help_text = getattr(param, "help", "")
    if help_text:
        imgui.set_item_tooltip(help_text)
    if changed:
        new = clamp_value(param, new)
    return changed, new


def clamp_value(param, value: Any) -> Any:
    """``value`` clamped into the declaration's [min, max] (ctrl+click text entry can leave it);
    an int lands on the declared ``step`` (counted from ``min``, else 0)."""
    if param.type in ("float", "int"):
        lo, hi = getattr(param, "min", None), getattr(param, "max", None)
        step = getattr(param, "step", None)
        if lo is not None:
            value = max(lo, value)
        if hi is not None:
            value = min(hi, value)
        if param.type == "int" and step and step > 1:
            base = lo if lo is not None else 0
            value = base + math.floor((value - base) / step + 0.5) * step  # halves go up
            if hi is not None and value > hi:
                value -= step
        return int(round(value)) if param.type == "int" else float(value)
    return value


def grouped(params: Iterable) -> list[tuple[str, list]]:
    """Params in declaration order, grouped by ``group`` (first appearance order; "" first)."""
    groups: dict[str, list] = {}
    for param in params:
        groups.setdefault(getattr(param, "group", "") or "", []).append(param)
    return sorted(groups.items(), key=lambda item: item[0] != "")


def param_block(
    params: Iterable, values: dict[str, Any], track: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """Widgets for ``params`` (grouped, with a separator per named group); return {name: new value} of those changed."""
    from imgui_bundle import imgui

    changes: dict[str, Any] = {}
    for group, members in grouped(params):
        if group:
            imgui.separator_text(group)
        for param in members:
            value = values.get(param.name, param.default)
            changed, new = param_widget(param, value)
            if track is not None:
                track(param.name)
            if changed:
                changes[param.name] = new
    return changes


def total_ms(values: Iterable[float | None]) -> float | None:
    """The sum of per-draw GPU timings, or None when any is missing (a timer query that saturated)."""
    values = list(values)
    return None if any(v is None for v in values) else float(sum(values))


def ms_text(value: float | None, digits: int = 1) -> str:
    """A timing for the overlay: ``"3.2 ms"``, or ``"n/a"`` where the timer query gave none."""
    return "n/a" if value is None else f"{value:.{digits}f} ms"
