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

from bumptool.errors import InputError
from bumptool.fileio import check_png_job

#: Derivative filters: (a, b) = cross-smoothing weights (a, b, a); the derivative taps are (-1, 0, 1).
FILTERS: dict[str, tuple[float, float]] = {
    "central": (0.0, 1.0),
    "sobel": (1.0, 2.0),
    "scharr": (3.0, 10.0),
    "prewitt": (1.0, 1.0),
}
CONVENTIONS = ("opengl", "directx")

_BAND_TEXELS = 1 << 16  # texels per band of work: small enough to stay in cache


def _check_height(height: np.ndarray) -> np.ndarray:
    height = np.asarray(height)
    if height.ndim != 2 or height.shape[0] < 1 or height.shape[1] < 1:
        raise ValueError(f"height must be a non-empty (H, W) array, not shape {height.shape}")
    return np.ascontiguousarray(height, dtype=np.float32)


def _check_filter(filter: str) -> tuple[float, float]:
    try:
        return FILTERS[filter]
    except KeyError:
        raise ValueError(f"unknown filter {filter!r}; choose one of {', '.join(FILTERS)}") from None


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
    factor = np.float32(-strength / (2.0 * (2.0 * a + b)))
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
    if bits not in (8, 16):
        raise ValueError(f"bits must be 8 or 16, not {bits}")
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {', '.join(CONVENTIONS)}, not {convention!r}")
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


def _prepare_height(height: np.ndarray, invert: bool, blur: float, wrap: bool) -> np.ndarray:
    height = _check_height(height)
    if invert:
        height = np.float32(1.0) - height
    if blur:
        if not math.isfinite(blur) or blur < 0:
            raise ValueError(f"blur sigma must be a finite number >= 0, not {blur}")
        from scipy import ndimage

        # 'grid-wrap' is the exact periodic extension (scipy's 'wrap' misbehaves for kernels
        # wider than the image); 'nearest' matches clamping to the edge texel.
        height = ndimage.gaussian_filter(
            height, sigma=float(blur), mode="grid-wrap" if wrap else "nearest", truncate=4.0
        ).astype(np.float32, copy=False)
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
    if not math.isfinite(strength):
        raise ValueError(f"strength must be finite, not {strength}")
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
    normals = rgb[..., :3].astype(np.float32) * np.float32(2.0 / top) - np.float32(1.0)
    if convention == "directx":
        normals[..., 1] *= -1.0
    elif convention != "opengl":
        raise ValueError(f"convention must be one of {', '.join(CONVENTIONS)}, not {convention!r}")
    if normalize:
        normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    return normals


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
    """Read the height map ``height``, bake its normal map and write it to the PNG ``out``.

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
    a, b = _check_filter(filter)
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {', '.join(CONVENTIONS)}, not {convention!r}")
    if bits not in (8, 16):
        raise ValueError(f"bits must be 8 or 16, not {bits}")
    if not math.isfinite(strength):
        raise InputError(f"--strength must be a finite number, not {strength}")
    if not math.isfinite(blur) or blur < 0:
        raise InputError(f"--blur must be a finite number >= 0, not {blur}")
    source, target = check_png_job(height, out, force, "bake normal")

    field, notices = imageio.read_height(source, channel)
    for message in notices:
        if notice is not None:
            notice(message)
    field = _prepare_height(field, invert, blur, wrap)
    rows, cols = field.shape

    def produce(r0: int, r1: int) -> np.ndarray:
        return _encoded_rows(field, r0, r1, strength, a, b, wrap, bits, convention)

    imageio.write_png_rows(
        target,
        (rows, cols, 3),
        np.uint8 if bits == 8 else np.uint16,
        produce,
        threads=threads,
        text={"Software": "bumptool", "Comment": f"tangent-space normal map, {convention} convention"},
    )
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
