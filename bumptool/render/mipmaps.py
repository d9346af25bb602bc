"""Mip chains built on the CPU, for software GL: the levels ``glGenerateMipmap`` defines,
without its cost there; and the sRGB transfer functions they (and the texture uploads) use.

On Mesa's llvmpipe, ``glGenerateMipmap`` draws each level with a blit shader that is compiled
(JIT) afresh for every texture format in every process: 60-140 ms for each of the first RGB8,
sRGB8 and R32F textures, about 0.3 s of a viewer's start with the default scene, more than the
texture uploads themselves (benchmarks/bench_mipmaps.py). On a GPU it is the fast path and stays
in use (the renderer picks: :class:`~bumptool.render.gpu.GpuResources`).

The filter is the one Mesa's blit applies: each texel of level n+1 is a bilinear sample of level
n at the texel's centre, clamped at the edges. On an even side that is the mean of two texels
(a 2x2 box); on an odd one it blends the two nearest. sRGB maps are filtered in linear light and
encoded again, as GL does for sRGB formats. 8-bit levels are rounded once, from the exact
means (halves up); llvmpipe's own chain rounds each level from the last one, drifting up by
about half a step a level (tests/test_mipmaps.py). Float levels stay float32.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

import numpy as np

GL_TEXTURE_2D, GL_TEXTURE0 = 0x0DE1, 0x84C0
GL_UNSIGNED_BYTE, GL_FLOAT = 0x1401, 0x1406
GL_UNPACK_ALIGNMENT = 0x0CF5
PIXEL_FORMATS = {1: 0x1903, 2: 0x8227, 3: 0x1907, 4: 0x1908}  # GL_RED, GL_RG, GL_RGB, GL_RGBA
# sized internal formats as moderngl gives level 0: (components, dtype) -> format
INTERNAL_FORMATS = {
    (1, "f1"): 0x8229, (2, "f1"): 0x822B, (3, "f1"): 0x8051, (4, "f1"): 0x8058,  # R8 ... RGBA8
    (1, "f4"): 0x822E, (2, "f4"): 0x8230, (3, "f4"): 0x8815, (4, "f4"): 0x8814,  # R32F ... RGBA32F
}


def _halve(values: np.ndarray, axis: int) -> np.ndarray:
    """``values`` (float32) at half the size along ``axis`` (at least 1), as a bilinear sample at
    each new texel's centre with the edges clamped."""
    n = values.shape[axis]
    m = max(1, n // 2)
    if n == 2 * m:
        even = [slice(None)] * values.ndim
        odd = list(even)
        even[axis], odd[axis] = slice(0, n, 2), slice(1, n, 2)
        result = values[tuple(even)] + values[tuple(odd)]
        result *= np.float32(0.5)
        return result
    centre = (np.arange(m) + 0.5) * (n / m) - 0.5
    low = np.floor(centre)
    weight = (centre - low).astype(np.float32).reshape([-1 if a == axis else 1 for a in range(values.ndim)])
    lo = np.clip(low.astype(np.int64), 0, n - 1)
    hi = np.clip(lo + 1, 0, n - 1)
    return np.take(values, lo, axis=axis) * (1 - weight) + np.take(values, hi, axis=axis) * weight


def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    """sRGB-encoded values in [0, 1] → linear (IEC 61966-2-1), float32; alpha (a 4th channel) untouched."""
    values = np.asarray(values, np.float32)
    colour = values[..., :3]
    linear = np.where(colour <= 0.04045, colour / 12.92, ((colour + 0.055) / 1.055) ** 2.4)
    return np.concatenate([linear, values[..., 3:]], axis=-1).astype(np.float32)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """Linear values → sRGB-encoded ones in [0, 1] (the inverse of :func:`srgb_to_linear`, every
    channel given), clamped to [0, 1] first."""
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, linear * 12.92, 1.055 * np.power(linear, 1 / 2.4) - 0.055)


def _srgb_decode_table() -> np.ndarray:
    """The linear value of each 8-bit sRGB code."""
    return srgb_to_linear((np.arange(256, dtype=np.float64) / 255.0)[:, None])[:, 0]


_STRIP = 128  # rows of level 1 made at a time from an 8-bit map: bounds the temporaries


def _first_level(image: np.ndarray, srgb: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Level 1 of an 8-bit (H, W, C) image with even sides, from its 2x2 blocks, a strip at a
    time: (the means as float32 in [0, 1], linear light for sRGB; the 8-bit level itself when
    it is plain data, rounded once in integers, halves up)."""
    h, w, channels = image.shape
    values = np.empty((h // 2, w // 2, channels), np.float32)
    exact = None if srgb else np.empty((h // 2, w // 2, channels), np.uint8)
    table = _srgb_decode_table()
    for top in range(0, h // 2, _STRIP):
        block = image[2 * top : 2 * (top + _STRIP)]
        if srgb:  # (sums of rows, then of columns: numpy's fast, contiguous paths)
            linear = np.take(table, block)
            linear[..., 3:] = block[..., 3:] / np.float32(255)  # alpha is linear
            rows = linear[0::2] + linear[1::2]
            values[top : top + _STRIP] = (rows[:, 0::2] + rows[:, 1::2]) * np.float32(0.25)
        else:
            rows = block[0::2].astype(np.uint16) + block[1::2]
            sums = rows[:, 0::2] + rows[:, 1::2]
            values[top : top + _STRIP] = sums * np.float32(1 / 1020)
            exact[top : top + _STRIP] = (sums + 2) >> 2  # type: ignore[index]
    return values, exact


def suits(shape: tuple[int, ...]) -> bool:
    """Whether :func:`mip_chain` is the cheaper way for an image of ``shape``: up to 2048 x 2048
    texels. Beyond that llvmpipe's blit wins back its compile (a 4096 x 4096 sRGB map takes
    ~0.7 s and ~330 MiB of temporaries here), so GL's own ``glGenerateMipmap`` is kept."""
    h, w = shape[:2]
    return h * w <= 2048 * 2048


def _encode(values: np.ndarray, eight_bit: bool, srgb: bool) -> np.ndarray:
    """One level from its float means: 8-bit (sRGB-encoded colour when ``srgb``) or float32."""
    if not eight_bit:
        return values.astype(np.float32)
    encoded = values.copy()
    if srgb:
        encoded[..., :3] = linear_to_srgb(values[..., :3])
    return np.rint(np.clip(encoded, 0.0, 1.0) * 255).astype(np.uint8)


def mip_chain(level0: np.ndarray, srgb: bool = False) -> list[np.ndarray]:
    """Levels 1, 2, ... down to 1x1 of the (H, W[, C]) image ``level0`` (rows as uploaded),
    each of ``level0``'s dtype: uint8 (``srgb``: the colour channels, not a 4th alpha one, are
    sRGB-encoded) or float32."""
    image = level0 if level0.ndim == 3 else level0[..., None]
    eight_bit = image.dtype == np.uint8
    h, w = image.shape[:2]
    levels = []
    if eight_bit and h % 2 == 0 and w % 2 == 0:  # level 1 straight from the 2x2 blocks
        values, exact = _first_level(image, srgb)
        levels.append(exact if exact is not None else _encode(values, eight_bit, srgb))
    elif eight_bit and srgb:
        values = _srgb_decode_table()[image]
        values[..., 3:] = image[..., 3:] / np.float32(255)
    elif eight_bit:
        values = image.astype(np.float32) / np.float32(255)
    else:
        values = np.asarray(image, np.float32)  # (no copy: halving makes new arrays)
    while values.shape[0] > 1 or values.shape[1] > 1:
        for axis in (0, 1):
            if values.shape[axis] > 1:
                values = _halve(values, axis)
        levels.append(_encode(values, eight_bit, srgb))
    return levels if level0.ndim == 3 else [level[..., 0] for level in levels]


class _GL:
    """The few GL entry points moderngl does not offer (a level > 0 of a 2D texture), through
    the context's own loader."""

    def __init__(self, load: Callable[[str], int]) -> None:
        enum, int_, size = ctypes.c_uint, ctypes.c_int, ctypes.c_int
        addresses = {name: load(name) for name in ("glTexImage2D", "glBindTexture", "glActiveTexture", "glPixelStorei")}
        if not all(addresses.values()):
            raise OSError("a GL function is missing")
        self.tex_image_2d = ctypes.CFUNCTYPE(None, enum, int_, int_, size, size, int_, enum, enum, ctypes.c_void_p)(
            addresses["glTexImage2D"])
        self.bind_texture = ctypes.CFUNCTYPE(None, enum, ctypes.c_uint)(addresses["glBindTexture"])
        self.active_texture = ctypes.CFUNCTYPE(None, enum)(addresses["glActiveTexture"])
        self.pixel_store = ctypes.CFUNCTYPE(None, enum, int_)(addresses["glPixelStorei"])


def gl_functions(ctx: Any) -> _GL | None:
    """The entry points for :func:`upload`, or None where this moderngl does not expose its
    loader (then ``texture.build_mipmaps()`` it is)."""
    loader = getattr(getattr(ctx, "mglo", None), "_context", None)  # glcontext's or moderngl's DefaultLoader
    load = getattr(loader, "load_opengl_function", None) or getattr(loader, "load", None)
    if load is None:
        return None
    try:
        return _GL(load)
    except (OSError, TypeError, ValueError, AttributeError):
        return None


def bind(gl: _GL, ctx: Any, texture: Any) -> None:
    """Bind ``texture`` on moderngl's own unit for texture work (moderngl binds before each use)."""
    gl.active_texture(GL_TEXTURE0 + ctx.default_texture_unit)
    gl.bind_texture(GL_TEXTURE_2D, texture.glo)


def upload(gl: _GL, ctx: Any, texture: Any, levels: list[np.ndarray], internal_format: int | None = None) -> None:
    """Define ``texture``'s levels 1... from :func:`mip_chain`'s output (level 0 is there);
    ``internal_format``: level 0's where moderngl was given one (sRGB), else moderngl's own."""
    components = texture.components
    eight_bit = levels[0].dtype == np.uint8 if levels else True
    internal = internal_format or INTERNAL_FORMATS[(components, "f1" if eight_bit else "f4")]
    bind(gl, ctx, texture)
    gl.pixel_store(GL_UNPACK_ALIGNMENT, 1)
    for number, level in enumerate(levels, 1):
        data = np.ascontiguousarray(level)
        gl.tex_image_2d(GL_TEXTURE_2D, number, internal, data.shape[1], data.shape[0], 0,
                        PIXEL_FORMATS[components], GL_UNSIGNED_BYTE if eight_bit else GL_FLOAT, data.ctypes.data)


__all__ = ["bind", "gl_functions", "linear_to_srgb", "mip_chain", "srgb_to_linear", "suits", "upload"]
