"""A fork server for the tests' CLI launches: one process that has imported bumptool's CLI and
what its commands import, and forks a real ``python -m bumptool`` run for each request, so a
test pays for the fork and not for interpreter start and imports (tests/cli_contract.py,
``run_bumptool``, is its client; the protocol is private to the two).

Run as ``python tests/bumptool_forkserver.py SOCKET``. It imports, listens on the Unix socket
SOCKET, writes one JSON line to stdout ({"pid", "env_read"}: the environment variables the
imports read, which a request must not change) and then serves one connection at a time until
its stdin reaches end of file (the client closed it or died: then it kills the running child and
removes SOCKET and its folder, if empty); it never runs a command itself, so
every child starts from the same state, the state ``python -m bumptool`` has before its
``__main__`` runs. A request is a 4-byte big-endian length, that many bytes of JSON {argv, cwd,
env, umask, rlimits: [[RLIMIT_*, limit], ...]}, and three file descriptors (the child's stdin, stdout and stderr) sent with the first
bytes. The server answers ``{"pid": N}`` at once, then ``{"returncode": N, "cpu": S}`` when the child has
ended (a signal N as -N, as subprocess reports it; S: its user+system seconds). Nothing that opens a GL context or a window
is imported here (moderngl, glcontext, PyOpenGL, glfw, imgui), nor xatlas: a child imports them
when its command needs them, after the fork.
"""

from __future__ import annotations

import atexit
import io
import json
import os
import resource
import runpy
import select
import signal
import socket
import struct
import sys
import threading
import traceback
import warnings

# What `bake normal`, `bake mesh`, `render`, `plugins`, `cache` and `--help` import before they
# touch GL (python -X importtime -m bumptool ...): all pure Python or numpy, no threads started.
PRELOAD = (
    "bumptool.cli", "bumptool.cli.bake", "bumptool.cli.cache", "bumptool.cli.options", "bumptool.cli.output",
    "bumptool.cli.plugins", "bumptool.cli.render", "bumptool.cli.view",
    "bumptool.preprocess.bake", "bumptool.preprocess.batch", "bumptool.preprocess.gltf",
    "bumptool.preprocess.imageio", "bumptool.preprocess.meshio", "bumptool.preprocess.normalmap",
    "bumptool.preprocess.obj", "bumptool.preprocess.pngwrite", "bumptool.preprocess.primitives",
    "bumptool.preprocess.tangents", "bumptool.preprocess.teapot", "bumptool.preprocess.textures",
    "bumptool.preprocess.unwrap", "bumptool.render.cache", "bumptool.render.camera", "bumptool.render.contract",
    "bumptool.render.glsl", "bumptool.render.hookspecs", "bumptool.render.scene", "bumptool.render.scene_reader",
    "bumptool.render.technique", "bumptool.resources", "bumptool.viewer.keys",
    "numpy", "PIL.Image", "PIL.PngImagePlugin", "PIL.ImageChops", "PIL.ImageSequence",
    "typer", "typer._adapters", "typer.rich_utils", "pydantic", "pluggy", "rich.console", "rich.progress",
    "concurrent.futures.process", "multiprocessing", "zipfile", "csv", "statistics",
)
NEVER = ("moderngl", "glcontext", "OpenGL", "glfw", "imgui", "imgui_bundle", "xatlas")
# The "view" flavour (``python tests/bumptool_forkserver.py SOCKET view``) serves `view` runs: it
# also imports the window, GUI and GL bindings, none of which opens a display, a window or a GL
# context (or starts a thread) on import. PyOpenGL and glfw pick their platform from DISPLAY /
# WAYLAND_DISPLAY as they are imported, so the client starts it with the viewer runs' environment.
VIEW_PRELOAD = (
    "glfw", "imgui_bundle", "OpenGL.GL", "imgui_bundle.python_backends.glfw_backend",
    "imgui_bundle.python_backends.opengl_backend_programmable", "moderngl",
    "bumptool.render.renderer", "bumptool.viewer.app", "bumptool.viewer.gui", "bumptool.viewer.window",
    "bumptool.viewer.scene_view", "bumptool.viewer.overlays", "bumptool.viewer.hot_reload",
)
VIEW_NEVER = ("glcontext", "xatlas")


def preload(modules: tuple[str, ...] = PRELOAD, never: tuple[str, ...] = NEVER) -> list[str]:
    """Import ``modules``, recording every environment variable read meanwhile (names, sorted;
    "*" when the whole environment was read or a warning was shown: then the server serves no
    run, since a fresh interpreter would have read it, or shown the warning, itself)."""
    read: set[str] = set()
    environ = type(os.environ)
    getitem, iterate = environ.__getitem__, environ.__iter__

    def recording_getitem(self, key):
        read.add(key)
        return getitem(self, key)

    def recording_iter(self):
        read.add("*")  # the whole environment was read (copied or scanned)
        return iterate(self)

    environ.__getitem__, environ.__iter__ = recording_getitem, recording_iter
    show = warnings.showwarning

    def recording_show(*args, **kwargs):  # a warning shown here would not be shown in a child
        read.add("*")
        return show(*args, **kwargs)

    warnings.showwarning = recording_show
    try:
        for name in modules:
            try:
                __import__(name)
            except ImportError:
                pass
    finally:
        environ.__getitem__, environ.__iter__ = getitem, iterate
        if warnings.showwarning is recording_show:
            warnings.showwarning = show
    loaded = sorted(m for m in sys.modules if m.split(".")[0] in never)
    if loaded:
        raise SystemExit(f"bumptool_forkserver: the preload imported {loaded}")
    return sorted(read)


def _stdio(fd: int, name: str, model: io.TextIOWrapper) -> io.TextIOWrapper:
    """A text stream on ``fd`` made the way the interpreter makes sys.stdin/stdout/stderr at
    start (Python/pylifecycle.c, create_stdio), with ``model``'s encoding and errors."""
    write = fd != 0
    buffered = not model.write_through or not write  # -u (PYTHONUNBUFFERED): stdin stays buffered
    buf = open(fd, "wb" if write else "rb", -1 if buffered else 0, closefd=False)
    raw = buf.raw if buffered else buf
    raw.name = name
    stream = io.TextIOWrapper(buf, model.encoding, model.errors, "\n",
                              line_buffering=buffered and write and (raw.isatty() or fd == 2),
                              write_through=not buffered)
    stream.mode = "w" if write else "r"
    return stream


def _flush_std() -> int:
    """Flush stdout and stderr as interpreter shutdown does: 120 when stdout cannot be flushed."""
    status = 0
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None and not stream.closed:
                stream.flush()
        except Exception:  # noqa: BLE001 - as the interpreter: exit status 120, whatever failed
            status = 120 if stream is sys.stdout else status
    return status


def run_child(request: dict, fds: list[int], closing: list[socket.socket]) -> None:
    """In the forked child: become ``python -m bumptool ARGV`` in CWD with ENV; never returns."""
    code = 1
    try:
        os.setsid()
        for sock in closing:
            sock.close()
        for target, fd in enumerate(fds):
            os.dup2(fd, target, inheritable=True)
        for fd in set(fds) - {0, 1, 2}:
            os.close(fd)
        models = (sys.__stdin__, sys.__stdout__, sys.__stderr__)
        sys.stdin, sys.stdout, sys.stderr = (
            _stdio(fd, f"<{name}>", model) for fd, name, model in zip((0, 1, 2), ("stdin", "stdout", "stderr"), models)
        )
        sys.__stdin__, sys.__stdout__, sys.__stderr__ = sys.stdin, sys.stdout, sys.stderr
        for which, limit in request["rlimits"]:  # (RLIMIT_AS counts the preloaded modules too:
            resource.setrlimit(which, (limit, limit))  # a few hundred MB more than a fresh start)
        os.umask(request["umask"])
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        sys.path[0] = os.getcwd()  # python -m puts the working directory first
        sys.argv = ["-m", *request["argv"]]  # run_module replaces argv[0] with __main__.py's path
        sys.orig_argv = [sys.executable, "-m", "bumptool", *request["argv"]]
    except BaseException:  # noqa: BLE001 - the child must end here, never return to the server
        traceback.print_exc()
        os._exit(1)
    try:
        runpy.run_module("bumptool", run_name="__main__", alter_sys=True)
        code = 0
    except SystemExit as stop:  # the interpreter's own handling (Python/pythonrun.c)
        if stop.code is None:
            code = 0
        elif isinstance(stop.code, int):
            code = stop.code & 0xFF
        else:
            print(stop.code, file=sys.stderr)
            code = 1
    except KeyboardInterrupt:
        sys.excepthook(*sys.exc_info())
        code = -signal.SIGINT
    except BaseException:  # noqa: BLE001 - an uncaught exception, reported as the interpreter does
        sys.excepthook(*sys.exc_info())
        code = 1
    # interpreter shutdown: join non-daemon threads, run atexit callbacks, flush stdout/stderr
    try:
        threading._shutdown()  # type: ignore[attr-defined]
    except BaseException:  # noqa: BLE001 - a thread that cannot be joined must not skip the exit
        traceback.print_exc()
    atexit._run_exitfuncs()
    flushed = _flush_std()
    if code == -signal.SIGINT:  # an uncaught KeyboardInterrupt ends the process by SIGINT
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGINT)
        code = 130
    os._exit(code or flushed)


def _receive(conn: socket.socket) -> tuple[dict, list[int]]:
    data, fds, _flags, _addr = socket.recv_fds(conn, 65536, 3)
    if len(data) < 4 or len(fds) != 3:
        for fd in fds:
            os.close(fd)
        raise ValueError("bad request")
    (size,) = struct.unpack(">I", data[:4])
    data = data[4:]
    while len(data) < size:
        chunk = conn.recv(size - len(data))
        if not chunk:
            raise ValueError("short request")
        data += chunk
    return json.loads(data), fds


def _send(conn: socket.socket, message: dict) -> None:
    try:
        conn.sendall(json.dumps(message).encode() + b"\n")
    except OSError:
        pass  # the client went away; it kills its own children


def _kill(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except OSError:
        pass


def serve(listener: socket.socket) -> None:
    """Serve requests one at a time until stdin reaches end of file; kill a running child then."""
    control = sys.stdin.fileno()
    while True:
        ready, _, _ = select.select([listener, control], [], [])
        if control in ready and not os.read(control, 4096):
            return
        if listener not in ready:
            continue
        conn, _ = listener.accept()
        with conn:
            try:
                request, fds = _receive(conn)
            except (OSError, ValueError):
                continue
            assert threading.active_count() == 1, threading.enumerate()  # fork from one thread only
            pid = os.fork()
            if pid == 0:
                run_child(request, fds, [listener, conn])
            for fd in fds:
                os.close(fd)
            _send(conn, {"pid": pid})
            watch = os.pidfd_open(pid)
            try:
                while True:
                    ready, _, _ = select.select([watch, control, conn], [], [])
                    if watch in ready:
                        break
                    if control in ready and not os.read(control, 4096):  # the client is gone: so is its child
                        _kill(pid)
                        os.waitpid(pid, 0)
                        return
                    if conn in ready and not conn.recv(1):  # the request was abandoned: end its child
                        _kill(pid)
                        break
            finally:
                os.close(watch)
            _, status, usage = os.wait4(pid, 0)
            _send(conn, {"returncode": os.waitstatus_to_exitcode(status), "cpu": usage.ru_utime + usage.ru_stime})


def main() -> None:
    path = sys.argv[1]
    try:  # each child is watched through a pidfd (Linux >= 5.3, and not every seccomp profile allows it)
        os.close(os.pidfd_open(os.getpid()))
    except (AttributeError, OSError):
        raise SystemExit("bumptool_forkserver: no pidfd_open here; the client runs each command afresh") from None
    view = sys.argv[2:] == ["view"]
    env_read = preload(PRELOAD + VIEW_PRELOAD, VIEW_NEVER) if view else preload()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(4)
    sys.stdout.write(json.dumps({"pid": os.getpid(), "env_read": env_read}) + "\n")
    sys.stdout.flush()
    try:
        serve(listener)
    finally:
        listener.close()
        try:
            os.unlink(path)
            os.rmdir(os.path.dirname(path))  # the client's folder for it, when nothing else is there
        except OSError:
            pass


if __name__ == "__main__":
    main()
