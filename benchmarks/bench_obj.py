"""Benchmark OBJ reading: bumptool's reader against trimesh 5.2.5 (``process=False``) on a UV sphere.

    .venv/bin/python benchmarks/bench_obj.py [--rings 256] [--repeat 3]

Writes a UV sphere as an OBJ the way exporters do (shared ``v``, ``vt`` and ``vn`` pools, quads,
``f v/vt/vn``), then prints the median load time of ``meshio.load_meshes`` and of
``trimesh.load(..., process=False)``, and each one's largest corner UV error against the
sphere's analytic UVs (both are right on this file; the trimesh mode that is wrong is
``maintain_order=True``, see ``obj.py``).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from bench_assets import _median  # benchmarks run as scripts: their folder is on sys.path


def write_sphere_obj(path: Path, rings: int) -> int:
    """A UV sphere: positions shared across the u seam and at the poles, UVs not; quads."""
    segments = 2 * rings
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments + 1)
    t, p = np.meshgrid(theta, phi[:-1], indexing="ij")
    pos = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    uv = np.stack([pp / (2 * np.pi), 1 - tt / np.pi], -1).reshape(-1, 2)
    r, s = np.meshgrid(np.arange(rings), np.arange(segments), indexing="ij")
    v = lambda rr, ss: rr * segments + ss % segments + 1  # noqa: E731
    vt = lambda rr, ss: rr * (segments + 1) + ss + 1  # noqa: E731
    quads = [(v(r, s), vt(r, s)), (v(r + 1, s), vt(r + 1, s)), (v(r + 1, s + 1), vt(r + 1, s + 1)),
             (v(r, s + 1), vt(r, s + 1))]
    corners = np.stack([np.stack([a.ravel(), b.ravel(), a.ravel()], -1) for a, b in quads], 1)
    with open(path, "w") as f:
        f.write("# bench sphere\no sphere\n")
        np.savetxt(f, pos, fmt="v %.7f %.7f %.7f")
        np.savetxt(f, uv, fmt="vt %.7f %.7f")
        np.savetxt(f, pos, fmt="vn %.7f %.7f %.7f")
        np.savetxt(f, corners.reshape(len(corners), -1), fmt="f %d/%d/%d %d/%d/%d %d/%d/%d %d/%d/%d")
    return len(corners)


def _uv_error(positions, uvs, faces) -> float:
    """The largest distance of a corner's UV from (atan2(y, x) / 2 pi, 1 - acos(z) / pi)."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1)
    p, uv = np.asarray(positions, float)[f], np.asarray(uvs, float)[f]
    v = 1 - np.arccos(np.clip(p[:, 2], -1, 1)) / np.pi
    u = (np.arctan2(p[:, 1], p[:, 0]) / (2 * np.pi)) % 1
    du = np.abs(u - uv[:, 0])
    du = np.minimum(du, np.abs(du - 1))  # u = 0 and u = 1 are the same seam
    du[np.abs(p[:, 2]) > 0.9999] = 0  # u is arbitrary at the poles
    return float(max(np.abs(v - uv[:, 1]).max(), du.max()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rings", type=int, default=256)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    import trimesh

    from bumptool.preprocess import meshio

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "sphere.obj"
        quads = write_sphere_obj(path, args.rings)
        size = path.stat().st_size / 1e6
        ours = _median(lambda: meshio.load_meshes(path), args.repeat)
        theirs = _median(lambda: trimesh.load(path, process=False, force="mesh"), args.repeat)
        (mesh,) = meshio.load_meshes(path)
        tm = trimesh.load(path, process=False, force="mesh")
        ours_error = _uv_error(mesh.positions, mesh.uvs, mesh.faces)
        theirs_error = _uv_error(tm.vertices, tm.visual.uv, tm.faces)
    print(f"OBJ: {quads:,} quads, {size:.1f} MB -> {mesh.face_count:,} triangles, {mesh.vertex_count:,} vertices")
    print(f"bumptool obj reader: {ours * 1000:.0f} ms")
    print(f"trimesh process=False: {theirs * 1000:.0f} ms (ratio {theirs / ours:.2f})")
    print(f"largest corner UV error against the sphere's analytic UVs: bumptool {ours_error:.1e}, "
          f"trimesh process=False {theirs_error:.1e}")


if __name__ == "__main__":
    main()
