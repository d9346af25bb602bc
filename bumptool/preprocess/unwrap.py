"""UV unwrapping with xatlas, in a subprocess, with closed components cut into open pieces first.

xatlas (through its Python binding) segfaults on some closed meshes (an 82k-face icosphere:
jpcy/xatlas#146) and is slow on others. Its planar-region pass grows a chart while each new face
deviates only a little from its neighbour, so on a finely tessellated closed surface one
"planar" chart can swallow the whole surface, and projecting a closed surface onto a plane
breaks the packer. Two measures keep bumptool safe and make such meshes unwrap:

1. Before charting, every closed component is cut into open pieces by the direction of its
   face normals: each face goes to the nearest of the 26 directions of a cube's faces, edges and
   corners (after smoothing the normals over neighbours within 30°, so noise makes fewer
   islands and hard creases stay put). Within one class any two normals are at most about 55°
   apart (each class lies within 28° of its direction), so whichever face's plane xatlas
   projects a "planar" chart onto, no face of the piece folds over (with the six cube-map
   classes, normals 109° apart share a piece and 1.3 % of the 82k icosphere's UV triangles
   came out flipped). Each piece is added to xatlas as its own
   mesh, so xatlas cannot weld the cut back together; xatlas then charts and packs the 82k
   icosphere in about 0.4 s (about 1 s for the whole ``unwrap`` call, worker start included).
2. xatlas runs in a worker process (``bumptool.preprocess._xatlas_worker``), batch by batch. A
   crash (signal) or a batch that runs past the timeout only ends the worker: that batch is cut
   finer (level 1: the normal classes on open components too; level 2: also pieces of at most
   2 000 faces) and the worker restarts from it. When the finest level fails too,
   ``UnwrapError`` says what happened.

The batches also give the progress callback real fractions. xatlas charts every batch at one
shared texel density; ``repack_charts`` then un-mirrors the charts xatlas laid out mirrored and
shelf-packs all of them into the unit square, so texel density is the same across the whole
mesh, UVs keep their aspect ratio and every chart winds like its faces (tangent w = +1).

Zero-area faces are left out of xatlas (:func:`degenerate_faces`), and the worker dies with
its parent and leaves no temporary folder behind (see :func:`_run_worker`).

Environment: ``BUMPTOOL_UNWRAP_TIMEOUT`` (seconds per batch, default 120) and
``BUMPTOOL_UNWRAP_TOTAL_TIMEOUT`` (seconds for the whole unwrap, retries included, default 600);
each must be a positive finite number.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from bumptool import interrupts
from bumptool.errors import InputError
from bumptool.preprocess.geometry import connected_labels, edge_keys, face_areas, face_cross, weld

#: progress(done_faces, total_faces, message)
ProgressCallback = Callable[[int, int, str], None]

MAX_LEVEL = 2
BATCH_FACES = 12_000
FINEST_PIECE_FACES = 2_000
DEFAULT_TIMEOUT = 120.0
DEFAULT_TOTAL_TIMEOUT = 600.0
ATLAS_TEXELS = 1024


class UnwrapError(InputError):
    """xatlas could not unwrap the mesh, even after cutting it into smaller pieces."""


# --------------------------------------------------------------------------------------------
# Topology helpers (pure numpy)


def _weld(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M, 3) int64 faces over vertices welded by exact position (UV/normal seams closed)."""
    return weld(positions)[faces.astype(np.int64)]


def face_adjacency(welded: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Faces sharing an edge and the faces with a boundary edge.

    Returns ``pairs`` (P, 2) int64 (consecutive uses of one edge; a non-manifold edge gives a
    chain) and ``boundary`` (M,) bool, True where a face has an edge used only once.
    """
    keys = edge_keys(welded).reshape(-1)
    face_of = np.repeat(np.arange(len(welded), dtype=np.int64), 3)
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    same = sk[1:] == sk[:-1]
    pairs = np.stack([face_of[order[:-1][same]], face_of[order[1:][same]]], axis=1)
    single = np.ones(len(sk), dtype=bool)
    single[1:][same] = False
    single[:-1][same] = False
    boundary = np.zeros(len(welded), dtype=bool)
    boundary[face_of[order[single]]] = True
    return pairs, boundary


def _smoothed_normals(
    normals: np.ndarray, pairs: np.ndarray, rounds: int = 3, max_angle: float = 30.0
) -> np.ndarray:
    """Unit face normals averaged with their edge neighbours within ``max_angle`` degrees.

    Noise then makes fewer tiny islands when faces are classified by normal, while creases
    sharper than ``max_angle`` (a cube's edges) stay exact.
    """
    current = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    unit = current.copy()
    m = len(normals)
    limit = np.cos(np.radians(max_angle))
    near = np.einsum("ij,ij->i", unit[pairs[:, 0]], unit[pairs[:, 1]]) > limit
    a, b = pairs[near, 0], pairs[near, 1]
    for _ in range(rounds):
        total = current.copy()
        for k in range(3):
            total[:, k] += np.bincount(a, current[b, k], m) + np.bincount(b, current[a, k], m)
        current = total / np.maximum(np.linalg.norm(total, axis=1, keepdims=True), 1e-300)
    return current


#: The 26 directions of a cube's faces, edges and corners.
_DIRECTIONS = np.array(
    [(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)],
    dtype=np.float64,
)
_DIRECTIONS /= np.linalg.norm(_DIRECTIONS, axis=1, keepdims=True)


def _direction_labels(normals: np.ndarray) -> np.ndarray:
    """Index of the nearest of the 26 cube directions to each normal."""
    return np.argmax(normals @ _DIRECTIONS.T, axis=1).astype(np.int64)


def _kd_split(centroids: np.ndarray, labels: np.ndarray, limit: int) -> np.ndarray:
    """Split every piece larger than ``limit`` faces at its median along its longest extent."""
    labels = np.unique(labels, return_inverse=True)[1].reshape(-1)
    while True:
        sizes = np.bincount(labels)
        if sizes.max() <= limit:
            return labels
        order = np.argsort(labels, kind="stable")
        starts = np.concatenate([[0], np.cumsum(sizes)])
        sorted_c = centroids[order]
        lo = np.minimum.reduceat(sorted_c, starts[:-1], axis=0)
        hi = np.maximum.reduceat(sorted_c, starts[:-1], axis=0)
        axis = (hi - lo).argmax(axis=1)
        key = centroids[np.arange(len(labels)), axis[labels]]
        order = np.lexsort((key, labels))
        rank = np.empty(len(labels), dtype=np.int64)
        rank[order] = np.arange(len(labels)) - starts[labels[order]]
        upper = (rank >= sizes[labels] // 2) & (sizes[labels] > limit)
        labels = np.unique(labels * 2 + upper, return_inverse=True)[1].reshape(-1)


def cut_into_pieces(
    positions: np.ndarray, faces: np.ndarray, level: int = 0
) -> tuple[np.ndarray, int]:
    """Label every face with the piece xatlas will chart it in.

    ``level`` 0 cuts closed components into the 26 direction classes of their normals and
    leaves open components whole; level 1 cuts every component; level 2 also splits pieces to
    at most ``FINEST_PIECE_FACES`` faces. Returns ``labels`` (M,)
    int64 (pieces numbered 0..P-1, each edge-connected) and the number of closed components.
    """
    positions = np.asarray(positions, dtype=np.float32)
    faces = np.asarray(faces, dtype=np.int64)
    m = len(faces)
    if m == 0:
        return np.zeros(0, dtype=np.int64), 0
    welded = _weld(positions, faces)
    pairs, boundary = face_adjacency(welded)
    component = connected_labels(m, pairs)
    open_component = np.zeros(component.max() + 1, dtype=bool)
    open_component[component[boundary]] = True
    closed_count = int((~open_component).sum())

    classes = _direction_labels(_smoothed_normals(face_cross(positions, faces), pairs))
    if level == 0:
        classes = np.where(open_component[component], -1, classes)
    keep = classes[pairs[:, 0]] == classes[pairs[:, 1]]
    labels = connected_labels(m, pairs[keep])
    if level >= 2:
        centroids = positions[faces].astype(np.float64).mean(axis=1)
        labels = _kd_split(centroids, labels, FINEST_PIECE_FACES)
    return np.unique(labels, return_inverse=True)[1].reshape(-1).astype(np.int64), closed_count


def _make_batches(labels: np.ndarray, face_ids: np.ndarray, level: int) -> list[dict]:
    """Group pieces (sorted by label) into batches of about ``BATCH_FACES`` faces."""
    order = np.argsort(labels, kind="stable")
    sorted_labels = labels[order]
    starts = np.flatnonzero(np.r_[True, sorted_labels[1:] != sorted_labels[:-1]])
    ends = np.r_[starts[1:], len(order)]
    batches: list[dict] = []
    current: list[np.ndarray] = []
    count = 0
    for s, e in zip(starts, ends):
        current.append(face_ids[order[s:e]])
        count += e - s
        if count >= BATCH_FACES:
            batches.append({"pieces": current, "level": level})
            current, count = [], 0
    if current:
        batches.append({"pieces": current, "level": level})
    return batches


# --------------------------------------------------------------------------------------------
# Running the worker


def _seconds(name: str, default: float) -> float:
    """A positive, finite number of seconds from the environment variable ``name``."""
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"{name}={text!r} must be a finite number of seconds > 0")
    return value


def _timeout() -> float:
    """Seconds one batch may run: ``BUMPTOOL_UNWRAP_TIMEOUT`` (default 120)."""
    return _seconds("BUMPTOOL_UNWRAP_TIMEOUT", DEFAULT_TIMEOUT)


def _total_timeout() -> float:
    """Seconds a whole unwrap may run, retries included: ``BUMPTOOL_UNWRAP_TOTAL_TIMEOUT``
    (default 600)."""
    return _seconds("BUMPTOOL_UNWRAP_TOTAL_TIMEOUT", DEFAULT_TOTAL_TIMEOUT)


class _OverBudget(Exception):
    """The whole unwrap ran past its total budget (raised inside, reported as UnwrapError)."""


def _describe_exit(returncode: int | None, timed_out: bool, stderr: str, limit: float | None = None) -> str:
    if timed_out:
        return f"xatlas ran longer than {limit if limit is not None else _timeout():g} s on one batch"
    if returncode is not None and returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"xatlas crashed ({name})"
    last = stderr.strip().splitlines()[-1] if stderr.strip() else f"exit code {returncode}"
    return f"xatlas failed ({last})"


def _run_worker(
    job: Path, out_dir: Path, total_faces: int, done_faces: int,
    progress: ProgressCallback | None, deadline: float | None = None,
) -> tuple[int, str | None, int]:
    """Run the worker on a job. Returns (first unfinished batch, failure or None, faces done).

    The worker's stdout lines are read by a thread, so the timeout works on any platform. Each
    wait is the per-batch timeout or what is left of the total budget (``deadline``, a
    ``time.monotonic()`` value), whichever is shorter; running past the deadline raises
    ``_OverBudget``. The worker dies with this process: it exits when its stdin (a pipe only this
    process holds) closes, and on Linux it also asks for SIGKILL when its parent dies.
    The worker is killed and waited for on every way out of here, exceptions and signals
    turned into exceptions included.
    """
    timeout = _timeout()
    lines: queue.Queue = queue.Queue()
    with open(out_dir / "worker.stderr", "w+b") as stderr_file:
        proc = subprocess.Popen(
            [sys.executable, "-m", "bumptool.preprocess._xatlas_worker", str(job), str(out_dir),
             "0", str(os.getpid())],
            stdout=subprocess.PIPE,
            stderr=stderr_file,
            stdin=subprocess.PIPE,
        )

        def read() -> None:
            for raw in proc.stdout:
                lines.put(raw)
            lines.put(None)

        reader = threading.Thread(target=read, daemon=True)
        next_batch = 0
        timed_out = over_budget = False
        try:
            reader.start()  # (inside: a signal arriving while it starts still kills the worker)
            while True:
                wait = timeout
                if deadline is not None:
                    wait = min(wait, max(0.0, deadline - time.monotonic()))
                for piece in interrupts.slices(wait):  # a Ctrl-C ends the wait at once
                    try:
                        raw = lines.get(timeout=piece)
                        break
                    except queue.Empty:
                        continue
                else:
                    timed_out = True
                    over_budget = wait < timeout
                    proc.kill()
                    break
                if raw is None:
                    break
                try:
                    message = json.loads(raw)
                except ValueError:
                    continue
                next_batch = int(message["batch"]) + 1
                done_faces += int(message["faces"])
                if progress is not None:
                    progress(done_faces, total_faces, "unwrapping (xatlas)")
        except BaseException:
            proc.kill()
            raise
        finally:
            returncode = proc.wait()
            if reader.ident is not None:
                reader.join(timeout=5)
            proc.stdout.close()
            with contextlib.suppress(OSError):
                proc.stdin.close()
        stderr_file.seek(0)
        stderr = stderr_file.read().decode("utf-8", "replace")
    if over_budget:
        raise _OverBudget
    if returncode == 0 and not timed_out:
        return next_batch, None, done_faces
    return next_batch, _describe_exit(returncode, timed_out, stderr, timeout), done_faces


def _write_job(job: Path, positions, faces, batches: list[dict], tpu: float) -> None:
    pieces = [p for b in batches for p in b["pieces"]]
    piece_start = np.concatenate([[0], np.cumsum([len(p) for p in pieces])]).astype(np.int64)
    batch_start = np.concatenate([[0], np.cumsum([len(b["pieces"]) for b in batches])]).astype(
        np.int64
    )
    np.savez(
        job,
        positions=positions,
        faces=faces,
        piece_faces=np.concatenate(pieces).astype(np.int64),
        piece_start=piece_start,
        batch_start=batch_start,
        batch_level=np.array([b["level"] for b in batches], dtype=np.int64),
        texels_per_unit=np.float64(tpu),
    )


TEMP_PREFIX = "bumptool-xatlas-"
#: Twice a face's area below (this x the bounding-box diagonal)^2: a zero-area face, below
#: float32 resolution; such faces are left out of xatlas (hundreds of thousands of them took
#: minutes there) and given UVs of their corners' other faces.
DEGENERATE_RELATIVE_EDGE = 1e-7


def degenerate_faces(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(M,) bool: faces whose area is zero at float32 resolution (twice the area at most
    ``(DEGENERATE_RELATIVE_EDGE * diagonal)^2``; repeated corners included)."""
    doubled = 2.0 * face_areas(positions, faces)
    p = np.asarray(positions, dtype=np.float64)
    diagonal = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0))) if len(p) else 0.0
    return doubled <= (DEGENERATE_RELATIVE_EDGE * diagonal) ** 2


def _sweep_stale_temp_dirs() -> None:
    """Remove ``bumptool-xatlas-<pid>-*`` folders in the temporary folder whose process is
    gone (a parent killed with SIGKILL cannot clean up after itself)."""
    import shutil

    root = Path(tempfile.gettempdir())
    try:
        candidates = list(root.glob(f"{TEMP_PREFIX}*-*"))
    except OSError:
        return
    for folder in candidates:
        pid_text = folder.name[len(TEMP_PREFIX):].split("-", 1)[0]
        if not pid_text.isdigit() or int(pid_text) == os.getpid():
            continue
        try:
            os.kill(int(pid_text), 0)
            continue  # still running (or someone else's process): leave it
        except ProcessLookupError:
            pass
        except OSError:
            continue
        with contextlib.suppress(OSError):
            if folder.is_dir() and not folder.is_symlink() and folder.stat().st_uid == os.getuid():
                shutil.rmtree(folder, ignore_errors=True)


def unwrap(
    positions: np.ndarray,
    faces: np.ndarray,
    *,
    progress: ProgressCallback | None = None,
    info: dict | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Unwrap a triangle mesh into one UV atlas with xatlas, safely and with progress.

    ``positions`` (N, 3) float, ``faces`` (M, 3) int. Returns ``vmapping`` (K,) int64 (the
    input vertex of each output vertex), ``faces`` (M, 3) uint32 over the output vertices, in
    the input face order, ``uvs`` (K, 2) float32 in [0, 1] (v up, aspect kept: charts fill the
    square [0, 1]² only partly) and the number of charts. ``progress(done, total, message)``
    is called with faces charted so far. ``info``, when given, is filled with ``pieces``,
    ``closed_components``, ``attempts`` (worker runs), ``failures`` (what each retry was for)
    and ``degenerate_faces`` (zero-area faces left out of xatlas: see :func:`degenerate_faces`;
    their corners reuse the UVs of the same vertices in other faces, else (0, 0)).

    Raises ``UnwrapError`` when xatlas crashes or times out even on the finest cut, or when the
    whole unwrap runs past ``BUMPTOOL_UNWRAP_TOTAL_TIMEOUT``; InputError when a timeout variable
    is not a positive finite number.
    """
    _timeout(), _total_timeout()  # bad settings are refused before any work
    positions = np.ascontiguousarray(positions, dtype=np.float32).reshape(-1, 3)
    faces = np.ascontiguousarray(faces, dtype=np.uint32).reshape(-1, 3)
    m = len(faces)
    if m == 0:
        raise UnwrapError("has no faces to unwrap")
    if not np.isfinite(positions).all():
        raise UnwrapError("has non-finite vertex positions; cannot unwrap")
    flat = degenerate_faces(positions, faces)
    if info is not None:
        info["degenerate_faces"] = int(flat.sum())
    if flat.all():
        raise UnwrapError(f"has only zero-area faces ({m}); there is no surface to unwrap")
    if not flat.any():
        return _unwrap_faces(positions, faces, progress, info)
    kept = np.flatnonzero(~flat)
    vmap, kept_faces, uv, charts = _unwrap_faces(positions, faces[kept], progress, info)
    # zero-area faces: each corner takes an output vertex of the same input vertex, or a new one
    first = np.full(len(positions), -1, dtype=np.int64)
    used, where = np.unique(vmap, return_index=True)
    first[used] = where
    corners = faces[flat].astype(np.int64)
    missing = np.unique(corners[first[corners] < 0])
    first[missing] = len(vmap) + np.arange(len(missing))
    out_faces = np.zeros((m, 3), dtype=np.uint32)
    out_faces[kept] = kept_faces
    out_faces[flat] = first[corners]
    vmap = np.concatenate([vmap, missing])
    uv = np.concatenate([uv, np.zeros((len(missing), 2), np.float32)])
    return vmap, out_faces, uv, charts


def _unwrap_faces(
    positions: np.ndarray, faces: np.ndarray, progress: ProgressCallback | None, info: dict | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """:func:`unwrap` of faces that all have area: cut, batch, run the worker, retry, assemble."""
    m = len(faces)
    deadline = time.monotonic() + _total_timeout()
    if progress is not None:
        progress(0, m, "cutting closed components")
    labels, closed = cut_into_pieces(positions, faces, level=0)
    failures: list[str] = []
    if info is not None:
        info.update(pieces=int(labels.max()) + 1, closed_components=closed, attempts=0,
                    failures=failures)
    batches = _make_batches(labels, np.arange(m, dtype=np.int64), level=0)
    area = face_areas(positions, faces).sum()
    tpu = ATLAS_TEXELS * 0.75 / np.sqrt(area) if area > 0 else 1.0

    results: list[dict] = []
    done_faces = 0
    _sweep_stale_temp_dirs()
    # the folder is removed on every way out, an exception from a signal handler included
    with tempfile.TemporaryDirectory(prefix=f"{TEMP_PREFIX}{os.getpid()}-") as tmp:
        tmp_dir = Path(tmp)
        attempt = 0
        while batches:
            attempt += 1
            out_dir = tmp_dir / f"attempt{attempt}"
            out_dir.mkdir()
            job = out_dir / "job.npz"
            _write_job(job, positions, faces, batches, tpu)
            try:
                next_batch, failure, done_faces = _run_worker(
                    job, out_dir, m, done_faces, progress, deadline)
            except _OverBudget:
                raise UnwrapError(
                    f"xatlas ran past the total budget of {_total_timeout():g} s for the whole "
                    f"unwrap ({done_faces} of {m} faces done, {len(failures)} retries); "
                    "BUMPTOOL_UNWRAP_TOTAL_TIMEOUT sets it") from None
            if info is not None:
                info["attempts"] = attempt
            for b in range(next_batch):
                with np.load(out_dir / f"batch_{b:05d}.npz") as data:
                    results.append({k: data[k] for k in data.files} | {
                        "face_ids": np.concatenate(batches[b]["pieces"])
                    })
            if failure is None:
                break
            failures.append(failure)
            failed = batches[next_batch]
            if failed["level"] >= MAX_LEVEL:
                raise UnwrapError(
                    f"{failure}, even after cutting the mesh into pieces of at most "
                    f"{FINEST_PIECE_FACES} faces; give the mesh UVs and use --unwrap never"
                )
            level = failed["level"] + 1
            fids = np.concatenate(failed["pieces"])
            if progress is not None:
                progress(done_faces, m, f"{failure}; retrying with a finer cut")
            sub_labels, _ = cut_into_pieces(positions, faces[fids], level=level)
            batches = _make_batches(sub_labels, fids, level) + batches[next_batch + 1 :]

    return _assemble(results, m)


def _assemble(results: list[dict], m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    vmaps, uvs = [], []
    out_faces = np.zeros((m, 3), dtype=np.int64)
    base = 0
    for r in results:
        vmaps.append(r["vmapping"].astype(np.int64))
        uvs.append(r["uv_px"])
        out_faces[r["face_ids"]] = r["faces"] + base
        base += len(r["vmapping"])
    # xatlas leaves NaN UVs on meshes without any area: put such corners at their chart's origin
    uv_px = np.nan_to_num(np.concatenate(uvs), nan=0.0, posinf=0.0, neginf=0.0)
    uv, charts = repack_charts(uv_px, out_faces)
    return np.concatenate(vmaps), out_faces.astype(np.uint32), uv, charts


def _signed_uv_area(uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    tri = uv[faces]
    return (tri[:, 1, 0] - tri[:, 0, 0]) * (tri[:, 2, 1] - tri[:, 0, 1]) - (
        tri[:, 2, 0] - tri[:, 0, 0]
    ) * (tri[:, 1, 1] - tri[:, 0, 1])


def chart_labels(faces: np.ndarray, vertex_count: int) -> tuple[np.ndarray, np.ndarray]:
    """Charts as connected components of faces through shared vertices: (face, vertex) labels."""
    m = len(faces)
    rows = np.repeat(np.arange(m), 3)
    labels = connected_labels(m + vertex_count, np.stack([rows, m + faces.reshape(-1).astype(np.int64)], axis=1))
    return labels[:m], labels[m:]


def _shelf_pack(size: np.ndarray) -> tuple[np.ndarray, float]:
    """Shelf-pack (n, 2) rectangles, tallest first; returns offsets and the square's side.

    Several shelf widths around the square root of the total area are tried; the one giving
    the smallest enclosing square wins.
    """
    order = np.argsort(-size[:, 1], kind="stable")
    base = float(np.sqrt((size[:, 0] * size[:, 1]).sum()))
    widest = float(size[:, 0].max())
    factors = np.linspace(1.0, 1.6, 13 if len(size) <= 2000 else 4)
    best: tuple[float, np.ndarray] | None = None
    for width in np.maximum(widest, base * factors):
        offsets = np.zeros((len(size), 2))
        x = y = shelf_height = used_width = 0.0
        for i in order:  # a loop over charts, not vertices
            w, h = size[i]
            if x + w > width and x > 0:
                x, y, shelf_height = 0.0, y + shelf_height, 0.0
            offsets[i] = (x, y)
            x += w
            used_width = max(used_width, x)
            shelf_height = max(shelf_height, h)
        side = max(used_width, y + shelf_height)
        if best is None or side < best[0]:
            best = (side, offsets)
    return best[1], best[0]


def repack_charts(uv_px: np.ndarray, faces: np.ndarray, padding: float = 2.0
                  ) -> tuple[np.ndarray, int]:
    """Un-mirror every chart and pack all charts into the unit square, keeping their scale.

    ``uv_px`` (K, 2) are chart UVs at one texel density (xatlas's output in texels), ``faces``
    (M, 3) index them; a chart is a connected set of faces (xatlas splits vertices at chart
    boundaries). xatlas picks each chart's 2D basis freely, so about half its charts come out
    mirrored in the v-up convention (its ``fix_winding`` does not change that). Mirroring a chart
    in place would make it overlap its neighbours (the packer nests charts), so each mirrored
    chart is flipped in u, every chart is turned upright (wider than tall, by a 90° rotation
    that keeps its winding), and the bounding boxes are shelf-packed, ``padding`` texels apart.
    Returns (K, 2) float32 UVs in [0, 1] and the number of charts.
    """
    uv = np.asarray(uv_px, dtype=np.float64).copy()
    face_chart, vertex_chart = chart_labels(faces, len(uv))
    n = int(face_chart.max()) + 1 if len(face_chart) else 0
    if n == 0:
        return uv.astype(np.float32), 0
    area = np.bincount(face_chart, _signed_uv_area(uv, faces), n)
    flip = (area < 0)[vertex_chart]
    uv[flip, 0] = -uv[flip, 0]

    def bounds(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full((n, 2), np.inf)
        hi = np.full((n, 2), -np.inf)
        np.minimum.at(lo, vertex_chart, values)
        np.maximum.at(hi, vertex_chart, values)
        return lo, hi

    lo, hi = bounds(uv)
    tall = ((hi - lo)[:, 1] > (hi - lo)[:, 0])[vertex_chart]
    uv[tall] = np.stack([-uv[tall, 1], uv[tall, 0]], axis=1)  # +90°: winding kept
    lo, hi = bounds(uv)
    size = (hi - lo) + padding
    offsets, side = _shelf_pack(size)
    uv = (uv - lo[vertex_chart] + offsets[vertex_chart] + padding / 2) / side
    return np.clip(uv, 0.0, 1.0).astype(np.float32), n
