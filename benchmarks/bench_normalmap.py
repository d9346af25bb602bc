"""Benchmark `bumptool bake normal`: a 4096x4096 16-bit height PNG to an 8-bit normal PNG, end to end.

Times the real CLI in a subprocess (interpreter start, read, normals, PNG encode, atomic write)
and, for comparison, the plain numpy + Pillow script a user would write first (np.roll central
differences, Pillow's default PNG settings: zlib level 6 with adaptive filtering). Both compute
the same wrapped central-difference normals; the script checks that their pixels agree.

    .venv/bin/python benchmarks/bench_normalmap.py [--size 4096] [--repeat 3] [--strength 8]

Target: <= 1.5 s for bumptool on the 2-core development machine (the naive script: ~7-10 s).
The PNG deflate back end is ISA-L through python-isal (zlib level 1 + Z_RLE when isal is
missing; the library-steps line times both).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

NAIVE = r"""
import sys
import numpy as np
from PIL import Image

strength = float(sys.argv[3])
h = np.asarray(Image.open(sys.argv[1]), dtype=np.float32) / 65535.0
dx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) / 2
dy = (np.roll(h, 1, axis=0) - np.roll(h, -1, axis=0)) / 2  # y up the image
n = np.dstack([-strength * dx, -strength * dy, np.ones_like(h)])
n /= np.linalg.norm(n, axis=2, keepdims=True)
Image.fromarray(np.round((n * 0.5 + 0.5) * 255).astype(np.uint8)).save(sys.argv[2])
"""


def fractal_height(size: int, seed: int = 0) -> np.ndarray:
    """Deterministic tileable 1/f^1.6 noise in [0, 1], a stand-in for a real terrain/rock map."""
    rng = np.random.default_rng(seed)
    f = np.fft.fftfreq(size).astype(np.float32)
    k = np.sqrt(f[:, None] ** 2 + f[None, :] ** 2)
    k[0, 0] = 1.0
    spectrum = (rng.standard_normal((size, size), np.float32)
                + 1j * rng.standard_normal((size, size), np.float32)) / k**1.6
    spectrum[0, 0] = 0.0
    h = np.fft.ifft2(spectrum).real
    h -= h.min()
    h /= h.max()
    return h.astype(np.float32)


def white_height(size: int, seed: int = 0) -> np.ndarray:
    """Deterministic uniform white noise: the worst case for PNG compression."""
    return np.random.default_rng(seed).random((size, size), dtype=np.float32)


def bumptool_command() -> list[str]:
    script = Path(sys.executable).with_name("bumptool")
    return [str(script)] if script.exists() else [sys.executable, "-m", "bumptool"]


CPU_SECONDS: list[float] = []


def timed(command: list[str]) -> float:
    """Wall seconds of one run; its CPU seconds (user + system) go to CPU_SECONDS."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{command[0]} failed")
    CPU_SECONDS.append(usage.ru_utime + usage.ru_stime)
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=4096)
    parser.add_argument("--repeat", type=int, default=3, help="bumptool runs (the naive one runs once)")
    parser.add_argument("--strength", type=float, default=8.0)
    parser.add_argument("--noise", choices=["fractal", "white"], default="fractal")
    parser.add_argument("--skip-naive", action="store_true")
    args = parser.parse_args()

    from PIL import Image

    from bumptool.preprocess import imageio, normalmap, pngwrite

    folder = Path(tempfile.mkdtemp(prefix="bench_normalmap_"))
    try:
        height_png = folder / "height16.png"
        h = fractal_height(args.size) if args.noise == "fractal" else white_height(args.size)
        # Saved with Pillow's defaults, like a height map exported by an image editor.
        Image.fromarray(np.round(h * 65535).astype(np.uint16)).save(height_png)
        print(f"input: {args.size}x{args.size} 16-bit grayscale PNG, {height_png.stat().st_size / 2**20:.1f} MiB "
              f"({args.noise} noise, seed 0); strength {args.strength:g}")
        print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start "
              "(other work on the machine inflates the wall times)")

        # In-process breakdown (one run each).
        start = time.perf_counter()
        field, _ = imageio.read_height(height_png)
        read_s = time.perf_counter() - start
        start = time.perf_counter()
        normals = normalmap.height_to_normal(field, args.strength)
        normals_s = time.perf_counter() - start
        start = time.perf_counter()
        rgb = normalmap.encode_normal(normals)
        encode_s = time.perf_counter() - start
        start = time.perf_counter()
        pngwrite.write_png(folder / "lib.png", rgb)
        write_s = time.perf_counter() - start
        start = time.perf_counter()
        pngwrite.write_png(folder / "lib_zlib.png", rgb, compressor="zlib")
        write_zlib_s = time.perf_counter() - start
        tilt = np.degrees(np.arccos(normals[..., 2]))
        print(f"normals: mean tilt {tilt.mean():.1f} deg, 95th percentile {np.percentile(tilt, 95):.1f} deg")
        print(f"library steps: read_height {read_s:.3f} s, height_to_normal {normals_s:.3f} s, "
              f"encode_normal {encode_s:.3f} s, write_png {write_s:.3f} s with "
              f"{pngwrite.deflate_backend()} ({(folder / 'lib.png').stat().st_size / 2**20:.1f} MiB, "
              f"{rgb.nbytes / 2**20:.0f} MiB raw), {write_zlib_s:.3f} s with the zlib fallback "
              f"({(folder / 'lib_zlib.png').stat().st_size / 2**20:.1f} MiB)")
        del normals

        out = folder / "normal.png"
        command = bumptool_command() + ["bake", "normal", str(height_png), "-o", str(out),
                                        "--strength", repr(args.strength), "--force"]
        runs = [timed(command) for _ in range(args.repeat)]
        cpu = CPU_SECONDS[-len(runs):]
        with Image.open(out) as image:
            ours = np.asarray(image)
        print(f"bumptool bake normal (CLI, end to end): best {min(runs):.2f} s, median "
              f"{statistics.median(runs):.2f} s over {len(runs)} runs "
              f"[{', '.join(f'{r:.2f}' for r in runs)}]; CPU {min(cpu):.2f} s; "
              f"output {out.stat().st_size / 2**20:.1f} MiB")
        assert np.array_equal(ours, rgb), "CLI output differs from the library functions"

        if not args.skip_naive:
            naive_out = folder / "naive.png"
            naive = timed([sys.executable, "-c", NAIVE, str(height_png), str(naive_out), repr(args.strength)])
            with Image.open(naive_out) as image:
                theirs = np.asarray(image)
            diff = np.abs(theirs.astype(np.int16) - ours.astype(np.int16))
            print(f"naive numpy + Pillow (default PNG settings): {naive:.2f} s "
                  f"(CPU {CPU_SECONDS[-1]:.2f} s); output "
                  f"{naive_out.stat().st_size / 2**20:.1f} MiB; pixels differ by <= {diff.max()} "
                  f"(float64 vs float32 rounding), {100 * (diff > 0).mean():.3f} % of samples")
            print(f"speed-up: {naive / min(runs):.1f}x; load average {os.getloadavg()[0]:.2f} at the end")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
