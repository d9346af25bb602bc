"""Benchmark batch baking: 20 x 2048^2 16-bit height PNGs to 8-bit normal PNGs, one command.

Generates the maps in a temporary folder (tileable fractal noise, a different seed each), then
times, in the same run: the shell loop (one `bumptool bake normal` process per map, as before
batches existed) and `bumptool bake normal FOLDER -o OUTDIR --jobs N` for each N asked for.
Checks that every batch wrote the same bytes as the loop. Prints the load average next to each
figure (the development machine is shared, so figures are noisy).

    .venv/bin/python benchmarks/bench_batch.py [--count 20] [--size 2048] [--jobs 1,2] [--repeat 1]

Goal (issue 7 section 5): <= 3 s for the batch on the 2-core development machine. The machine is
shared, so wall times follow the load; the CPU seconds (user + system of the command and its
workers) divided by the cores are the wall time an idle machine could reach at best.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_normalmap import bumptool_command, fractal_height  # noqa: E402


def load() -> str:
    return " ".join(f"{value:.2f}" for value in os.getloadavg())


def digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*.png"))}


def differing(folder: Path, expected: dict[str, str], reference: Path) -> str:
    """Which outputs differ from the reference bytes, and whether their pixels do."""
    from PIL import Image

    names = [name for name, digest in digests(folder).items() if expected.get(name) != digest]
    names += [name for name in expected if not (folder / name).exists()]
    same = all((folder / n).exists() and np.array_equal(np.asarray(Image.open(folder / n)),
                                                         np.asarray(Image.open(reference / n)))
               for n in names)
    return f"{', '.join(names)} ({'pixels identical' if same else 'PIXELS DIFFER'})"


def run(command: list[str]) -> tuple[float, float]:
    """Wall seconds and CPU seconds (user + system, the process and its workers) of a command."""
    before = os.times()
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = os.times()
    return wall, (after.children_user - before.children_user) + (after.children_system - before.children_system)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--size", type=int, default=2048)
    parser.add_argument("--jobs", default="1,2", help="comma-separated --jobs values to time")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each batch (median)")
    parser.add_argument("--strength", type=float, default=8.0)
    args = parser.parse_args()

    from bumptool.preprocess import imageio, pngwrite

    bumptool = bumptool_command()
    with tempfile.TemporaryDirectory(prefix="bench_batch_") as tmp:
        root = Path(tmp)
        maps = root / "maps"
        maps.mkdir()
        for seed in range(args.count):
            h = fractal_height(args.size, seed)
            pngwrite.write_png(maps / f"rock{seed:02d}_height.png", (h * 65535 + 0.5).astype(np.uint16))
        print(f"{args.count} x {args.size}^2 16-bit height PNGs, {os.cpu_count()} cores, "
              f"strength {args.strength}")

        loop = root / "loop"
        loop.mkdir()
        before = load()
        seconds = cpu = 0.0
        for path in sorted(maps.iterdir()):
            wall, used = run([*bumptool, "bake", "normal", str(path), "-o",
                              str(loop / f"{path.stem}_normal.png"), "--strength", str(args.strength)])
            seconds, cpu = seconds + wall, cpu + used
        print(f"shell loop ({args.count} processes): {seconds:.2f} s, CPU {cpu:.2f} s  "
              f"(load {before} -> {load()})")
        expected = digests(loop)

        for jobs in [int(j) for j in args.jobs.split(",")]:
            times = []
            for attempt in range(args.repeat):
                out = root / f"batch_j{jobs}_{attempt}"
                before = load()
                wall, cpu = run([*bumptool, "bake", "normal", str(maps), "-o", str(out),
                                 "--strength", str(args.strength), "--jobs", str(jobs)])
                times.append(wall)
                same = digests(out) == expected
                print(f"batch --jobs {jobs}: {wall:.2f} s, CPU {cpu:.2f} s (CPU / cores: "
                      f"{cpu / (os.cpu_count() or 1):.2f} s, the floor on idle cores)  "
                      f"(load {before} -> {load()}); "
                      f"outputs {'identical to the loop' if same else 'DIFFER from the loop: ' + differing(out, expected, loop)}")
            if args.repeat > 1:
                print(f"batch --jobs {jobs}: median {statistics.median(times):.2f} s")

        wall, cpu = run([*bumptool, "--version"])
        print(f"start-up (bumptool --version): {wall:.2f} s, CPU {cpu:.2f} s  (load {load()})")

        # where one map's time goes, in this process (single-threaded, as in a 2-job batch)
        from bumptool.preprocess import normalmap

        path = sorted(maps.iterdir())[0]
        start = time.perf_counter()
        field, _ = imageio.read_height(path)
        read = time.perf_counter() - start
        start = time.perf_counter()
        normalmap.write_normal_png(field, root / "one.png", strength=args.strength, threads=1)
        bake = time.perf_counter() - start
        print(f"one map, one thread: read {read * 1000:.0f} ms, normals + PNG encode "
              f"{bake * 1000:.0f} ms  (load {load()})")


if __name__ == "__main__":
    main()
