"""Mip chains for the default scene's maps: GL's glGenerateMipmap against the CPU chains the
renderer builds on software GL (bumptool.render.mipmaps), each on a fresh context, as a
process (a viewer start, a `render`) meets them. Figures only.

    .venv/bin/python benchmarks/bench_mipmaps.py
"""

from __future__ import annotations

import subprocess
import sys

CHILD = r"""
import sys, time
import moderngl
from bumptool.render.renderer import make_renderer
from bumptool.render.scene import default_scene

ctx = moderngl.create_context(standalone=True, backend="egl")
renderer = make_renderer(ctx, None)
if sys.argv[1] == "gl":
    renderer.resources._mip_gl = None
scene = default_scene()
sources = [(role, source) for obj in scene.objects
           for role, source in renderer.assets.texture_sources(obj).items() if role in ("diffuse", "normal", "height")]
wall, cpu = time.perf_counter(), time.process_time()
for role, source in sources:
    renderer.resources.texture(source, role)
ctx.finish()
print(f"{len(sources)} {time.perf_counter() - wall:.3f} {time.process_time() - cpu:.3f}")
"""


def main() -> None:
    print(f"{'chains':8s} {'maps':>4s} {'wall s':>7s} {'CPU s':>6s}   (decode, upload and mip chain of each map, fresh process)")
    for kind in ("gl", "cpu"):
        rows = [subprocess.run([sys.executable, "-c", CHILD, kind], capture_output=True, text=True, check=True).stdout.split()
                for _ in range(3)]
        best = min(rows, key=lambda row: float(row[1]))
        print(f"{kind:8s} {best[0]:>4s} {float(best[1]):7.3f} {float(best[2]):6.3f}   (best of 3)")


if __name__ == "__main__":
    main()
