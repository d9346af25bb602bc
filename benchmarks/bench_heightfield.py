"""Benchmark bake height, bake ao (ao, cavity, curvature) and inspect normal on 2048x2048 inputs.

Each step runs the library's file-to-file function in this process (read, compute, PNG write),
on a tileable fractal height map (the one bench_normalmap.py uses) and its 16-bit normal map
baked with bake normal; the bake height round trip's accuracy is printed beside its time.

    .venv/bin/python benchmarks/bench_heightfield.py [--size 2048] [--repeat 3] [--strength 8]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_normalmap import fractal_height


def best_of(repeat: int, work) -> tuple[float, float, object]:
    """(best, median) wall seconds of ``repeat`` calls of ``work()``, and its last result."""
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = work()
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=2048)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--strength", type=float, default=8.0)
    args = parser.parse_args()

    from PIL import Image

    from bumptool.preprocess import heightfield, normalmap, occlusion, pngwrite

    folder = Path(tempfile.mkdtemp(prefix="bench_heightfield_"))
    try:
        h = fractal_height(args.size)
        height_png = pngwrite.write_png(folder / "height.png", np.round(h * 65535).astype(np.uint16))
        normal_png = folder / "normal.png"
        normalmap.bake_normal_file(height_png, normal_png, strength=args.strength, bits=16)
        print(f"input: {args.size}x{args.size} fractal height (seed 0), its 16-bit normal map at "
              f"strength {args.strength:g}; {os.cpu_count()} cores, load average "
              f"{os.getloadavg()[0]:.2f} at start")

        truth = h.astype(np.float64) - h.mean()
        for wrap, filter in ((True, "spectral"), (True, "central"), (False, "spectral")):
            best, median, report = best_of(args.repeat, lambda wrap=wrap, filter=filter: heightfield.bake_height_file(
                normal_png, folder / "h.png", strength=args.strength, wrap=wrap, filter=filter, force=True))
            values = np.asarray(Image.open(folder / "h.png"), dtype=np.float64) / 65535
            back = values * report["range"] + report["minimum"]
            back -= back.mean()
            correlation = np.corrcoef(back.ravel(), truth.ravel())[0, 1]
            print(f"bake height ({'wrap' if wrap else 'clamp'}, {filter}): best {best:.2f} s, median "
                  f"{median:.2f} s; round trip correlation {correlation:.6f}, max error "
                  f"{np.abs(back - truth).max():.2e}, RMS {np.sqrt(np.mean((back - truth) ** 2)):.2e} "
                  "(heights in [0, 1])")

        best, median, report = best_of(args.repeat, lambda: heightfield.inspect_normal_file(normal_png))
        print(f"inspect normal: best {best:.2f} s, median {median:.2f} s -> {report['guess']} "
              f"(confidence {report['confidence']:.3f})")

        for kind, radius in (("ao", 8.0), ("ao", 16.0), ("cavity", 8.0), ("curvature", 8.0)):
            best, median, report = best_of(args.repeat, lambda kind=kind, radius=radius: occlusion.bake_relief_file(
                height_png, folder / "r.png", kind=kind, radius=radius, depth=args.strength, force=True))
            print(f"bake ao --kind {kind} --radius {radius:g}: best {best:.2f} s, median {median:.2f} s "
                  f"(values {report['min']:.3f}..{report['max']:.3f}, mean {report['mean']:.3f})")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
