"""Benchmark: MikkTSpace tangents for a 1.3 M-face mesh, against the plain np.add.at version.

Prints wall-clock seconds (best of a few runs), for a 1.3 M-face torus with its faces in grid
order and the same mesh with its faces shuffled (worst-case memory access), for
- ``generate_tangents`` (bumptool): MikkTSpace corner frames + vertex split + re-indexed mesh,
- ``corner_tangents`` (bumptool): the per-corner frames alone,
- the per-vertex accumulation a user would write first (per-face tangents summed with
  ``np.add.at``, Gram-Schmidt, handedness) -- not MikkTSpace, and no vertex split.
Target (issue 2 section 3): generate_tangents <= 1.0 s for 1.3 M faces on the 2-core dev machine.

Run: .venv/bin/python benchmarks/bench_tangents.py [--faces N] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from bumptool.preprocess.mesh import MeshData
from bumptool.preprocess.tangents import corner_tangents, generate_tangents


def torus(n_major: int, n_minor: int, r_major: float = 1.0, r_minor: float = 0.35) -> MeshData:
    """A UV-mapped torus with seams (duplicated vertices along u = 0/1 and v = 0/1), faces in
    grid order, and a mirrored half (u -> -u for y < 0) so both handednesses occur."""
    u = np.linspace(0.0, 1.0, n_major + 1)
    v = np.linspace(0.0, 1.0, n_minor + 1)
    U, V = np.meshgrid(u, v, indexing="ij")
    a, b = 2 * np.pi * U, 2 * np.pi * V
    ring = r_major + r_minor * np.cos(b)
    P = np.stack([ring * np.cos(a), ring * np.sin(a), r_minor * np.sin(b)], -1).reshape(-1, 3)
    N = np.stack([np.cos(b) * np.cos(a), np.cos(b) * np.sin(a), np.sin(b)], -1).reshape(-1, 3)
    UV = np.stack([np.abs(U - 0.5) * 8.0, V], -1).reshape(-1, 2)  # tiles 4x, mirrored at u = 0.5
    idx = np.arange((n_major + 1) * (n_minor + 1)).reshape(n_major + 1, n_minor + 1)
    q0, q1, q2, q3 = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    F = np.stack([np.stack([q0, q1, q2], -1), np.stack([q0, q2, q3], -1)], 2).reshape(-1, 3)
    return MeshData(positions=P, faces=F, normals=N, uvs=UV, name="torus")


def naive_tangents(mesh: MeshData) -> np.ndarray:
    """The per-vertex tangents a user writes first: np.add.at accumulation (not MikkTSpace)."""
    P, N, UV, F = mesh.positions, mesh.normals, mesh.uvs, mesh.faces.astype(np.intp)
    p0, p1, p2 = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    w0, w1, w2 = UV[F[:, 0]], UV[F[:, 1]], UV[F[:, 2]]
    e1, e2 = p1 - p0, p2 - p0
    d1, d2 = w1 - w0, w2 - w0
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    r = np.where(det != 0, 1.0 / np.where(det != 0, det, 1.0), 0.0)[:, None]
    sdir = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
    tdir = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
    tan1 = np.zeros((len(P), 3))
    tan2 = np.zeros((len(P), 3))
    for k in range(3):
        np.add.at(tan1, F[:, k], sdir)
        np.add.at(tan2, F[:, k], tdir)
    t = tan1 - N * np.sum(N * tan1, axis=1, keepdims=True)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-20)
    w = np.where(np.sum(np.cross(N, t) * tan2, axis=1) < 0, -1.0, 1.0)
    return np.concatenate([t, w[:, None]], axis=1).astype(np.float32)


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--faces", type=float, default=1.3e6, help="approximate face count")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (the best is shown)")
    args = ap.parse_args()
    n_minor = max(3, int(round(np.sqrt(args.faces / 2 / 1.6))))
    n_major = max(3, int(round(args.faces / 2 / n_minor)))
    grid = torus(n_major, n_minor)
    shuffled = grid.copy(faces=grid.faces[np.random.default_rng(0).permutation(grid.face_count)])
    print(f"mesh: torus {n_major}x{n_minor}: {grid.face_count} faces, {grid.vertex_count} vertices"
          " (seams, mirrored half)")
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} on {os.cpu_count()} CPUs (timings are wall clock)")
    generate_tangents(grid)  # warm-up (imports, page faults)
    for name, mesh in (("faces in grid order", grid), ("faces shuffled", shuffled)):
        t_gen, (out, stats) = best_of(lambda mesh=mesh: generate_tangents(mesh), args.repeat)
        t_corner, _ = best_of(
            lambda mesh=mesh: corner_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces),
            args.repeat,
        )
        t_naive, _ = best_of(lambda mesh=mesh: naive_tangents(mesh), max(1, args.repeat // 2))
        print(f"[{name}]")
        print(f"  generate_tangents (MikkTSpace frames + vertex split + mesh): {t_gen:.3f} s"
              f"  ({stats['vertices_out']} vertices out, {stats['mirrored_triangles']} mirrored)")
        print(f"  corner_tangents   (MikkTSpace frames per corner):           {t_corner:.3f} s")
        print(f"  plain np.add.at per-vertex tangents (not MikkTSpace):       {t_naive:.3f} s")
        print(f"  target generate_tangents <= 1.0 s: {'met' if t_gen <= 1.0 else 'NOT met'}"
              f" ({t_naive / t_gen:.1f}x faster than the np.add.at version)")


if __name__ == "__main__":
    main()
