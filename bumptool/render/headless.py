"""Headless rendering through EGL: contexts, N-frame renders with timings, labelled side-by-side images."""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bumptool.errors import BumptoolError
from bumptool.render.camera import Camera, OrbitCamera
from bumptool.render.scene import Scene


class RenderUnavailable(BumptoolError):
    """No usable OpenGL context (no EGL, no Mesa, GL too old): exit code 2."""


def create_context(require: int = 410):
    """A standalone EGL moderngl context (Mesa llvmpipe on a machine without a GPU)."""
    try:
        import moderngl
    except ImportError as error:  # pragma: no cover - a dependency
        raise RenderUnavailable(f"moderngl is not importable ({error}); reinstall bumptool") from None
    try:
        return moderngl.create_standalone_context(backend="egl", require=require)
    except Exception as error:  # noqa: BLE001 - moderngl/glcontext raise plain Exceptions
        detail = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise RenderUnavailable(
            f"cannot create a headless OpenGL {require // 100}.{require % 100 // 10} context through EGL "
            f"({detail}); install Mesa's EGL and llvmpipe (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)"
        ) from None


@dataclass
class RenderResult:
    """The last frame's image, and per-frame timings."""

    image: np.ndarray  # (h, w, 3) uint8, row 0 at the top
    technique: str
    size: tuple[int, int]
    cpu_ms: list[float] = field(default_factory=list)
    gpu_ms: list[float] = field(default_factory=list)
    frame_ms: list[float] = field(default_factory=list)
    primitives: int = 0
    gl_renderer: str = ""
    objects: list[dict] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        return {
            "technique": self.technique,
            "size": list(self.size),
            "frames": len(self.cpu_ms),
            "cpu_ms_median": statistics.median(self.cpu_ms) if self.cpu_ms else 0.0,
            "gpu_ms_median": statistics.median(self.gpu_ms) if self.gpu_ms else None,
            "frame_ms_median": statistics.median(self.frame_ms) if self.frame_ms else 0.0,
            "primitives": self.primitives,
            "gl_renderer": self.gl_renderer,
            "objects": self.objects,
        }


def render_frames(
    renderer,
    scene: Scene,
    size: tuple[int, int],
    *,
    technique: str | None = None,
    camera: Camera | OrbitCamera | None = None,
    frames: int = 1,
    samples: int = 0,
    gizmos: bool = False,
    **draw_options: Any,
) -> RenderResult:
    """Render ``frames`` frames (same camera) offscreen; the image is the last frame.

    ``cpu_ms``: time to issue a frame's commands; ``frame_ms``: until its pixels are read back;
    ``gpu_ms``: the timer queries' sum over objects.
    """
    import time

    renderer.prepare(scene, technique)
    fbo = renderer.offscreen(size, samples)
    result = RenderResult(
        image=np.zeros((size[1], size[0], 3), np.uint8),
        technique=technique or "scene",
        size=tuple(size),
        gl_renderer=renderer.gl_renderer,
    )
    # One untimed warm-up frame: first draws create VAOs and may compile lazily.
    renderer.draw(scene, camera, framebuffer=fbo, technique=technique, gizmos=gizmos, timing=False, **draw_options)
    for _ in range(max(1, int(frames))):
        start = time.perf_counter()
        stats = renderer.draw(scene, camera, framebuffer=fbo, technique=technique, gizmos=gizmos, **draw_options)
        result.image = renderer.read(fbo)
        result.frame_ms.append((time.perf_counter() - start) * 1000.0)
        result.cpu_ms.append(stats.cpu_ms)
        if stats.gpu_ms is not None:
            result.gpu_ms.append(stats.gpu_ms)
        result.primitives = stats.primitives
        result.objects = [
            {"name": o.name, "technique": o.technique, "gpu_ms": o.gpu_ms, "primitives": o.primitives,
             "info": o.info, "error": o.error, "relief": o.relief}
            for o in stats.objects
        ]
    return result


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow without FreeType
        return ImageFont.load_default()


def label_image(image: np.ndarray, text: str, scale: float = 1.0) -> np.ndarray:
    """The image with ``text`` drawn in its top-left corner on a dark band (Pillow ImageDraw)."""
    from PIL import Image, ImageDraw

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture, "RGBA")
    size = max(12, int(round(image.shape[0] * 0.045 * scale)))
    font = _font(size)
    pad = max(4, size // 3)
    box = draw.textbbox((pad, pad), text, font=font)
    draw.rectangle((0, 0, box[2] + pad, box[3] + pad), fill=(0, 0, 0, 170))
    draw.text((pad, pad), text, fill=(255, 255, 255, 255), font=font)
    return np.asarray(picture)


def side_by_side(images: list[np.ndarray], labels: list[str], columns: int | None = None, gap: int = 4) -> np.ndarray:
    """Labelled panels in a grid (``columns`` per row, default all in one row)."""
    if not images:
        raise ValueError("no images")
    columns = max(1, min(columns or len(images), len(images)))
    rows = (len(images) + columns - 1) // columns
    h, w = images[0].shape[:2]
    canvas = np.zeros((rows * h + (rows - 1) * gap, columns * w + (columns - 1) * gap, 3), np.uint8)
    canvas[:] = 24
    for i, (image, label) in enumerate(zip(images, labels)):
        r, c = divmod(i, columns)
        canvas[r * (h + gap) : r * (h + gap) + h, c * (w + gap) : c * (w + gap) + w] = label_image(image, label)
    return canvas


def failed_panel(size: tuple[int, int], message: str) -> np.ndarray:
    """A dark panel saying why a technique could not be drawn."""
    from PIL import Image, ImageDraw

    picture = Image.new("RGB", size, (40, 16, 16))
    draw = ImageDraw.Draw(picture)
    font = _font(max(10, size[1] // 30))
    draw.multiline_text((8, size[1] // 3), _wrap(message, max(20, size[0] // max(6, size[1] // 50))), fill=(255, 170, 170), font=font)
    return np.asarray(picture)


def _wrap(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.fill(line, width) for line in text.splitlines()[:6])
