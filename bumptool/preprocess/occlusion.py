"""Ambient occlusion, cavity and curvature maps from a height map (horizon-based, vectorised).

Units follow ``bake normal``: h in [0, 1] per texel, x right, y UP the image, and ``depth`` says
how many texels tall a height of 1 is (the ``--strength`` of ``bake normal`` for the same relief).
Edges wrap (the map tiles) unless ``wrap=False``, which clamps samples to the edge texel.

* **AO** (:func:`ambient_occlusion`): the cosine-weighted fraction of the hemisphere around the
  surface normal that the height field leaves open within ``radius`` texels. The hemisphere is
  cut into ``directions / 2`` vertical slices; along each of its two directions the horizon is
  the highest elevation atan((h(x + s d) - h(x)) / s) over samples out to the radius (one per
  column or row crossed, linearly interpolated along the other axis), clamped to the tangent
  plane; the visible arc of each slice is integrated in closed form against cos(angle to the
  normal) as in ground-truth AO (Jimenez et al. 2016,
  "Practical realtime strategies for accurate indirect occlusion"). A flat or sloped plane gives
  exactly 1; the bottom of a pit whose walls rise to elevation t all round gives cos^2 t.
* **curvature** (:func:`curvature`): the divergence of the unit normals' xy (twice the mean
  curvature, positive on convex bumps, 1/texel; the Laplacian of the height where slopes are
  small), after a Gaussian pre-filter of sigma ``radius / 2``; mapped to [0, 1] as
  0.5 + 0.5 tanh(radius * kappa / 2), so flat is 0.5 and a sphere of radius ``radius`` gives
  0.5 + 0.5 tanh(1).
* **cavity** (:func:`cavity`): the height minus its Gaussian-weighted surroundings (sigma
  ``radius / 2``; a difference of Gaussians, i.e. a band-limited Laplacian) in texels, negative
  in pits and creases; mapped as 0.5 + 0.5 tanh(cavity / radius).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bumptool.errors import InputError, check_choice, check_number
from bumptool.fileio import check_png_job
from bumptool.preprocess.choices import BITS, RELIEF_KINDS
from bumptool.preprocess.normalmap import (
    _check_height,
    _parallel_bands,
    _prepare_height,
    height_gradient,
)

#: The most samples per direction by default (the first ones are 1 texel apart up to this radius).
MAX_STEPS = 16


def _check_radius(radius: float) -> float:
    check_number("radius", radius, above=0, what="number of texels")
    return float(radius)


def _check_depth(depth: float) -> float:
    check_number("depth", depth, at_least=0)
    return float(depth)


def _slice_visibility(h1: np.ndarray, h2: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """GTAO's closed-form cosine-weighted visible arc of one slice: horizons h1 <= gamma <= h2
    (angles from the map's z axis, towards -d and +d), gamma the projected normal's angle."""
    cos_g = np.cos(gamma)
    sin_g = np.sin(gamma)
    arc = np.cos(2.0 * h1 - gamma)
    arc += np.cos(2.0 * h2 - gamma)
    np.negative(arc, out=arc)
    arc += 2.0 * cos_g
    arc += 2.0 * (h1 + h2) * sin_g
    arc *= np.float32(0.25)
    return arc


def _sample_plan(radius: float, directions: int, steps: int) -> list[tuple[float, float, list]]:
    """Per slice (cos phi, sin phi, samples): samples = [(side, distance, ir, ic, fr, fc)], the
    integer part and fraction of the (row, column) offset of each bilinear sample.

    Samples sit on whole columns (or rows, for steep directions): k, 2k, ... texels along the
    major axis out to the radius, k the smallest stride giving at most ``steps`` samples, so
    every sample interpolates between two texels only. A radius under one major-axis texel
    gets one sample at the radius.
    """
    plan = []
    slices = directions // 2
    for k in range(slices):
        phi = math.pi * k / slices
        c, s = math.cos(phi), math.sin(phi)
        c, s = (0.0 if abs(c) < 1e-12 else c), (0.0 if abs(s) < 1e-12 else s)
        major = max(abs(c), abs(s))
        reach = math.floor(radius * major + 1e-9)  # whole major-axis texels within the radius
        stride = max(1, math.ceil(reach / steps))
        distances = [m / major for m in range(stride, reach + 1, stride)] or [radius]
        samples = []
        for side in (1, -1):
            for distance in distances:
                dr, dc = -side * distance * s, side * distance * c  # y up: +y is row - 1
                dr, dc = (round(dr) if abs(dr - round(dr)) < 1e-9 else dr,
                          round(dc) if abs(dc - round(dc)) < 1e-9 else dc)
                ir, ic = math.floor(dr), math.floor(dc)
                samples.append((side, float(distance), ir, ic, dr - ir, dc - ic))
        plan.append((c, s, samples))
    return plan


def _bilinear(padded: np.ndarray, pad: int, r0: int, r1: int, cols: int,
              ir: int, ic: int, fr: float, fc: float) -> np.ndarray:
    """padded[r + ir + fr, c + ic + fc] for rows r0..r1-1, every column (bilinear weights)."""
    def window(dr: int, dc: int) -> np.ndarray:
        top, left = pad + r0 + ir + dr, pad + ic + dc
        return padded[top : top + (r1 - r0), left : left + cols]

    row = window(0, 0) * np.float32(1.0 - fc)
    if fc:
        row += window(0, 1) * np.float32(fc)
    if not fr:
        return row
    row *= np.float32(1.0 - fr)
    below = window(1, 0) * np.float32((1.0 - fc) * fr)
    if fc:
        below += window(1, 1) * np.float32(fc * fr)
    row += below
    return row


def ambient_occlusion(
    height: np.ndarray,
    radius: float,
    depth: float = 1.0,
    wrap: bool = True,
    directions: int = 16,
    *,
    steps: int | None = None,
    threads: int | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> np.ndarray:
    """Ambient occlusion (H, W) float32 in [0, 1] (1 = open) of an (H, W) height field.

    ``radius``: how far horizons are searched, in texels (> 0). ``depth``: texels per height
    unit. ``directions``: horizon directions (even, >= 4; slices = half). ``steps``: the most
    samples per direction (default :data:`MAX_STEPS`): one per column (or row) crossed out to
    the radius, or every k-th. ``progress(done, total, message)`` is called (from worker
    threads) as rows are finished. See the module docstring for the integral.
    """
    radius = _check_radius(radius)
    depth = _check_depth(depth)
    if directions < 4 or directions % 2:
        raise ValueError(f"directions must be an even number >= 4, not {directions}")
    steps = MAX_STEPS if steps is None else steps
    if steps < 1:
        raise ValueError(f"steps must be >= 1, not {steps}")
    field = _check_height(height) * np.float32(depth)
    rows, cols = field.shape
    pad = math.ceil(radius) + 1
    padded = np.pad(field, pad, mode="wrap" if wrap else "edge")
    gx, gy = height_gradient(field, "central", wrap, threads=threads)
    plan = _sample_plan(radius, directions, steps)
    out = np.empty_like(field)
    half_pi = np.float32(math.pi / 2)
    finished = [0]
    lock = threading.Lock()

    def work(r0: int, r1: int) -> None:
        base = field[r0:r1]
        inv = np.float32(1.0) / np.sqrt(gx[r0:r1] ** 2 + gy[r0:r1] ** 2 + np.float32(1.0))
        nx, ny = -gx[r0:r1] * inv, -gy[r0:r1] * inv
        total = np.zeros_like(base)
        for c, s, samples in plan:
            along = nx * np.float32(c) + ny * np.float32(s)  # the normal projected on the slice
            length = np.sqrt(along * along + inv * inv)
            gamma = np.arctan2(along, inv)
            best = {1: np.full_like(base, -np.inf), -1: np.full_like(base, -np.inf)}
            for side, distance, ir, ic, fr, fc in samples:
                rise = _bilinear(padded, pad, r0, r1, cols, ir, ic, fr, fc)
                rise -= base
                rise *= np.float32(1.0 / distance)
                np.maximum(best[side], rise, out=best[side])
            h2 = np.minimum(half_pi - np.arctan(best[1]), gamma + half_pi)
            h1 = np.maximum(np.arctan(best[-1]) - half_pi, gamma - half_pi)
            total += length * _slice_visibility(h1, h2, gamma)
        total *= np.float32(1.0 / len(plan))
        np.clip(total, 0.0, 1.0, out=out[r0:r1])
        if progress is not None:
            with lock:
                finished[0] += r1 - r0
                progress(finished[0], rows, "ambient occlusion")

    _parallel_bands(rows, cols, work, threads)
    return out


def curvature(height: np.ndarray, radius: float, depth: float = 1.0, wrap: bool = True) -> np.ndarray:
    """Twice the mean curvature (H, W) float32, 1/texel, positive on convex bumps: the
    divergence of the unit normals' xy after a Gaussian pre-filter of sigma ``radius / 2``."""
    radius = _check_radius(radius)
    field = _prepare_height(height, False, radius / 2.0, wrap) * np.float32(_check_depth(depth))
    gx, gy = height_gradient(field, "central", wrap)
    inv = np.float32(1.0) / np.sqrt(gx * gx + gy * gy + np.float32(1.0))
    dnx_dx, _ = height_gradient(-gx * inv, "central", wrap)
    _, dny_dy = height_gradient(-gy * inv, "central", wrap)
    return dnx_dx + dny_dy


def cavity(height: np.ndarray, radius: float, depth: float = 1.0, wrap: bool = True) -> np.ndarray:
    """How far (H, W) float32, in texels, each texel lies above (> 0) or below (< 0) its
    Gaussian-weighted surroundings (sigma ``radius / 2``)."""
    radius = _check_radius(radius)
    field = _check_height(height)
    local = _prepare_height(field, False, radius / 2.0, wrap)
    return (field - local) * np.float32(_check_depth(depth))


def relief_map(height: np.ndarray, kind: str, radius: float, depth: float = 1.0, wrap: bool = True,
               directions: int = 16, *, threads: int | None = None,
               progress: Callable[[int, int, str], None] | None = None) -> np.ndarray:
    """The ``kind`` ("ao", "cavity" or "curvature") map of ``height`` as (H, W) float32 in
    [0, 1]: AO as is; cavity and curvature mapped with tanh around 0.5 (= flat). ``progress``:
    see :func:`ambient_occlusion` (the other kinds take well under a second)."""
    check_choice("kind", kind, RELIEF_KINDS)
    if kind == "ao":
        return ambient_occlusion(height, radius, depth, wrap, directions, threads=threads,
                                 progress=progress)
    if kind == "cavity":
        signed = cavity(height, radius, depth, wrap) * np.float32(1.0 / radius)
    else:  # curvature
        signed = curvature(height, radius, depth, wrap) * np.float32(radius / 2.0)
    np.tanh(signed, out=signed)
    signed *= np.float32(0.5)
    signed += np.float32(0.5)
    return signed


def bake_relief_file(
    height: str | Path,
    out: str | Path,
    *,
    kind: str = "ao",
    radius: float,
    depth: float = 1.0,
    wrap: bool = True,
    directions: int = 16,
    invert: bool = False,
    bits: int = 8,
    force: bool = False,
    notice: Callable[[str], None] | None = None,
    channel: str = "luminance",
    progress: Callable[[int, int, str], None] | None = None,
) -> dict:
    """Read the height map ``height`` (from ``channel``, see
    :func:`bumptool.preprocess.imageio.read_height`), bake its ``kind`` map (:func:`relief_map`) and write it
    to the grayscale PNG ``out``. Validates everything before reading (see
    :func:`bumptool.fileio.check_png_job`); height-map notices go to ``notice``, progress
    to ``progress`` (see :func:`ambient_occlusion`). Returns a
    report: ``kind``, ``width``, ``height``, ``bits``, ``radius``, ``depth``, ``wrap``,
    ``directions``, ``invert``, ``channel``, ``min``, ``mean``, ``max`` (of the written values, 0..1),
    ``output``, ``bytes``, ``seconds``, ``notices``.
    """
    from bumptool.preprocess import imageio
    from bumptool.preprocess.heightfield import write_unit_png

    start = time.perf_counter()
    check_choice("kind", kind, RELIEF_KINDS)
    check_choice("bits", bits, BITS)
    check_number("--radius", radius, above=0, what="number of texels", error=InputError)
    check_number("--depth", depth, at_least=0, error=InputError)
    if directions < 4 or directions % 2:
        raise InputError(f"--directions must be an even number >= 4, not {directions}")
    source, target = check_png_job(height, out, force, "bake ao")
    field, notices = imageio.read_height(source, channel)
    for message in notices:
        if notice is not None:
            notice(message)
    if invert:
        field = np.float32(1.0) - field
    values = relief_map(field, kind, radius, depth, wrap, directions, progress=progress)
    write_unit_png(target, values, bits, f"{kind} map, radius {radius:g} texels, depth {depth:g}")
    rows, cols = values.shape
    return {
        "kind": kind,
        "width": cols,
        "height": rows,
        "bits": bits,
        "radius": radius,
        "depth": depth,
        "wrap": wrap,
        "directions": directions,
        "invert": invert,
        "channel": channel,
        "min": float(values.min()),
        "mean": float(values.mean(dtype=np.float64)),
        "max": float(values.max()),
        "output": str(target),
        "bytes": target.stat().st_size,
        "seconds": time.perf_counter() - start,
        "notices": notices,
    }
