"""Batch baking: many inputs (files, folders, globs) into one output folder, over a process pool.

The plan comes first and is checked whole before any work (:func:`plan_batch`): inputs are
expanded (a folder gives its files with the command's input suffixes, sorted; a pattern with
``*``, ``?`` or ``[`` that names no file is a glob), each input's output is derived by one rule,
``OUTDIR/<stem><tail>`` (``bake normal``: ``<stem>_normal.png`` or ``.exr``; ``bake mesh``:
``<stem>.glb``), and two inputs mapping to one output, or an output that is one of the inputs,
refuse the whole batch (an :class:`~bumptool.errors.OutputError`, nothing written).

:func:`run_batch` then runs one job per input in a process pool of ``jobs`` workers (forked
from the caller, so a worker starts without importing anything new; with ``jobs`` 1, in the
calling process). A job's failure is recorded and the others go on; each result is a dict
``input``, ``output``, ``ok``, and either ``report`` or ``error`` (one line) with
``exit_code`` (2: the input was bad, 1: internal). :func:`exit_code` folds them into one.
Each job writes through :func:`bumptool.fileio.atomic_output`, so a failed job leaves nothing.

A worker's own threads (the band-parallel normals and the PNG encoder) get
``max(1, cores // jobs)`` each, so the pool never asks for more threads than there are cores;
the output bytes do not depend on the thread count, so every ``jobs`` gives the same files.
"""

from __future__ import annotations

import glob
import multiprocessing
import os
import queue
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from bumptool import interrupts
from bumptool.errors import BumptoolError, InputError, OutputError
from bumptool.fileio import record_finished
from bumptool.preprocess.imageio import IMAGE_SUFFIXES
from bumptool.preprocess.meshio import MESH_SUFFIXES

#: Input suffixes a folder contributes, per command: IMAGE_SUFFIXES for bake normal, and for
#: bake mesh the mesh files it reads, and FBX: listed, then refused with how to convert it
BATCH_MESH_SUFFIXES = (*MESH_SUFFIXES, ".fbx")
_GLOB_CHARS = frozenset("*?[")
#: An -o with one of these suffixes that does not exist is taken for a mistyped file, not a folder.
_FILE_SUFFIXES = frozenset((*IMAGE_SUFFIXES, *BATCH_MESH_SUFFIXES))

#: progress(done, total, message) after each finished job.
ProgressCallback = Callable[[int, int, str], None]


@dataclass(frozen=True)
class Job:
    """One input and the output it is baked to."""

    input: Path
    output: Path


@dataclass
class BatchPlan:
    """The checked plan of a batch: its jobs and the output folder (created by run_batch)."""

    jobs: list[Job]
    outdir: Path


def is_glob(text: str) -> bool:
    """Whether ``text`` is a glob pattern (has ``*``, ``?`` or ``[``) and names no existing path."""
    return bool(_GLOB_CHARS & set(text)) and not os.path.lexists(text)


def is_batch(inputs: Sequence[str | Path], out: str | Path) -> bool:
    """Whether a command's arguments ask for a batch rather than today's one-in, one-out job:
    several inputs, a glob, ``-o`` an existing folder or a path ending in ``/``, or a folder
    input with an ``-o`` that has no file suffix (``bake normal maps/ -o normals``)."""
    text = str(out)
    if len(inputs) > 1 or any(is_glob(str(item)) for item in inputs):
        return True
    if os.path.isdir(out) or text.endswith(("/", os.sep)):
        return True
    return bool(inputs) and os.path.isdir(inputs[0]) and not Path(text).suffix


def expand_inputs(inputs: Sequence[str | Path], suffixes: Sequence[str]) -> list[Path]:
    """The files ``inputs`` name, in order, each once: a folder gives its regular files whose
    suffix is in ``suffixes`` (not recursive, sorted by name), a glob its matches (sorted, any
    suffix), a file itself. A folder or glob that gives nothing is an InputError naming it. A path that does not exist is kept: its job reports it."""
    files: list[Path] = []
    seen: set[str] = set()

    def add(path: Path) -> None:
        key = os.path.abspath(path)
        if key not in seen:
            seen.add(key)
            files.append(path)

    for item in inputs:
        text = str(item)
        if is_glob(text):
            matches = sorted(glob.glob(text))
            if not matches:
                raise InputError("the pattern matches no file", text)
            for match in matches:
                if not os.path.isdir(match):
                    add(Path(match))
        elif os.path.isdir(text):
            found = sorted(entry for entry in Path(text).iterdir()
                           if entry.suffix.lower() in suffixes and entry.is_file()
                           and not entry.name.startswith("."))
            if not found:
                raise InputError(f"the folder has no {', '.join(suffixes)} file", text)
            for entry in found:
                add(entry)
        else:
            add(Path(text))
    return files


def plan_batch(
    inputs: Sequence[str | Path],
    outdir: str | Path,
    suffixes: Sequence[str],
    name: Callable[[Path], str],
) -> BatchPlan:
    """Expand ``inputs`` and derive each output ``outdir / name(input)``; refuse (OutputError,
    before any work) two inputs with one output, an output that is an input, or an ``outdir``
    that is a file or whose parent folder does not exist."""
    files = expand_inputs(inputs, suffixes)
    folder = Path(outdir)
    if folder.exists() and not folder.is_dir():
        raise OutputError("is not a folder (with several inputs, -o names the output folder)", folder)
    if not folder.exists() and folder.suffix.lower() in _FILE_SUFFIXES:
        raise OutputError("names a file, but a batch (several inputs, a folder or a glob) writes "
                          "into a folder: give -o a folder", folder)
    parent = folder.parent if str(folder.parent) else Path(".")
    if not folder.exists() and not parent.is_dir():
        raise OutputError(f"the output folder's parent {parent} does not exist", folder)
    jobs = [Job(item, folder / name(item)) for item in files]
    by_output: dict[str, Job] = {}
    inputs_at = {os.path.realpath(item): item for item in files}
    for job in jobs:
        key = os.path.realpath(job.output)
        if key in by_output:
            raise OutputError(
                f"both {by_output[key].input} and {job.input} would be written here; rename one "
                "or bake them in separate runs", job.output)
        if key in inputs_at:
            raise OutputError(f"is an input of this batch and would also be the output of "
                              f"{job.input}; choose another -o folder", job.output)
        by_output[key] = job
    return BatchPlan(jobs, folder)


_worker_state = {"busy": False}


def _worker_signal(signum: int, frame) -> None:
    """A worker's SIGINT/SIGTERM: inside a job, Interrupted (its temporary output is removed on
    the way out); between jobs, exit quietly (no traceback from the pool's queue)."""
    from bumptool.interrupts import Interrupted

    if _worker_state["busy"]:
        raise Interrupted(signum)
    os._exit(128 + signum)


def _worker_init() -> None:
    import signal

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _worker_signal)


def _run_one(work: Callable[..., dict], job: Job, options: dict) -> dict:
    """Run ``work(input, output, **options)``; a failure becomes the result's ``error``."""
    result: dict = {"input": str(job.input), "output": str(job.output)}
    _worker_state["busy"] = True
    try:
        report = work(job.input, job.output, **options)
    except BumptoolError as error:
        result.update(ok=False, error=str(error), exit_code=error.exit_code)
    except MemoryError:
        result.update(ok=False, error=f"{job.input}: is too large to bake in the available memory",
                      exit_code=2)
    except Exception as error:  # noqa: BLE001 - one job's internal failure must not stop the others
        result.update(ok=False, error=f"{job.input}: internal error: {type(error).__name__}: {error}",
                      exit_code=1)
    else:
        result.update(ok=True, report=report)
    finally:
        _worker_state["busy"] = False
    return result


def worker_threads(jobs: int, cores: int | None = None) -> int:
    """Threads each of ``jobs`` workers may use so that together they fill, not oversubscribe,
    ``cores`` (default: this machine's)."""
    return max(1, (cores or os.cpu_count() or 1) // max(1, jobs))


def run_batch(
    plan: BatchPlan,
    work: Callable[..., dict],
    options: dict,
    *,
    jobs: int | None = None,
    progress: ProgressCallback | None = None,
    threads: bool = False,
) -> list[dict]:
    """Run ``work(input, output, **options)`` for every job of ``plan`` and return the results
    in the plan's order (see the module docstring). ``work`` must be a module-level function
    (it is sent to worker processes) that returns a JSON-ready report and raises
    BumptoolError for bad input. ``jobs``: worker processes (default: the CPU count; never more
    than the jobs). ``threads``: ``work`` takes a ``threads`` option, set to
    :func:`worker_threads` of the pool. The output folder is created (one level) if missing.
    An interrupt stops the workers (each removes its temporary file) and is re-raised."""
    if not plan.jobs:
        return []
    if not plan.outdir.exists():
        try:
            plan.outdir.mkdir()
        except FileExistsError:
            pass
        except OSError as error:
            raise OutputError(f"the output folder cannot be created ({error.strerror or error})",
                              plan.outdir) from None
    workers = max(1, min(jobs or os.cpu_count() or 1, len(plan.jobs)))
    if threads:
        options = dict(options, threads=worker_threads(workers))
    results: list[dict | None] = [None] * len(plan.jobs)
    total = len(plan.jobs)
    if workers == 1:
        if progress is not None:
            progress(0, total, "starting")
        for index, job in enumerate(plan.jobs):
            results[index] = _run_one(work, job, options)
            if progress is not None:
                progress(index + 1, total, job.input.name)
        return [r for r in results if r is not None]
    # fork: a worker starts with what this process has imported (numpy, the bake modules), so it
    # imports nothing new. Workers are created at the first submit, before the caller draws a
    # progress bar (whose refresh thread starts only when its first update arrives).
    before = [_identity(job.output) for job in plan.jobs]
    context = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_worker_init)
    done = 0
    try:
        pending: dict[Future, int] = {
            pool.submit(_run_one, work, job, options): index for index, job in enumerate(plan.jobs)
        }
        finished_futures: queue.SimpleQueue[Future] = queue.SimpleQueue()
        for future in pending:  # each one says when it is done: the wait below costs nothing per job
            future.add_done_callback(finished_futures.put)
        if progress is not None:
            progress(0, total, "starting")  # the workers exist now: a bar's thread may start
        while pending:
            finished: list[Future] = []
            for piece in interrupts.slices(None):  # a Ctrl-C ends the wait at once
                try:
                    finished.append(finished_futures.get(timeout=piece))
                except queue.Empty:
                    continue
                while not finished_futures.empty():
                    finished.append(finished_futures.get())
                break
            for future in finished:
                index = pending.pop(future)
                try:
                    results[index] = future.result()
                except Exception as error:  # noqa: BLE001 - a worker died (killed, out of memory)
                    job = plan.jobs[index]
                    results[index] = {"input": str(job.input), "output": str(job.output), "ok": False,
                                      "error": f"{job.input}: internal error: the worker process "
                                               f"failed ({type(error).__name__}: {error})",
                                      "exit_code": 1}
                if results[index]["ok"]:  # type: ignore[index]
                    record_finished(plan.jobs[index].output)  # for the interrupted line
                done += 1
                if progress is not None:
                    progress(done, total, plan.jobs[index].input.name)
    except BaseException:
        _stop(pool)
        # outputs a worker linked into place whose result had not arrived yet count as finished
        for index, job in enumerate(plan.jobs):
            if results[index] is None and _identity(job.output) not in (None, before[index]):
                record_finished(job.output)
        raise
    pool.shutdown(wait=True)
    return [r for r in results if r is not None]


def _identity(path: Path) -> tuple[int, int] | None:
    """(inode, mtime in ns) of ``path``, or None when nothing is there."""
    try:
        info = os.lstat(path)
    except OSError:
        return None
    return info.st_ino, info.st_mtime_ns


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and stop the workers: SIGTERM, which each worker turns into an
    Interrupted that removes its temporary output (bumptool.interrupts), then wait for them."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + 10.0
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


def exit_code(results: Sequence[dict]) -> int:
    """0 when every job succeeded; else 1 if any failed internally, else 2 (bad input)."""
    codes = {r.get("exit_code", 0) for r in results if not r.get("ok")}
    if not codes:
        return 0
    return 1 if 1 in codes else 2


def batch_report(results: Sequence[dict], plan: BatchPlan, what: str, seconds: float) -> dict:
    """The JSON-ready report of a batch: ``inputs``, ``written``, ``failed``, ``outdir``,
    ``seconds``, ``exit_code`` (:func:`exit_code`), ``summary`` (:func:`summary`), ``results``
    (one per input, in order) and ``errors`` (input, error, exit_code of each failure)."""
    written = sum(1 for r in results if r.get("ok"))
    return {
        "inputs": len(results), "written": written, "failed": len(results) - written,
        "outdir": str(plan.outdir), "seconds": round(seconds, 3), "exit_code": exit_code(results),
        "summary": summary(results, what, plan.outdir, seconds), "results": list(results),
        "errors": [{"input": r["input"], "error": r["error"], "exit_code": r["exit_code"]}
                   for r in results if not r.get("ok")],
    }


def summary(results: Sequence[dict], what: str, outdir: Path, seconds: float) -> str:
    """One line: how many of how many ``what`` were written into ``outdir``, how many failed."""
    written = sum(1 for r in results if r.get("ok"))
    failed = len(results) - written
    tail = f"; {failed} failed" if failed else ""
    return f"baked {written} of {len(results)} {what} into {outdir} in {seconds:.2f} s{tail}"


# -------------------------------------------------------------------------------------- jobs




def normal_output_name(fmt: str) -> Callable[[Path], str]:
    """``bake normal``'s naming rule: ``<stem>_normal.png`` (or ``.exr`` for ``fmt`` "exr")."""
    suffix = ".exr" if fmt == "exr" else ".png"
    return lambda path: f"{path.stem}_normal{suffix}"


def mesh_output_name(path: Path) -> str:
    """``bake mesh``'s naming rule: ``<stem>.glb``."""
    return f"{path.stem}.glb"


def bake_normal_job(source: Path, target: Path, **options) -> dict:
    """One ``bake normal`` job in a worker: the report of ``normalmap.bake_normal_file``, its
    notices collected in ``notices`` rather than called back."""
    from bumptool.preprocess import normalmap

    return normalmap.bake_normal_file(source, target, **options)


def bake_mesh_job(source: Path, target: Path, **options) -> dict:
    """One ``bake mesh`` job in a worker: the report of ``bake.bake_mesh_file``."""
    from bumptool.preprocess import bake

    return bake.bake_mesh_file(source, target, **options)
