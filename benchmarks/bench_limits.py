"""Benchmark what the hostile-input limits cost and what they save.

* the PNG checks of every image read: the chunk/CRC walk, and the inflate pass (keeping no
  pixels) that refuses a zlib stream ending early, run only when the decoded last row is all
  zero or the PNG is interlaced;
* ``gaussian_blur`` with a wide kernel (FFT path) against scipy's direct convolution, and with
  sigma 1e9 (which was a MemoryError);
* ``unwrap`` of a mesh with many zero-area faces (left out of xatlas; 333k took 4 min 13 s
  before).

    .venv/bin/python benchmarks/bench_limits.py [--size 4096] [--faces 333000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def best(function, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times) if len(times) < 3 else statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4096)
    parser.add_argument("--faces", type=int, default=333_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from scipy import ndimage

    from bumptool.preprocess import imageio, normalmap, pngwrite, unwrap

    rng = np.random.default_rng(0)
    n = args.size
    y, x = np.mgrid[0:n, 0:n] / n
    height = (0.5 + 0.25 * np.sin(x * 40) * np.cos(y * 30) + 0.05 * rng.random((n, n))).astype(np.float32)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "h.png"
        pngwrite.write_png(path, (height * 65535).astype(np.uint16))
        walk = best(lambda: imageio.check_png_structure(path), args.repeat)
        stream = best(lambda: imageio.check_png_structure(path, stream=True), args.repeat)
        read = best(lambda: imageio.read_height(path), args.repeat)
        print(f"{n}x{n} 16-bit PNG ({path.stat().st_size / 2**20:.1f} MiB): read_height {read * 1000:.0f} ms, "
              f"of which the chunk/CRC walk {walk * 1000:.0f} ms; the full stream check (run only for "
              f"interlaced PNGs or a last row of zeros) would add {stream * 1000:.0f} ms")

    small = height[:512, :512]
    sigma = 40.0
    fft = best(lambda: normalmap.gaussian_blur(small, sigma, True), args.repeat)
    direct = best(lambda: ndimage.gaussian_filter(small, sigma, mode="grid-wrap", truncate=4.0), args.repeat)
    huge = best(lambda: normalmap.gaussian_blur(small, 1e9, False), args.repeat)
    print(f"512x512 blur sigma {sigma:g}: FFT path {fft * 1000:.0f} ms, scipy direct {direct * 1000:.0f} ms; "
          f"sigma 1e9 (clamped edges) {huge * 1000:.0f} ms")

    count = args.faces
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 2, 2]], np.float32)
    faces = np.r_[np.full((count, 3), 3), [[0, 1, 2]]]
    info: dict = {}
    start = time.perf_counter()
    unwrap.unwrap(positions, faces, info=info)
    print(f"unwrap of {count} zero-area faces + 1 triangle: {time.perf_counter() - start:.2f} s "
          f"({info['degenerate_faces']} left out of xatlas)")


if __name__ == "__main__":
    main()
