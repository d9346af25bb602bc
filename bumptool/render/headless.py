"""Headless rendering through EGL: device choice, contexts, N-frame renders with timings, labelled side-by-side images."""

from __future__ import annotations

import os
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bumptool.errors import BumptoolError, InputError
from bumptool.render.camera import Camera, OrbitCamera
from bumptool.render.renderer import is_software
from bumptool.render.scene import Scene

GPU_MS_NA = "n/a (software renderer)"
DEVICE_ENV = "BUMPTOOL_EGL_DEVICE"
TIMER_LAG = 2  # timer queries are read this many frames after the frame that issued them


class RenderUnavailable(BumptoolError):
    """No usable OpenGL context (no EGL, no Mesa, GL too old): exit code 2."""


# ------------------------------------------------------------------------------ EGL devices
@dataclass(frozen=True)
class EglDevice:
    """One EGL device (EGL_EXT_device_enumeration): its index, extensions and DRM node."""

    index: int
    extensions: tuple[str, ...] = ()
    drm_file: str | None = None

    @property
    def software(self) -> bool:
        """Mesa marks its software device (llvmpipe) with EGL_MESA_device_software."""
        return "EGL_MESA_device_software" in self.extensions

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "software": self.software, "drm_file": self.drm_file,
                "extensions": list(self.extensions)}


_EGL_EXTENSIONS = 0x3055
_EGL_DRM_DEVICE_FILE_EXT = 0x3233


def egl_devices() -> list[EglDevice]:
    """Every EGL device, in eglQueryDevicesEXT order (the order glcontext's ``device_index``
    counts in). Empty when libEGL or the device extensions are missing."""
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("EGL")
    if not name:
        return []
    try:
        egl = ctypes.CDLL(name)
    except OSError:
        return []
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query_devices = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    query_string = egl.eglGetProcAddress(b"eglQueryDeviceStringEXT")
    if not query_devices:
        return []
    devices_fn = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_int)
    )(query_devices)
    string_fn = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int)(query_string) if query_string else None
    count = ctypes.c_int(0)
    if not devices_fn(0, None, ctypes.byref(count)) or count.value <= 0:
        return []
    handles = (ctypes.c_void_p * count.value)()
    if not devices_fn(count.value, handles, ctypes.byref(count)):
        return []
    devices = []
    for index in range(count.value):
        extensions: tuple[str, ...] = ()
        drm_file = None
        if string_fn is not None:
            raw = string_fn(handles[index], _EGL_EXTENSIONS)
            extensions = tuple(raw.decode(errors="replace").split()) if raw else ()
            if "EGL_EXT_device_drm" in extensions:
                raw = string_fn(handles[index], _EGL_DRM_DEVICE_FILE_EXT)
                drm_file = raw.decode(errors="replace") if raw else None
        devices.append(EglDevice(index, extensions, drm_file))
    return devices


def choose_device(devices: Sequence[EglDevice], requested: int | str | None = None,
                  source: str = "--device") -> EglDevice | None:
    """The device to render on: ``requested`` (an index; ``source`` names where it came from
    for the error), else the first hardware device, else the first one. None when there are
    no devices (the caller lets EGL pick). A bad index raises InputError naming ``source``."""
    if requested is not None and str(requested).strip() != "":
        try:
            index = int(str(requested).strip())
        except ValueError:
            raise InputError(f"{source}: expected an EGL device index, got {requested!r}") from None
        if not devices:
            raise InputError(f"{source}: device {index} asked for, but EGL lists no devices here")
        if not 0 <= index < len(devices):
            listing = ", ".join(f"{d.index} ({'software' if d.software else 'hardware'})" for d in devices)
            raise InputError(f"{source}: no EGL device {index} (devices: {listing})")
        return devices[index]
    if not devices:
        return None
    return next((d for d in devices if not d.software), devices[0])


def create_context(require: int = 410, device: int | str | None = None):
    """A standalone EGL moderngl context on the chosen device (:func:`choose_device`).

    ``device``: an EGL device index; None reads ``BUMPTOOL_EGL_DEVICE``, and without it a
    hardware device is preferred over Mesa's software one. The device used is kept in
    ``ctx.extra["egl_device"]`` (a dict; None when EGL lists no devices).
    """
    try:
        import moderngl
    except ImportError as error:  # pragma: no cover - a dependency
        raise RenderUnavailable(f"moderngl is not importable ({error}); reinstall bumptool") from None
    source = "--device"
    if device is None and os.environ.get(DEVICE_ENV, "").strip():
        device, source = os.environ[DEVICE_ENV], DEVICE_ENV
    chosen = choose_device(egl_devices(), device, source)
    options: dict[str, Any] = {"backend": "egl", "require": require}
    if chosen is not None:
        options["device_index"] = chosen.index
    try:
        ctx = moderngl.create_standalone_context(**options)
    except Exception as error:  # noqa: BLE001 - moderngl/glcontext raise plain Exceptions
        detail = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise RenderUnavailable(
            f"cannot create a headless OpenGL {require // 100}.{require % 100 // 10} context through EGL "
            f"({detail}); install Mesa's EGL and llvmpipe (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)"
        ) from None
    ctx.extra = {"egl_device": chosen.to_dict() if chosen is not None else None}
    return ctx


def context_device(ctx) -> dict[str, Any] | None:
    """The EGL device :func:`create_context` chose for ``ctx`` (None for other contexts)."""
    extra = getattr(ctx, "extra", None)
    return extra.get("egl_device") if isinstance(extra, dict) else None


def percentile(values: Sequence[float], q: float) -> float | None:
    """The q-th percentile (0..100, linear interpolation between ranks); None for no values."""
    if not values:
        return None
    return float(np.percentile(np.asarray(values, float), q))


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
    egl_device: dict | None = None
    throughput_ms: list[float] = field(default_factory=list)  # per frame, frames drawn back to back unread

    @property
    def software(self) -> bool:
        return is_software(self.gl_renderer)

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures: medians and 95th percentiles of CPU, GPU and frame ms (GPU ms are
        None and ``gpu_ms_note`` says why on a software renderer), ``frame_ms_min`` (the fastest
        frame: on a loaded machine the least disturbed estimate of a frame's own cost),
        ``fps_throughput`` (with ``throughput_frames``), ``frame_ms_frames`` (every
        timed frame's ms, in order), primitives, the renderer and the EGL device."""
        gpu = [] if self.software else self.gpu_ms
        objects = [dict(o, gpu_ms=None) for o in self.objects] if self.software else self.objects
        return {
            "technique": self.technique,
            "size": list(self.size),
            "frames": len(self.cpu_ms),
            "cpu_ms_median": statistics.median(self.cpu_ms) if self.cpu_ms else 0.0,
            "gpu_ms_median": statistics.median(gpu) if gpu else None,
            "frame_ms_median": statistics.median(self.frame_ms) if self.frame_ms else 0.0,
            "cpu_ms_p95": percentile(self.cpu_ms, 95),
            "gpu_ms_p95": percentile(gpu, 95),
            "frame_ms_p95": percentile(self.frame_ms, 95),
            "frame_ms_min": min(self.frame_ms) if self.frame_ms else None,
            "gpu_ms_note": GPU_MS_NA if self.software else None,
            "frame_ms_frames": [round(v, 4) for v in self.frame_ms],
            "fps_throughput": (1000.0 / statistics.median(self.throughput_ms)) if self.throughput_ms else None,
            "primitives": self.primitives,
            "gl_renderer": self.gl_renderer,
            "egl_device": self.egl_device,
            "objects": objects,
        }


class FrameTimer:
    """GL timer (and primitives-generated) queries around whole frames, read ``lag`` frames
    after the frame that issued them, so reading a result never waits for the GPU to finish
    the frame just submitted (a ring of ``lag + 1`` queries)."""

    def __init__(self, ctx, lag: int = TIMER_LAG):
        self.ctx = ctx
        self.lag = max(0, int(lag))
        self._queries = [ctx.query(time=True, primitives=True) for _ in range(self.lag + 1)]
        self._issued = 0  # frames begun
        self._read = 0  # frames whose results were read
        self.gpu_ms: list[float | None] = []  # None: the 32-bit result saturated (> 4.29 s)
        self.primitives: list[int] = []

    def frame(self):
        """Context manager timing one frame; reads the results that are ``lag`` frames old."""
        if self._issued - self._read > self.lag:
            self._collect(self._issued - self.lag)
        query = self._queries[self._issued % len(self._queries)]
        self._issued += 1
        return query

    def _collect(self, upto: int) -> None:
        while self._read < upto:
            query = self._queries[self._read % len(self._queries)]
            elapsed = int(query.elapsed)
            self.gpu_ms.append(None if elapsed >= 0xFFFFFFFF else elapsed / 1e6)
            self.primitives.append(int(query.primitives))
            self._read += 1

    def finish(self) -> None:
        """Read every outstanding result (after the last frame)."""
        self._collect(self._issued)

    def release(self) -> None:
        for query in self._queries:
            release = getattr(query, "release", None)
            if release is not None:
                release()
        self._queries = []


def throughput(draw: Callable[[], Any], ctx, frames: int) -> float:
    """ms per frame of ``frames`` frames drawn back to back, nothing read back, until
    ``ctx.finish()``: the frame rate a window without vsync could reach (CPU and GPU overlap)."""
    import time

    frames = max(1, int(frames))
    ctx.finish()
    start = time.perf_counter()
    for _ in range(frames):
        draw()
    ctx.finish()
    return (time.perf_counter() - start) * 1000.0 / frames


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
    on_frame: Callable[[int], None] | None = None,
    throughput_frames: int = 0,
    **draw_options: Any,
) -> RenderResult:
    """Render ``frames`` frames (same camera) offscreen; the image is the last frame.

    ``cpu_ms``: time to issue a frame's commands; ``frame_ms``: until its pixels are read back;
    ``gpu_ms``: a timer query around the whole frame, read :data:`TIMER_LAG` frames later
    (:class:`FrameTimer`). One untimed warm-up frame comes first; one untimed frame after the
    timed ones takes the per-object figures with the renderer's own queries (reading those
    waits for the GPU, so they stay out of the timed frames). ``on_frame(i)`` is called after
    each timed frame. ``throughput_frames`` > 0: that many more frames back to back without
    read-back (:func:`throughput`), as ``fps_throughput`` in the summary.
    """
    import time

    renderer.prepare(scene, technique)
    fbo = renderer.offscreen(size, samples)
    result = RenderResult(
        image=np.zeros((size[1], size[0], 3), np.uint8),
        technique=technique or "scene",
        size=(int(size[0]), int(size[1])),
        gl_renderer=renderer.gl_renderer,
        egl_device=context_device(renderer.ctx),
    )
    options = dict(framebuffer=fbo, technique=technique, gizmos=gizmos, **draw_options)
    # One untimed warm-up frame, read back: first draws create VAOs and may compile lazily, and a
    # software renderer rasterises (and JIT-compiles its shader variants) only when the pixels
    # are asked for, so an unread warm-up would land in the first timed frame.
    renderer.draw(scene, camera, timing=False, **options)
    renderer.read(fbo)
    timer = FrameTimer(renderer.ctx)
    try:
        for index in range(max(1, int(frames))):
            start = time.perf_counter()
            with timer.frame():
                stats = renderer.draw(scene, camera, timing=False, **options)
            result.image = renderer.read(fbo)
            result.frame_ms.append((time.perf_counter() - start) * 1000.0)
            result.cpu_ms.append(stats.cpu_ms)
            if on_frame is not None:
                on_frame(index)
        timer.finish()
    finally:
        timer.release()
    result.gpu_ms = [float(v) for v in timer.gpu_ms if v is not None]  # saturated frames left out
    result.primitives = timer.primitives[-1] if timer.primitives else 0
    if throughput_frames > 0:
        result.throughput_ms.append(
            throughput(lambda: renderer.draw(scene, camera, timing=False, **options), renderer.ctx, throughput_frames)
        )
    stats = renderer.draw(scene, camera, timing=True, **options)
    result.objects = [
        {"name": o.name, "technique": o.technique, "gpu_ms": o.gpu_ms, "primitives": o.primitives,
         "info": o.info, "error": o.error, "relief": o.relief,
         "shading": o.shading}
        for o in stats.objects
    ]
    return result


def render_floor(ctx, size: tuple[int, int], frames: int = 10, samples: int = 0,
                 on_frame: Callable[[int], None] | None = None, renderer=None,
                 throughput_frames: int = 0) -> RenderResult:
    """The floor under any frame at ``size``: clear, one full-screen quad with a constant
    shader, read-back, timed like :func:`render_frames` (``technique`` "floor"). With
    ``renderer`` its offscreen framebuffer and read-back are used, so the read-back is the
    techniques' own."""
    import time

    import moderngl

    program = ctx.program(
        vertex_shader="""#version 410 core
            void main() {
                vec2 corner = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * 2.0 - 1.0;
                gl_Position = vec4(corner, 0.5, 1.0);
            }""",
        fragment_shader="""#version 410 core
            out vec4 colour;
            void main() { colour = vec4(0.5, 0.5, 0.5, 1.0); }""",
    )
    vao = ctx.vertex_array(program, [])
    own = None
    if renderer is not None:
        fbo = renderer.offscreen(size, samples)
        read = renderer.read
    else:
        own = (ctx.renderbuffer(tuple(size), 4, samples=samples), ctx.depth_renderbuffer(tuple(size), samples=samples))
        fbo = ctx.framebuffer(*own)

        def read(target):
            data = target.read(components=3, alignment=1)
            return np.flipud(np.frombuffer(data, np.uint8).reshape(size[1], size[0], 3)).copy()

    result = RenderResult(
        image=np.zeros((size[1], size[0], 3), np.uint8), technique="floor", size=(int(size[0]), int(size[1])),
        gl_renderer=str(ctx.info.get("GL_RENDERER", "unknown")), egl_device=context_device(ctx),
    )
    timer = FrameTimer(ctx)

    def frame() -> float:
        start = time.perf_counter()
        fbo.use()
        ctx.viewport = (0, 0, *size)
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST)
        vao.render(moderngl.TRIANGLE_STRIP, vertices=4)
        return (time.perf_counter() - start) * 1000.0

    try:
        frame()
        read(fbo)  # warm-up
        for index in range(max(1, int(frames))):
            start = time.perf_counter()
            with timer.frame():
                cpu = frame()
            result.image = read(fbo)
            result.frame_ms.append((time.perf_counter() - start) * 1000.0)
            result.cpu_ms.append(cpu)
            if on_frame is not None:
                on_frame(index)
        timer.finish()
        result.gpu_ms = [float(v) for v in timer.gpu_ms if v is not None]
        result.primitives = timer.primitives[-1] if timer.primitives else 0
        if throughput_frames > 0:
            result.throughput_ms.append(throughput(frame, ctx, throughput_frames))
    finally:
        timer.release()
        vao.release()
        program.release()
        if own is not None:
            fbo.release()
            for attachment in own:
                attachment.release()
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
