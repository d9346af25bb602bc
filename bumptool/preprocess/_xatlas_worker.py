"""The xatlas worker process: charts and packs batches of mesh pieces, one process per attempt.

``bumptool.preprocess.unwrap`` runs this module with ``python -m`` so that a native crash in
xatlas (a segfault, an abort) kills only this process. Protocol:

    python -m bumptool.preprocess._xatlas_worker JOB.npz OUT_DIR FIRST_BATCH [PARENT_PID]

JOB.npz holds ``positions`` (N, 3) float32, ``faces`` (M, 3) uint32, the pieces
(``piece_faces``: face ids grouped by piece, ``piece_start``: (P + 1,) offsets), the batches
(``batch_start``: (B + 1,) offsets into the pieces, ``batch_level``: (B,) refinement level) and
``texels_per_unit``. For each batch from FIRST_BATCH on, the worker adds every piece as its own
xatlas mesh (so the cut boundaries stay cut), generates one atlas, writes
``OUT_DIR/batch_<b>.npz`` (``vmapping`` into the input vertices, ``faces`` in the batch's face
order, ``uv_px`` in texels, ``width``, ``height``, ``charts``) and prints one JSON line
``{"batch": b, "faces": n}`` on stdout. Errors go to stderr and exit code 1.

The worker never outlives its parent: it exits as soon as its stdin (a pipe the parent holds)
reaches end of file, which happens when the parent dies however it dies, and on Linux it also
asks the kernel for SIGKILL when the parent dies (``prctl(PR_SET_PDEATHSIG)``), which works even
while xatlas holds the GIL in native code; PARENT_PID closes the race where the parent died
before the request.

Test hook: ``BUMPTOOL_XATLAS_TEST_CRASH`` = ``abort``, ``segv`` or ``hang``, optionally with
``:once`` (only batches at refinement level 0), makes the worker crash or hang on purpose, so the
tests exercise the real signal and timeout paths.
"""

from __future__ import annotations

import json
import os
import stat
import sys
import time


def _test_hook(level: int) -> None:
    hook = os.environ.get("BUMPTOOL_XATLAS_TEST_CRASH", "")
    if not hook:
        return
    kind, _, scope = hook.partition(":")
    if scope == "once" and level > 0:
        return
    if kind == "abort":
        os.abort()
    elif kind == "segv":
        import ctypes

        ctypes.string_at(0)  # reads address 0: a real SIGSEGV
    elif kind == "hang":
        time.sleep(3600)


PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int | None) -> None:
    """Exit when the parent process dies: SIGKILL from the kernel (Linux), and a thread that
    waits for end of file on stdin (every platform)."""
    import signal
    import threading

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if parent is not None and os.getppid() != parent:  # the parent died before the prctl
        os._exit(1)

    def watch() -> None:
        try:
            while os.read(0, 1 << 16):
                pass
        except OSError:
            return  # stdin unusable: rely on the prctl alone
        os._exit(1)  # end of file: the parent is gone

    try:
        piped = stat.S_ISFIFO(os.fstat(0).st_mode)
    except OSError:
        piped = False
    if piped:  # only a pipe tells us about the parent (/dev/null is at end of file at once)
        threading.Thread(target=watch, daemon=True, name="parent-watch").start()


def main(argv: list[str]) -> int:
    die_with_parent(int(argv[3]) if len(argv) > 3 else None)
    import numpy as np
    import xatlas

    try:  # a crash must not leave a core file behind
        import resource

        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    except (ImportError, ValueError, OSError):
        pass
    job_path, out_dir, first = argv[0], argv[1], int(argv[2])
    job = np.load(job_path)
    positions = job["positions"]
    faces = job["faces"]
    piece_faces = job["piece_faces"]
    piece_start = job["piece_start"]
    batch_start = job["batch_start"]
    batch_level = job["batch_level"]
    tpu = float(job["texels_per_unit"])

    for b in range(first, len(batch_level)):
        level = int(batch_level[b])
        _test_hook(level)
        atlas = xatlas.Atlas()
        pieces = []
        for p in range(int(batch_start[b]), int(batch_start[b + 1])):
            fids = piece_faces[piece_start[p] : piece_start[p + 1]]
            used, local = np.unique(faces[fids], return_inverse=True)
            atlas.add_mesh(
                np.ascontiguousarray(positions[used]),
                np.ascontiguousarray(local.reshape(-1, 3), dtype=np.uint32),
            )
            pieces.append((used, len(fids)))
        chart_options = xatlas.ChartOptions()
        pack_options = xatlas.PackOptions()
        pack_options.texels_per_unit = tpu
        pack_options.resolution = 0
        pack_options.padding = 2
        atlas.generate(chart_options=chart_options, pack_options=pack_options)
        width, height = int(atlas.width), int(atlas.height)
        vmaps, out_faces, uvs = [], [], []
        offset = 0
        for i, (used, count) in enumerate(pieces):
            vmap, ind, uv = atlas.get_mesh(i)
            if len(ind) != count:
                print(f"xatlas returned {len(ind)} faces for a piece of {count}", file=sys.stderr)
                return 1
            vmaps.append(used[vmap.astype(np.int64)])
            out_faces.append(ind.astype(np.int64) + offset)
            uvs.append(uv.astype(np.float64) * (width, height))
            offset += len(vmap)
        np.savez(
            os.path.join(out_dir, f"batch_{b:05d}.npz"),
            vmapping=np.concatenate(vmaps),
            faces=np.concatenate(out_faces),
            uv_px=np.concatenate(uvs),
            width=width,
            height=height,
            charts=int(atlas.chart_count),
        )
        n = int(piece_start[batch_start[b + 1]] - piece_start[batch_start[b]])
        print(json.dumps({"batch": b, "faces": n}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
