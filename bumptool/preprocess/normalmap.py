"""Height map -> tangent-space normal map: derivative filters, encoding, and the ``bake normal`` pipeline.

Conventions (the ones ``bumptool bake normal --help`` states):

* ``height`` is an (H, W) float array, h in [0, 1]; x runs right along the columns, y runs UP the
  image (towards decreasing row index); derivatives are in height units per texel.
* ``n = normalize(-S * dh/dx, -S * dh/dy, 1)`` with S the strength: unit normals in the OpenGL /
  glTF tangent-space convention (+Y = up the image = green).
* Encoded as RGB = n * 0.5 + 0.5, rounded to the nearest code of 8 or 16 bits; the DirectX
  convention stores -n.y in green.
* Filters: ``central`` is the two-tap difference (h[x+1] - h[x-1]) / 2; ``sobel`` (1, 2, 1),
  ``scharr`` (3, 10, 3) and ``prewitt`` (1, 1, 1) add smoothing across the derivative direction.
  Each is divided by its weight sum, so a linear ramp of slope c gives exactly c with every filter.
  On a sampled sine of period P the central difference gives sin(w)/w of the true slope
  (w = 2*pi/P): 0.6 % low at P = 32, 0.16 % at P = 64.
* Edges: by default samples wrap around (the map tiles); ``wrap=False`` clamps them to the edge
  texel (like GL_CLAMP_TO_EDGE), which halves the one-sided slope in the border texels.

The work is done in bands of rows spread over threads (numpy and deflate release the GIL); a band
needs only its neighbouring rows, so :func:`bake_normal_file` streams straight from the height
array into the PNG encoder without ever holding the (H, W, 3) float normals.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from bumptool.errors import InputError, check_choice, check_number
from bumptool.fileio import check_png_job
from bumptool.preprocess.choices import BITS, CONVENTIONS, FILTERS

_BAND_TEXELS = 1 << 16  # texels per band of work: small enough to stay in cache


def _check_height(height: np.ndarray) -> np.ndarray:
    height = np.asarray(height)
    if height.ndim != 2 or height.shape[0] < 1 or height.shape[1] < 1:
        raise ValueError(f"height must be a non-empty (H, W) array, not shape {height.shape}")
    return np.ascontiguousarray(height, dtype=np.float32)


def _check_filter(filter: str) -> tuple[float, float]:
    check_choice("filter", filter, tuple(FILTERS))
    return FILTERS[filter]


def _rows_with_halo(height: np.ndarray, r0: int, r1: int, wrap: bool) -> np.ndarray:
    """Rows r0-1 .. r1 (inclusive) of ``height``, wrapped or clamped at the top and bottom."""
    rows = height.shape[0]
    if r0 >= 1 and r1 < rows:
        return height[r0 - 1 : r1 + 1]
    index = np.arange(r0 - 1, r1 + 1)
    index = index % rows if wrap else np.clip(index, 0, rows - 1)
    return height[index]


def _horizontal_difference(rows: np.ndarray, wrap: bool) -> np.ndarray:
    """D[:, x] = h[:, x+1] - h[:, x-1] with wrapped or clamped columns."""
    out = np.empty_like(rows)
    width = rows.shape[1]
    if width == 1:
        out[:] = 0.0
        return out
    np.subtract(rows[:, 2:], rows[:, :-2], out=out[:, 1:-1])
    if wrap:
        np.subtract(rows[:, 1], rows[:, -1], out=out[:, 0])
        np.subtract(rows[:, 0], rows[:, -2], out=out[:, -1])
    else:
        np.subtract(rows[:, 1], rows[:, 0], out=out[:, 0])
        np.subtract(rows[:, -1], rows[:, -2], out=out[:, -1])
    return out


def _horizontal_smooth(values: np.ndarray, a: float, b: float, wrap: bool) -> np.ndarray:
    """a*v[x-1] + b*v[x] + a*v[x+1] with wrapped or clamped columns (unnormalised)."""
    if a == 0.0:
        return values * np.float32(b) if b != 1.0 else values
    width = values.shape[1]
    out = values * np.float32(b)
    if width == 1:
        out += values * np.float32(2 * a)
        return out
    side = np.empty_like(values)
    side[:, 1:-1] = values[:, :-2] + values[:, 2:]
    if wrap:
        side[:, 0] = values[:, -1] + values[:, 1]
        side[:, -1] = values[:, -2] + values[:, 0]
    else:
        side[:, 0] = values[:, 0] + values[:, 1]
        side[:, -1] = values[:, -2] + values[:, -1]
    side *= np.float32(a)
    out += side
    return out


def _gradient_rows(
    height: np.ndarray, r0: int, r1: int, a: float, b: float, wrap: bool
) -> tuple[np.ndarray, np.ndarray]:
    """(dh/dx, dh/dy) for rows r0..r1-1, up to the common 1 / (2 (2a + b)) factor."""
    rows = _rows_with_halo(height, r0, r1, wrap)
    diff = _horizontal_difference(rows, wrap)  # (n + 2, W)
    if a == 0.0:
        gx = diff[1:-1] * np.float32(b) if b != 1.0 else diff[1:-1]
    else:
        gx = diff[1:-1] * np.float32(b)
        side = diff[:-2] + diff[2:]
        side *= np.float32(a)
        gx += side
    up = rows[:-2] - rows[2:]  # y up: the row above minus the row below
    gy = _horizontal_smooth(up, a, b, wrap)
    return gx, gy


def _parallel_bands(height: int, width: int, work: Callable[[int, int], None], threads: int | None) -> None:
    step = max(1, _BAND_TEXELS // max(1, width))
    bands = [(r0, min(height, r0 + step)) for r0 in range(0, height, step)]
    workers = min(len(bands), max(1, threads or os.cpu_count() or 1))
    if workers == 1:
        for band in bands:
            work(*band)
        return
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="normalmap") as pool:
        for _ in pool.map(lambda band: work(*band), bands):
            pass


def height_gradient(
    height: np.ndarray, filter: str = "central", wrap: bool = True, *, threads: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Slopes of an (H, W) height field: (dh/dx, dh/dy), each (H, W) float32, in height units
    per texel, x right along the columns, y UP the image. See the module docstring for filters."""
    height = _check_height(height)
    a, b = _check_filter(filter)
    scale = np.float32(1.0 / (2.0 * (2.0 * a + b)))
    gx = np.empty_like(height)
    gy = np.empty_like(height)

    def work(r0: int, r1: int) -> None:
        x, y = _gradient_rows(height, r0, r1, a, b, wrap)
        np.multiply(x, scale, out=gx[r0:r1])
        np.multiply(y, scale, out=gy[r0:r1])

    _parallel_bands(*height.shape, work, threads)
    return gx, gy


def _normal_components(
    height: np.ndarray, r0: int, r1: int, strength: float, a: float, b: float, wrap: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit-normal components (nx, ny, nz), each (r1 - r0, W) float32, for rows r0..r1-1."""
    gx, gy = _gradient_rows(height, r0, r1, a, b, wrap)
    factor = -strength / (2.0 * (2.0 * a + b))
    if abs(factor) > _STEEP_FACTOR:
        return _steep_normal_components(gx, gy, factor)
    factor = np.float32(factor)
    nx = gx * factor
    ny = gy * factor
    nz = nx * nx
    nz += ny * ny
    nz += np.float32(1.0)
    np.sqrt(nz, out=nz)
    np.reciprocal(nz, out=nz)
    nx *= nz
    ny *= nz
    return nx, ny, nz


_STEEP_FACTOR = 1e15  # above this slope multiplier, float32 n.x^2 + n.y^2 + 1 could overflow


def _steep_normal_components(
    gx: np.ndarray, gy: np.ndarray, factor: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unit normal of (factor*gx, factor*gy, 1) for a huge ``factor`` (up to the largest
    float): normalised as (sign*gx, sign*gy, 1/|factor|) in float64, so nothing is squared out
    of range. A texel without slope keeps (0, 0, 1), whatever the strength."""
    sign = math.copysign(1.0, factor)
    x = gx.astype(np.float64) * sign
    y = gy.astype(np.float64) * sign
    z = np.full(x.shape, 1.0 / abs(factor))
    length = np.sqrt(x * x + y * y + z * z)
    flat = (x == 0.0) & (y == 0.0)
    length[flat] = 1.0
    z[flat] = 1.0
    return ((x / length).astype(np.float32), (y / length).astype(np.float32),
            (z / length).astype(np.float32))


def _normal_rows(
    height: np.ndarray, r0: int, r1: int, strength: float, a: float, b: float, wrap: bool
) -> np.ndarray:
    """Unit normals (r1 - r0, W, 3) float32 for rows r0..r1-1 (the core of height_to_normal)."""
    nx, ny, nz = _normal_components(height, r0, r1, strength, a, b, wrap)
    out = np.empty(nx.shape + (3,), dtype=np.float32)
    out[..., 0] = nx
    out[..., 1] = ny
    out[..., 2] = nz
    return out


def _encode_scale(bits: int, convention: str) -> tuple[float, np.ndarray]:
    check_choice("bits", bits, BITS)
    check_choice("convention", convention, CONVENTIONS)
    half = 127.5 if bits == 8 else 32767.5
    scale = np.array([half, -half if convention == "directx" else half, half], dtype=np.float32)
    return half, scale


def _encoded_rows(
    height: np.ndarray, r0: int, r1: int, strength: float, a: float, b: float, wrap: bool,
    bits: int, convention: str,
) -> np.ndarray:
    """encode_normal(_normal_rows(...)) without the interleaved float array: same values, bit
    for bit (the same float32 operations per element; the clip is a no-op on unit normals)."""
    half, scale = _encode_scale(bits, convention)
    components = _normal_components(height, r0, r1, strength, a, b, wrap)
    out = np.empty(components[0].shape + (3,), dtype=np.uint8 if bits == 8 else np.uint16)
    offset = np.float32(half + 0.5)
    for channel, values in enumerate(components):
        values *= scale[channel]
        np.add(values, offset, out=out[..., channel], casting="unsafe")  # float32 sum, then cast
    return out


_BLUR_TRUNCATE = 4.0  # kernel radius = int(4 sigma + 0.5) taps, as scipy.ndimage.gaussian_filter
_DIRECT_BLUR_RADIUS = 32  # wider kernels go through the FFT path below
_FOLD_LIMIT = 64  # kernels up to this many image lengths are folded tap by tap
_FLAT_SIGMA_LENGTHS = 1e15


def _blur_weights(sigma: float, radius: int, count: int) -> np.ndarray:
    """Taps 0..count-1 of scipy's truncated Gaussian kernel (normalised over |k| <= radius),
    float64, zero past ``radius``; the normaliser comes in closed form for kernels too long
    to hold (there sigma > 16, where a sum over the integers equals the integral to 1e-300)."""
    k = np.arange(count, dtype=np.float64)
    taps = np.where(k <= radius, np.exp(-0.5 * (k / sigma) ** 2), 0.0)
    if radius <= _FOLD_LIMIT * count:
        ks = np.arange(1, radius + 1, dtype=np.float64)
        total = 1.0 + 2.0 * float(np.exp(-0.5 * (ks / sigma) ** 2).sum())
    else:
        tail = math.sqrt(math.pi / 2.0) * sigma * math.erfc((radius + 0.5) / (sigma * math.sqrt(2.0)))
        total = math.sqrt(2.0 * math.pi) * sigma - 2.0 * tail
    return taps / total


def _wide_blur_1d(values: np.ndarray, sigma: float, wrap: bool) -> np.ndarray:
    """scipy's ``gaussian_filter1d(values, sigma, mode='grid-wrap' | 'nearest')`` along the last
    axis, through FFTs, in memory and time bounded by the image, whatever sigma is.

    Wrapping folds the kernel modulo the line length (a kernel over 64 lengths long is flat to
    double precision: every line becomes its mean). Clamping splits each output into the taps
    that land on the line (a linear convolution with the kernel's middle 2N - 1 taps) and the
    two tails that land on the repeated edge texels (their weights in closed form)."""
    from scipy import fft as sfft
    from scipy.signal import fftconvolve

    n = values.shape[-1]
    radius = int(_BLUR_TRUNCATE * sigma + 0.5)
    weights = _blur_weights(sigma, radius, n + 1)
    out = np.empty_like(values)
    step = max(1, (1 << 22) // n)  # lines per chunk: FFT buffers of a few tens of MiB
    lines = values.reshape(-1, n)
    result = out.reshape(-1, n)
    if wrap:
        if radius > _FOLD_LIMIT * n:
            np.copyto(result, lines.mean(axis=1, dtype=np.float64)[:, None])
            return out
        k = np.arange(-radius, radius + 1)
        folded = np.bincount(k % n, np.exp(-0.5 * (k / sigma) ** 2), minlength=n)
        spectrum = sfft.rfft(folded / folded.sum())
        for r0 in range(0, len(lines), step):
            chunk = sfft.rfft(lines[r0:r0 + step].astype(np.float64), axis=-1)
            result[r0:r0 + step] = sfft.irfft(chunk * spectrum, n=n, axis=-1)
        return out
    middle = np.concatenate([weights[n - 1:0:-1], weights[:n]])  # taps -(n-1) .. n-1
    # tails[m - 1] = T(m), the weight of the taps k >= m: (1 - w0) / 2 - (w1 + ... + w_{m-1})
    tails = np.maximum(0.5 * (1.0 - weights[0]) - np.concatenate([[0.0], np.cumsum(weights[1:n])]), 0.0)
    left, right = tails, tails[::-1]  # output i: T(i + 1) beyond the first texel, T(n - i) beyond the last
    for r0 in range(0, len(lines), step):
        chunk = lines[r0:r0 + step].astype(np.float64)
        full = fftconvolve(chunk, middle[None, :], mode="full", axes=-1)
        result[r0:r0 + step] = (full[:, n - 1:2 * n - 1] + chunk[:, :1] * left + chunk[:, -1:] * right)
    return out


def gaussian_blur(height: np.ndarray, sigma: float, wrap: bool = True) -> np.ndarray:
    """(H, W) float32 Gaussian blur, sigma in texels, wrapping (tileable) or clamping to the edge
    texel; equal to ``scipy.ndimage.gaussian_filter(truncate=4.0)`` with mode ``grid-wrap`` or
    ``nearest``. Kernels wider than 65 taps are applied with FFTs, so memory and time stay
    bounded by the image size for any finite sigma (a sigma of 1e9 flattens the map)."""
    from scipy import ndimage

    check_number("blur sigma", sigma, at_least=0)
    out = np.asarray(height, dtype=np.float32)
    # Past 1e15 image lengths every kernel is flat over the image to double precision (weights
    # differ by (n / sigma)^2 < 1e-30), so larger sigmas (up to 1.8e308) give the same result.
    sigma = min(float(sigma), _FLAT_SIGMA_LENGTHS * max(out.shape))
    for axis in (0, 1):
        radius = int(_BLUR_TRUNCATE * sigma + 0.5)
        if radius == 0:
            continue  # a one-tap kernel (sigma < 0.125): the identity
        if radius <= _DIRECT_BLUR_RADIUS:
            # 'grid-wrap' is the exact periodic extension (scipy's 'wrap' misbehaves for
            # kernels wider than the image); 'nearest' matches clamping to the edge texel.
            out = ndimage.gaussian_filter1d(out, sigma, axis=axis, truncate=_BLUR_TRUNCATE,
                                            mode="grid-wrap" if wrap else "nearest")
        else:
            moved = np.ascontiguousarray(np.moveaxis(out, axis, -1))
            out = np.moveaxis(_wide_blur_1d(moved, float(sigma), wrap), -1, axis)
    return np.ascontiguousarray(out, dtype=np.float32)


def _prepare_height(height: np.ndarray, invert: bool, blur: float, wrap: bool) -> np.ndarray:
    height = _check_height(height)
    if invert:
        height = np.float32(1.0) - height
    if blur:
        height = gaussian_blur(height, blur, wrap)
    return height


def height_to_normal(
    height: np.ndarray,
    strength: float = 1.0,
    filter: str = "central",
    wrap: bool = True,
    invert: bool = False,
    blur: float = 0.0,
    *,
    threads: int | None = None,
) -> np.ndarray:
    """Unit tangent-space normals (H, W, 3) float32 of an (H, W) height field, OpenGL convention.

    ``n = normalize(-strength * dh/dx, -strength * dh/dy, 1)``, x right, y up the image,
    slopes per texel from ``filter`` (central, sobel, scharr, prewitt: all exact on a ramp).
    ``wrap``: derivatives wrap around the edges (tileable), else samples clamp to the edge.
    ``invert``: use 1 - h (a depth map). ``blur``: Gaussian pre-filter sigma in texels
    (wrap-aware when tiling; 0 = off).
    """
    a, b = _check_filter(filter)
    check_number("strength", strength)
    height = _prepare_height(height, invert, blur, wrap)
    out = np.empty(height.shape + (3,), dtype=np.float32)

    def work(r0: int, r1: int) -> None:
        out[r0:r1] = _normal_rows(height, r0, r1, strength, a, b, wrap)

    _parallel_bands(*height.shape, work, threads)
    return out


def encode_normal(normals: np.ndarray, bits: int = 8, convention: str = "opengl") -> np.ndarray:
    """Quantise unit normals (..., 3) to RGB = n * 0.5 + 0.5: uint8 (bits=8) or uint16 (bits=16).

    Rounds to the nearest code (0.5 maps to 128 / 32768). ``convention="directx"`` stores -n.y
    in green. Components are clipped to [-1, 1].
    """
    half, scale = _encode_scale(bits, convention)
    normals = np.asarray(normals, dtype=np.float32)
    if normals.shape[-1:] != (3,):
        raise ValueError(f"normals must have shape (..., 3), not {normals.shape}")
    # round(x * half + half) == floor(x * half + half + 0.5); x * half + half + 0.5 >= 0 here.
    value = normals * scale
    value += np.float32(half + 0.5)
    np.clip(value, 0.0, 2.0 * half, out=value)
    return value.astype(np.uint8 if bits == 8 else np.uint16)


def decode_normal(rgb: np.ndarray, convention: str = "opengl", normalize: bool = True) -> np.ndarray:
    """Inverse of :func:`encode_normal`: uint8/uint16 (..., 3) RGB -> float32 (..., 3) normals."""
    rgb = np.asarray(rgb)
    if rgb.dtype not in (np.uint8, np.uint16):
        raise ValueError(f"rgb must be uint8 or uint16, not {rgb.dtype}")
    top = float(np.iinfo(rgb.dtype).max)
    check_choice("convention", convention, CONVENTIONS)
    normals = rgb[..., :3].astype(np.float32) * np.float32(2.0 / top) - np.float32(1.0)
    if convention == "directx":
        normals[..., 1] *= -1.0
    if normalize:
        normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    return normals


def write_normal_png(
    height: np.ndarray,
    out: str | Path,
    *,
    strength: float = 1.0,
    filter: str = "central",
    wrap: bool = True,
    convention: str = "opengl",
    bits: int = 8,
    threads: int | None = None,
) -> Path:
    """Write the normal map of an (H, W) float32 height field to the PNG ``out``, atomically,
    band by band over threads: the values of ``encode_normal(height_to_normal(...))`` without
    ever holding the (H, W, 3) normals (peak memory: the height field plus a few bands)."""
    from bumptool.preprocess import pngwrite

    a, b = _check_filter(filter)
    _encode_scale(bits, convention)
    check_number("strength", strength)
    field = _check_height(height)

    def produce(r0: int, r1: int) -> np.ndarray:
        return _encoded_rows(field, r0, r1, strength, a, b, wrap, bits, convention)

    return pngwrite.write_png_rows(
        out,
        (*field.shape, 3),
        np.uint8 if bits == 8 else np.uint16,
        produce,
        threads=threads,
        text={"Software": "bumptool", "Comment": f"tangent-space normal map, {convention} convention"},
    )


def encode_normal_float(normals: np.ndarray, convention: str = "opengl") -> np.ndarray:
    """Unit normals (..., 3) -> float32 RGB = n * 0.5 + 0.5 (unquantised, for EXR); DirectX
    stores -n.y in green, as :func:`encode_normal` does."""
    _encode_scale(8, convention)
    rgb = np.asarray(normals, dtype=np.float32) * np.float32(0.5)
    if convention == "directx":
        rgb[..., 1] *= np.float32(-1.0)
    rgb += np.float32(0.5)
    return rgb


def write_normal_exr(
    height: np.ndarray, out: str | Path, *, strength: float = 1.0, filter: str = "central",
    wrap: bool = True, convention: str = "opengl", threads: int | None = None,
) -> Path:
    """Write the normal map of an (H, W) height field to the OpenEXR file ``out`` as float32
    R, G, B = n * 0.5 + 0.5 (:func:`encode_normal_float`), atomically."""
    from bumptool.preprocess import imageio

    normals = height_to_normal(height, strength, filter, wrap, threads=threads)
    return imageio.write_exr(out, encode_normal_float(normals, convention),
                             comment=f"tangent-space normal map, {convention} convention, RGB = n * 0.5 + 0.5")


def bake_normal_file(
    height: str | Path,
    out: str | Path,
    *,
    strength: float = 1.0,
    filter: str = "central",
    wrap: bool = True,
    convention: str = "opengl",
    invert: bool = False,
    bits: int = 8,
    blur: float = 0.0,
    force: bool = False,
    notice: Callable[[str], None] | None = None,
    threads: int | None = None,
    channel: str = "luminance",
) -> dict:
    """Read the height map ``height``, bake its normal map and write it to ``out``: a PNG of
    ``bits`` per channel, or, for a ``.exr`` path, float32 OpenEXR (``bits`` 32 in the report).

    Validates first (the input is a readable non-empty file; ``out`` ends in .png, is not the
    input, its folder exists, and it does not exist unless ``force``), then reads (see
    :func:`bumptool.preprocess.imageio.read_height`, from ``channel``; its notices go to
    ``notice``), computes
    (see :func:`height_to_normal`) and writes the PNG atomically, band by band over threads.
    Returns a report: ``width``, ``height``, ``bits``, ``filter``, ``strength``, ``wrap``,
    ``convention``, ``invert``, ``blur``, ``output``, ``bytes``, ``seconds``, ``notices``.
    """
    from bumptool.preprocess import imageio

    start = time.perf_counter()
    _check_filter(filter)
    check_choice("convention", convention, CONVENTIONS)
    check_choice("bits", bits, BITS)
    check_number("--strength", strength, error=InputError)
    check_number("--blur", blur, at_least=0, error=InputError)
    source, target = check_png_job(height, out, force, "bake normal", (".png", ".exr"))

    field, notices = imageio.read_height(source, channel)
    for message in notices:
        if notice is not None:
            notice(message)
    field = _prepare_height(field, invert, blur, wrap)
    rows, cols = field.shape
    if target.suffix.lower() == ".exr":
        write_normal_exr(field, target, strength=strength, filter=filter, wrap=wrap,
                         convention=convention, threads=threads)
        bits = 32
    else:
        write_normal_png(field, target, strength=strength, filter=filter, wrap=wrap,
                         convention=convention, bits=bits, threads=threads)
    return {
        "width": cols,
        "height": rows,
        "bits": bits,
        "filter": filter,
        "strength": strength,
        "wrap": wrap,
        "convention": convention,
        "invert": invert,
        "blur": blur,
        "output": str(target),
        "bytes": target.stat().st_size,
        "seconds": time.perf_counter() - start,
        "notices": notices,
    }
