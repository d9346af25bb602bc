"""The chart of ``bench --plot``: frame ms per row (bars, with the ratio to the baseline) and per frame (lines), drawn with Pillow."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.render.scene import DEFAULT_TECHNIQUE

WIDTH, HEIGHT = 1200, 900
BAR_COLOURS = {"floor": (150, 150, 150), "pyrender": (214, 96, 77), "pyrender_normal": (244, 165, 130)}
PALETTE = [(66, 133, 244), (15, 157, 88), (244, 180, 0), (171, 71, 188), (0, 172, 193), (255, 112, 67),
           (124, 179, 66), (92, 107, 192)]


def _colour(name: str, index: int) -> tuple[int, int, int]:
    return BAR_COLOURS.get(name, PALETTE[index % len(PALETTE)])


def _nice_top(value: float) -> float:
    """A round axis maximum >= value (1, 2, 2.5 or 5 times a power of ten)."""
    if value <= 0:
        return 1.0
    power = 10.0 ** np.floor(np.log10(value))
    for step in (1.0, 2.0, 2.5, 5.0, 10.0):
        if step * power >= value:
            return float(step * power)
    return float(10.0 * power)


def bench_chart(results: Sequence[dict[str, Any]], baseline: str = DEFAULT_TECHNIQUE, title: str | None = None) -> np.ndarray:
    """(HEIGHT, WIDTH, 3) uint8: top, one bar per row of frame ms (median, with a tick at the
    95th percentile; ``<ratio>x`` to the baseline and the ms written on the bar); bottom, every
    timed frame's ms per row, as lines in the same colours. Failed rows are listed, not drawn."""
    from PIL import Image, ImageDraw

    from bumptool.render.headless import _font

    rows = [r for r in results if not r.get("error") and r.get("frame_ms_median") is not None]
    failed = [r["technique"] for r in results if r not in rows]
    picture = Image.new("RGB", (WIDTH, HEIGHT), (255, 255, 255))
    draw = ImageDraw.Draw(picture)
    font, small, big = _font(16), _font(13), _font(20)
    if title is None and results:
        first = results[0]
        size = first.get("size") or ["?", "?"]
        title = f"bumptool bench: {size[0]}x{size[1]}, {first.get('frames')} frames, {first.get('gl_renderer', '')}"
        if first.get("loadavg"):
            title += f"; load average {first['loadavg'][0]:.2f}"
    draw.text((20, 12), title or "bumptool bench", fill=(0, 0, 0), font=big)
    if failed:
        draw.text((20, 40), "failed: " + ", ".join(failed), fill=(180, 0, 0), font=small)
    colours = {r["technique"]: _colour(r["technique"], i) for i, r in enumerate(rows)}

    # --- bars: frame ms per row
    left, right, top, bottom = 90, WIDTH - 30, 70, 470
    draw.text((left, top - 22), f"frame ms per row (median; tick: p95; label: ratio to {baseline})", fill=(60, 60, 60), font=font)
    peak = max([max(r["frame_ms_median"], r.get("frame_ms_p95") or 0.0) for r in rows] or [1.0])
    axis_top = _nice_top(peak * 1.1)
    _axis(draw, left, right, top, bottom, axis_top, small)
    if rows:
        slot = (right - left) / len(rows)
        width = slot * 0.62
        for i, row in enumerate(rows):
            x0 = left + i * slot + (slot - width) / 2
            x1 = x0 + width
            y = bottom - (bottom - top) * row["frame_ms_median"] / axis_top
            draw.rectangle((x0, y, x1, bottom), fill=colours[row["technique"]])
            p95 = row.get("frame_ms_p95")
            label_y = y
            if p95 is not None:
                label_y = min(y, bottom - (bottom - top) * p95 / axis_top)
                yp = bottom - (bottom - top) * p95 / axis_top
                draw.line((x0 + width * 0.3, yp, x1 - width * 0.3, yp), fill=(0, 0, 0), width=2)
                draw.line(((x0 + x1) / 2, yp, (x0 + x1) / 2, y), fill=(0, 0, 0), width=1)
            ratio = row.get("frame_ratio")
            label = f"{ratio:.2f}x" if ratio is not None else "-"
            _centred(draw, (x0 + x1) / 2, max(top - 18, label_y - 42), label, big, (0, 0, 0))
            _centred(draw, (x0 + x1) / 2, max(top + 4, label_y - 20), f"{row['frame_ms_median']:.1f} ms", small, (40, 40, 40))
            _centred(draw, (x0 + x1) / 2, bottom + 6, row["technique"], font, (0, 0, 0))

    # --- lines: every frame's ms
    left2, top2, bottom2 = left, 560, HEIGHT - 50
    draw.text((left2, top2 - 30), "frame ms of each timed frame (dashed: a new interleaved round)", fill=(60, 60, 60), font=font)
    series = [(r["technique"], [float(v) for v in r.get("frame_ms_frames") or []]) for r in rows]
    longest = max([len(values) for _, values in series] or [1])
    peak2 = max([max(values) for _, values in series if values] or [1.0])
    axis_top2 = _nice_top(peak2 * 1.05)
    _axis(draw, left2, right, top2, bottom2, axis_top2, small)
    span = max(longest - 1, 1)
    rounds = int(rows[0].get("rounds") or 1) if rows else 1
    if rounds > 1 and longest % rounds == 0:  # where each interleaved round begins
        per_round = longest // rounds
        for k in range(1, rounds):
            x = left2 + (right - left2) * (k * per_round - 0.5) / span
            for y in range(top2, bottom2, 8):
                draw.line((x, y, x, min(y + 4, bottom2)), fill=(160, 160, 160), width=1)
            draw.text((x + 4, bottom2 - 16), f"round {k + 1}", fill=(120, 120, 120), font=small)
    for name, values in series:
        points = [(left2 + (right - left2) * i / span, bottom2 - (bottom2 - top2) * v / axis_top2) for i, v in enumerate(values)]
        if len(points) > 1:
            draw.line(points, fill=colours[name], width=2)
        for x, y in points if len(points) <= 60 else []:
            draw.ellipse((x - 2.5, y - 2.5, x + 2.5, y + 2.5), fill=colours[name])
    _centred(draw, (left2 + right) / 2, bottom2 + 24, f"frame (1..{longest})", small, (60, 60, 60))
    legend_x = left2 + 10
    for name, _ in series:
        draw.rectangle((legend_x, top2 + 6, legend_x + 14, top2 + 20), fill=colours[name])
        draw.text((legend_x + 18, top2 + 5), name, fill=(0, 0, 0), font=small)
        legend_x += 30 + int(draw.textlength(name, font=small))
    return np.asarray(picture)


def _axis(draw, left: float, right: float, top: float, bottom: float, axis_top: float, font) -> None:
    for k in range(6):
        value = axis_top * k / 5
        y = bottom - (bottom - top) * k / 5
        draw.line((left, y, right, y), fill=(225, 225, 225) if k else (0, 0, 0), width=1)
        text = f"{value:g}"
        draw.text((left - 8 - draw.textlength(text, font=font), y - 8), text, fill=(60, 60, 60), font=font)
    draw.line((left, top, left, bottom), fill=(0, 0, 0), width=1)


def _centred(draw, x: float, y: float, text: str, font, fill) -> None:
    draw.text((x - draw.textlength(text, font=font) / 2, y), text, fill=fill, font=font)


def write_bench_plot(results: Sequence[dict[str, Any]], path: Path, baseline: str = DEFAULT_TECHNIQUE) -> Path:
    """Write :func:`bench_chart` as a PNG (atomically)."""
    from bumptool.preprocess.pngwrite import write_png

    return write_png(Path(path), bench_chart(results, baseline))
