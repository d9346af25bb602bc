"""Benchmark the default assets: teapot tessellation and procedural texture-set generation.

    .venv/bin/python benchmarks/bench_assets.py [--size 1024] [--repeat 3]

Prints the median time of ``teapot(16)`` and ``teapot(64)``, of ``primitives.uv_sphere()``, and of
generating every texture set at ``--size`` into a temporary folder (arrays, normal maps and PNG
files: what ``make setup`` does on a fresh machine). Target: all sets in a few seconds.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=1024)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from bumptool.preprocess import primitives, teapot, textures

    teapot.teapot(4)  # warm the data cache and the scipy imports
    for resolution in (16, 64):
        mesh = teapot.teapot(resolution)
        seconds = _median(lambda resolution=resolution: teapot.teapot(resolution), args.repeat)
        print(f"teapot({resolution}): {mesh.face_count} faces, {mesh.vertex_count} vertices, {seconds * 1000:.0f} ms")
    seconds = _median(primitives.uv_sphere, args.repeat)
    print(f"uv_sphere(): {seconds * 1000:.1f} ms")

    for name in textures.TEXTURE_SETS:
        seconds = _median(lambda name=name: textures.generate(name, args.size), args.repeat)
        print(f"texture {name} {args.size}^2 arrays: {seconds:.2f} s")
    with tempfile.TemporaryDirectory() as tmp:

        def all_sets() -> None:
            textures.generate_all(args.size, root=Path(tmp), force=True)

        seconds = _median(all_sets, args.repeat)
    print(f"all {len(textures.TEXTURE_SETS)} texture sets {args.size}^2 with normal maps and PNGs: {seconds:.2f} s")


if __name__ == "__main__":
    main()
