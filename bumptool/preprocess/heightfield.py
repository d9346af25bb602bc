"""Normal map -> height map (Frankot–Chellappa integration) and the normal-map convention guess from curl.

Conventions are those of ``bake normal`` (:mod:`bumptool.preprocess.normalmap`): x runs right
along the columns, y runs UP the image, slopes are in height units per texel, and a normal map
stores ``n = normalize(-S dh/dx, -S dh/dy, 1)`` as RGB = n * 0.5 + 0.5 (OpenGL: green = +y;
DirectX: green flipped). So a normal gives the slopes ``dh/dx = -nx / (S nz)``,
``dh/dy = -ny / (S nz)``, and :func:`integrate_slopes` finds the height whose slopes are closest
to them in the least-squares sense (Frankot & Chellappa 1988), in the Fourier domain:

    H(w) = (conj(Dx) P + conj(Dy) Q) / (|Dx|^2 + |Dy|^2),   H(0) = 0 (the mean is unknown)

with Dx, Dy the spectra of the derivative operator. ``filter="spectral"`` (the default) uses the
ideal derivative i*w, right for normal maps from any baker; ``central|sobel|scharr|prewitt`` use
the exact spectra of ``bake normal``'s filters, which inverts a bumptool map to the quantisation
noise (their null modes, e.g. the checkerboard for central differences, come back as 0; modes
next to them amplify the rounding noise, most for sobel, whose response vanishes along the
whole Nyquist lines). The
Fourier method assumes the map tiles; with ``wrap=False`` it works on the map mirrored to 2H x 2W
(the height's half-sample-symmetric extension), computed with cosine and sine transforms of the
H x W map itself (DCT-based Poisson integration): that extension is exactly the ``--clamp``
edge rule of ``bake normal``, and it never wraps one edge onto the other.

The convention guess (:func:`guess_convention`) uses integrability: a slope field (p, q) of a
height has zero curl dq/dx - dp/dy. Read with the right convention a baked map is curl-free up
to quantisation; read with green flipped its curl is 2 d2h/dxdy. A field with no mixed second
derivative (h = f(x) + g(y), or flat) cannot tell the two apart, and the guess says so.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bumptool.errors import InputError, check_choice, check_number
from bumptool.fileio import check_input_file, check_png_job
from bumptool.preprocess.choices import BITS, CONVENTIONS, FILTERS, INTEGRATION_FILTERS

#: Normals are clamped to at least this z before slopes are taken (slope <= ~20 / strength).
MIN_NZ = 0.05

#: The guess is "undecided" unless the wrong reading's curl is at least 1 / (1 - this) times
#: the right one's (0.5: twice).
MIN_CONFIDENCE = 0.5

#: ... or unless the larger curl is this many times the quantisation noise's curl.
NOISE_FACTOR = 1.5

_TIFF_MAGIC = (b"II*\x00", b"MM\x00*")


# --------------------------------------------------------------------------------------------
# reading normal maps


def read_normal_map(path: str | Path) -> tuple[np.ndarray, int, list[str]]:
    """Read a tangent-space normal map: returns ``(encoded, bits, notices)``.

    ``encoded`` is (H, W, 3) float32 in [0, 1], the stored RGB (n * 0.5 + 0.5) as read; ``bits``
    the sample depth (8, 16, or 32 for float TIFFs and OpenEXR files). Alpha is dropped (with a notice); grayscale
    images are refused, as are float images with values outside [0, 1]. TIFFs are read with
    tifffile and 16-bit colour PNGs with :func:`~bumptool.preprocess.imageio.read_png16_colour`
    (16 bits kept; where it cannot, Pillow reads them at 8 bits and a notice says so), everything
    else with Pillow. Bad files raise :class:`~bumptool.errors.InputError`.
    """
    from bumptool.preprocess import imageio

    path = Path(path)
    notices: list[str] = []
    data = None
    try:
        path = check_input_file(path)
        if imageio._head(path, 4) in _TIFF_MAGIC:
            data = imageio._tiff_array(path)
        elif imageio.is_exr(path):
            data = imageio.read_exr(path)
        ihdr = imageio._png_ihdr(path)
    except OSError as error:
        raise InputError(f"cannot be read ({error.strerror or error})", path) from None
    if data is None and ihdr is not None and ihdr[2] == 16 and ihdr[3] in (2, 6):
        data = imageio.read_png16_colour(path)
        if data is None:
            notices.append("read at 8-bit precision: Pillow decodes this 16-bit colour PNG "
                           "(interlaced or adaptively filtered) at 8 bits; a 16-bit TIFF keeps all 16")
    if data is None:
        image = imageio.open_image(path)
        try:
            mode = image.mode
            if mode in ("1", "L", "LA", "La", "I", "F") or mode.startswith("I;16"):
                raise InputError("is a grayscale image, not an RGB tangent-space normal map", path)
            data = np.asarray(image if mode in ("RGB", "RGBA") else
                              image.convert("RGBA" if "A" in mode else "RGB"))
        finally:
            image.close()
    if data.ndim == 2 or data.shape[2] < 3:
        raise InputError("is a grayscale image, not an RGB tangent-space normal map", path)
    if data.shape[2] > 3:
        notices.append("ignored the alpha channel")
    rgb = data[..., :3]
    if rgb.dtype == np.uint8 or rgb.dtype == np.uint16:
        bits = 8 * rgb.dtype.itemsize
        return np.divide(rgb, np.float32(2**bits - 1), dtype=np.float32), bits, notices
    if rgb.dtype.kind != "f":
        raise InputError(f"has samples of type {rgb.dtype}; normal maps must be 8/16-bit or float", path)
    encoded = np.asarray(rgb, dtype=np.float32)
    if not np.isfinite(encoded).all() or encoded.min() < 0.0 or encoded.max() > 1.0:
        raise InputError("float normal map has values outside [0, 1] (or NaN/infinite); store "
                         "RGB = n * 0.5 + 0.5", path)
    return encoded, 32, notices


def decode_normals(encoded: np.ndarray, convention: str = "opengl",
                   notices: list[str] | None = None) -> np.ndarray:
    """Encoded RGB (H, W, 3) in [0, 1] -> unit normals (H, W, 3) float32, OpenGL convention.

    ``convention="directx"`` flips green. A map whose blue channel is 0 everywhere is a
    two-channel (BC5 / RG) map: z is rebuilt as sqrt(1 - x^2 - y^2) (a notice is appended to
    ``notices``). Zero-length texels become (0, 0, 1).
    """
    check_choice("convention", convention, CONVENTIONS)
    normals = np.asarray(encoded, dtype=np.float32) * np.float32(2.0) - np.float32(1.0)
    if normals.ndim != 3 or normals.shape[2] != 3:
        raise ValueError(f"encoded normals must have shape (H, W, 3), not {normals.shape}")
    if convention == "directx":
        normals[..., 1] *= -1.0
    if np.all(encoded[..., 2] == 0.0):
        xy = np.minimum(normals[..., 0] ** 2 + normals[..., 1] ** 2, 1.0)
        normals[..., 2] = np.sqrt(1.0 - xy)
        if notices is not None:
            notices.append("the blue channel is 0 everywhere: read as a two-channel (RG) map, "
                           "z rebuilt from x and y")
    length = np.sqrt(np.einsum("...i,...i->...", normals, normals))  # ~6x np.linalg.norm's speed
    empty = length < 1e-6
    if empty.any():
        normals[empty] = (0.0, 0.0, 1.0)
        length[empty] = 1.0
    normals /= length[..., None]
    return normals


def normal_slopes(normals: np.ndarray, strength: float = 1.0) -> tuple[np.ndarray, np.ndarray, int]:
    """Slopes (dh/dx, dh/dy) of unit normals (H, W, 3) baked with ``strength``: each (H, W)
    float32, ``-n.xy / (strength * max(n.z, MIN_NZ))``. Also returns how many texels had
    n.z < MIN_NZ (normals at or below the surface plane, clamped)."""
    check_number("strength", strength, nonzero=True)
    nz = normals[..., 2]
    clamped = int(np.count_nonzero(nz < MIN_NZ))
    scale = np.float32(-1.0 / strength) / np.maximum(nz, np.float32(MIN_NZ))
    return normals[..., 0] * scale, normals[..., 1] * scale, clamped


# --------------------------------------------------------------------------------------------
# integration


def _derivative_spectra(wx: np.ndarray, wr: np.ndarray, filter: str) -> tuple[np.ndarray, np.ndarray]:
    """(ax, ay), float32, broadcasting to (rows, cols): at angular frequencies ``wx`` (1, cols)
    along x and ``wr`` (rows, 1) down the rows, the spectra of d/dx and d/dy (y up) are
    i * ax and i * ay."""
    if filter == "spectral":
        # The ideal derivative; at the Nyquist frequency (-1)^x has no defined slope: 0.
        return wx * (np.abs(wx) < np.float32(np.pi)), -wr * (np.abs(wr) < np.float32(np.pi))
    a, b = FILTERS[filter]  # (integrate_slopes checked the name)
    # bake normal: x taps (h[x+1] - h[x-1]) / 2 -> i sin(w); y up: (h[r-1] - h[r+1]) / 2 ->
    # -i sin(w_r); the cross smoothing (a, b, a) / (2a + b) -> (b + 2a cos w) / (b + 2a).
    if a == 0.0:
        return np.sin(wx), -np.sin(wr)
    smooth_r = (b + 2.0 * a * np.cos(wr)) / (b + 2.0 * a)
    smooth_x = (b + 2.0 * a * np.cos(wx)) / (b + 2.0 * a)
    return (np.sin(wx) * smooth_r).astype(np.float32), (-np.sin(wr) * smooth_x).astype(np.float32)


def _inverse_power(ax: np.ndarray, ay: np.ndarray) -> np.ndarray:
    """1 / (ax^2 + ay^2), with 0 at the null modes (the mean, and a filter's blind spots)."""
    power = np.square(ax) + np.square(ay)
    power[power < np.float32(1e-8)] = np.inf
    return np.reciprocal(power, out=power)


def _integrate_periodic(p: np.ndarray, q: np.ndarray, filter: str, workers: int) -> np.ndarray:
    """Frankot–Chellappa on the periodic grid: H = -i (ax P + ay Q) / (ax^2 + ay^2)."""
    from scipy import fft

    rows, cols = p.shape
    wx = (2.0 * np.pi * np.fft.rfftfreq(cols)).astype(np.float32)[None, :]
    wr = (2.0 * np.pi * np.fft.fftfreq(rows)).astype(np.float32)[:, None]
    ax, ay = _derivative_spectra(wx, wr, filter)
    spectrum = fft.rfft2(p, workers=workers)
    spectrum *= ax
    other = fft.rfft2(q, workers=workers)
    other *= ay
    spectrum += other
    del other
    spectrum *= _inverse_power(ax, ay)
    spectrum *= np.complex64(-1j)  # conj(i ax) P + conj(i ay) Q = -i (ax P + ay Q)
    return fft.irfft2(spectrum, s=p.shape, workers=workers)


def _integrate_mirrored(p: np.ndarray, q: np.ndarray, filter: str, workers: int) -> np.ndarray:
    """Frankot–Chellappa on the (2H, 2W) mirror image, through cosine and sine transforms.

    The height's half-sample-symmetric extension has the DFT E * DCT-II(h), E a phase factor;
    dh/dx is odd along x (E * -i * DST-II along x) and dh/dy odd along y, so the periodic
    formula becomes DCT(h)[l, k] = -(ax DST_x DCT_y(p)[l, k-1] + ay DCT_x DST_y(q)[l-1, k]) /
    (ax^2 + ay^2) at w = pi k / W, pi l / H: exactly the mirrored FFT at a quarter of the work.
    """
    from scipy import fft

    rows, cols = p.shape
    wx = (np.pi * np.arange(cols) / cols).astype(np.float32)[None, :]
    wr = (np.pi * np.arange(rows) / rows).astype(np.float32)[:, None]
    ax, ay = _derivative_spectra(wx, wr, filter)
    along_x = fft.dct(fft.dst(p, type=2, axis=1, workers=workers), type=2, axis=0, workers=workers)
    along_y = fft.dst(fft.dct(q, type=2, axis=1, workers=workers), type=2, axis=0, workers=workers)
    spectrum = np.zeros_like(along_x)
    spectrum[:, 1:] = along_x[:, :-1]  # DST-II index k holds frequency k + 1
    spectrum *= ax
    spectrum[1:, :] += along_y[:-1, :] * ay[1:]
    spectrum *= _inverse_power(ax, ay)
    np.negative(spectrum, out=spectrum)
    return fft.idctn(spectrum, type=2, workers=workers)


def integrate_slopes(
    dhdx: np.ndarray,
    dhdy: np.ndarray,
    wrap: bool = True,
    filter: str = "spectral",
    *,
    workers: int | None = None,
) -> np.ndarray:
    """The height (H, W) float32 with mean 0 whose slopes best fit ``dhdx`` and ``dhdy``.

    ``dhdx``, ``dhdy``: (H, W) slopes in height units per texel, x right, y UP the image.
    ``wrap``: the map tiles (periodic Frankot–Chellappa); else the slopes are mirrored (no
    periodicity assumed; done with cosine/sine transforms). ``filter``: the derivative the
    slopes were taken with, see the module docstring. ``workers``: FFT threads (default: every
    core).
    """
    p = np.asarray(dhdx, dtype=np.float32)
    q = np.asarray(dhdy, dtype=np.float32)
    if p.ndim != 2 or p.shape != q.shape or p.size == 0:
        raise ValueError(f"slopes must be two non-empty (H, W) arrays of one shape, not {p.shape}, {q.shape}")
    check_choice("filter", filter, INTEGRATION_FILTERS)
    integrate = _integrate_periodic if wrap else _integrate_mirrored
    height = integrate(p, q, filter, workers or -1)
    height -= height.mean(dtype=np.float64)
    return np.ascontiguousarray(height, dtype=np.float32)


def normal_to_height(
    normals: np.ndarray,
    strength: float = 1.0,
    wrap: bool = True,
    filter: str = "spectral",
    *,
    workers: int | None = None,
) -> np.ndarray:
    """Height (H, W) float32, mean 0, in the units of ``bake normal``'s heights, from unit
    normals (H, W, 3) (OpenGL convention) baked with ``strength``: the inverse of
    :func:`bumptool.preprocess.normalmap.height_to_normal` up to the mean."""
    dhdx, dhdy, _ = normal_slopes(normals, strength)
    return integrate_slopes(dhdx, dhdy, wrap, filter, workers=workers)


def write_unit_png(target: Path, values: np.ndarray, bits: int, comment: str,
                   threads: int | None = None) -> None:
    """Write (H, W) values in [0, 1] (clipped) as an 8- or 16-bit grayscale PNG, rounded to the
    nearest code, atomically."""
    from bumptool.preprocess import pngwrite

    check_choice("bits", bits, BITS)
    top = np.float32(2**bits - 1)
    codes = np.clip(values, 0.0, 1.0) * top
    codes += np.float32(0.5)
    pngwrite.write_png(target, codes.astype(np.uint8 if bits == 8 else np.uint16), threads=threads,
                      text={"Software": "bumptool", "Comment": comment})


def bake_height_file(
    normal: str | Path,
    out: str | Path,
    *,
    strength: float = 1.0,
    convention: str = "opengl",
    wrap: bool = True,
    filter: str = "spectral",
    bits: int = 16,
    force: bool = False,
    notice: Callable[[str], None] | None = None,
) -> dict:
    """Read the normal map ``normal``, integrate it to a height map and write it to the PNG ``out``
    (or, for a ``.exr`` path, a float32 OpenEXR ``Y`` channel; ``bits`` 32 in the report).

    Validates first (see :func:`bumptool.fileio.check_png_job`), reads (:func:`read_normal_map`,
    :func:`decode_normals`; notices go to ``notice``), integrates (:func:`normal_to_height`) and
    writes the height normalised to [0, 1] as a grayscale PNG. The original heights are
    ``value * range + minimum`` (mean 0). Returns a report: ``width``, ``height``, ``bits``,
    ``strength``, ``convention``, ``wrap``, ``filter``, ``range``, ``minimum``,
    ``clamped_texels``, ``output``, ``bytes``, ``seconds``, ``notices``.
    """
    start = time.perf_counter()
    check_choice("convention", convention, CONVENTIONS)
    check_choice("filter", filter, INTEGRATION_FILTERS)
    check_choice("bits", bits, BITS)
    check_number("--strength", strength, above=0, error=InputError)
    source, target = check_png_job(normal, out, force, "bake height", (".png", ".exr"))
    encoded, _, notices = read_normal_map(source)
    normals = decode_normals(encoded, convention, notices)
    dhdx, dhdy, clamped = normal_slopes(normals, strength)
    del normals, encoded
    if clamped:
        notices.append(f"{clamped} texel(s) have normals at or below the surface plane "
                       f"(z < {MIN_NZ}); their slopes are clamped")
    height = integrate_slopes(dhdx, dhdy, wrap, filter)
    low, high = float(height.min()), float(height.max())
    span = high - low
    if span > 0:
        height -= np.float32(low)
        height /= np.float32(span)
    else:
        height[:] = 0.5
        notices.append("the normal map is flat: the height is constant (written as 0.5)")
    for message in notices:
        if notice is not None:
            notice(message)
    comment = (f"height map integrated from a {convention} normal map; "
               f"height = value * {span:.6g} + {low:.6g}")
    if target.suffix.lower() == ".exr":  # float32, unquantised
        from bumptool.preprocess import imageio

        imageio.write_exr(target, height, comment)
        bits = 32
    else:
        write_unit_png(target, height, bits, comment)
    rows, cols = height.shape
    return {
        "width": cols,
        "height": rows,
        "bits": bits,
        "strength": strength,
        "convention": convention,
        "wrap": wrap,
        "filter": filter,
        "range": span,
        "minimum": low,
        "clamped_texels": clamped,
        "output": str(target),
        "bytes": target.stat().st_size,
        "seconds": time.perf_counter() - start,
        "notices": notices,
    }


# --------------------------------------------------------------------------------------------
# convention guess


def curl_rms(dhdx: np.ndarray, dhdy: np.ndarray) -> float:
    """RMS of the curl dq/dx - dp/dy (central differences, y up) over the interior texels
    (the one-texel border is left out: the map may not tile). Needs at least 3 x 3 texels."""
    p = np.asarray(dhdx, dtype=np.float32)
    q = np.asarray(dhdy, dtype=np.float32)
    dqdx = (q[1:-1, 2:] - q[1:-1, :-2]) * np.float32(0.5)
    dpdy = (p[:-2, 1:-1] - p[2:, 1:-1]) * np.float32(0.5)  # y up: the row above minus the row below
    curl = dqdx - dpdy
    return float(np.sqrt(np.mean(np.square(curl, dtype=np.float64))))


def guess_convention(encoded: np.ndarray, bits: int = 8) -> dict:
    """Guess whether encoded normals (H, W, 3 in [0, 1]) follow the OpenGL or the DirectX
    green convention, from which reading is integrable (see the module docstring).

    Returns ``guess`` ("opengl", "directx" or "undecided"), ``confidence`` (1 - the smaller
    curl / the larger, 0..1), ``curl_opengl`` and ``curl_directx`` (RMS curl of the slopes
    read each way, per texel), ``noise`` (the curl that ``bits``-bit rounding alone gives) and
    ``reason`` (one sentence). Undecided when the confidence is below :data:`MIN_CONFIDENCE` or
    both curls are within :data:`NOISE_FACTOR` times the noise.
    """
    encoded = np.asarray(encoded, dtype=np.float32)
    if encoded.ndim != 3 or encoded.shape[0] < 3 or encoded.shape[1] < 3:
        raise ValueError(f"need an (H, W, 3) map of at least 3 x 3 texels, not {encoded.shape}")
    normals = decode_normals(encoded, "opengl")
    dhdx, dhdy, _ = normal_slopes(normals)
    opengl = curl_rms(dhdx, dhdy)
    directx = curl_rms(dhdx, -dhdy)
    # Rounding to 2^bits - 1 codes: a uniform error of std (2 / top) / sqrt(12) per component;
    # the curl's two central differences of independent errors have about the same std.
    noise = 2.0 / (2**min(bits, 16) - 1) / math.sqrt(12.0)
    larger, smaller = max(opengl, directx), min(opengl, directx)
    confidence = 1.0 - smaller / larger if larger > 0 else 0.0
    if larger < NOISE_FACTOR * noise:
        guess = "undecided"
        reason = ("the map is too flat (or has no mixed slopes d2h/dxdy) for the curl to tell "
                  "the conventions apart")
    elif confidence < MIN_CONFIDENCE:
        guess = "undecided"
        reason = "both readings are about equally (non-)integrable"
    else:
        guess = "opengl" if opengl < directx else "directx"
        reason = (f"the {'OpenGL' if guess == 'opengl' else 'DirectX'} reading is "
                  f"{larger / max(smaller, 1e-30):.3g}x closer to curl-free")
    return {
        "guess": guess,
        "confidence": confidence,
        "curl_opengl": opengl,
        "curl_directx": directx,
        "noise": noise,
        "reason": reason,
    }


def inspect_normal_file(path: str | Path) -> dict:
    """Read the normal map at ``path`` and guess its convention (:func:`guess_convention`).
    Returns that report plus ``file``, ``width``, ``height``, ``bits`` and ``notices``."""
    encoded, bits, notices = read_normal_map(path)
    rows, cols = encoded.shape[:2]
    if rows < 3 or cols < 3:
        raise InputError(f"is {cols}x{rows}; at least 3x3 texels are needed to judge the convention", path)
    report = {"file": str(path), "width": cols, "height": rows, "bits": bits}
    report.update(guess_convention(encoded, bits))
    report["notices"] = notices
    return report
