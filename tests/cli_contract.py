"""The CLI's contract for a user error (../shared/STYLE.md, CLI), checked in one place: exit
code 2, exactly one line on stderr, ``error: ...`` naming the file and the problem, no traceback;
nothing written (no output, no temporary file beside it) and every input left as it was.

It also runs the CLI for the tests: ``run_bumptool(args, cwd=...)`` forks each run from a fork
server that has imported bumptool already (tests/bumptool_forkserver.py), a real separate
process without the interpreter's start. ``BUMPTOOL_TEST_EXEC=1`` in the environment of the
tests (``BUMPTOOL_TEST_EXEC=1 make test``) runs every one on a fresh interpreter instead, the old
way, to compare the two."""

from __future__ import annotations

import atexit
import hashlib
import json
import locale
import os
import resource
import shutil
import signal
import socket
import stat
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Snapshot:
    """A folder's contents at one moment: relative name -> SHA-256 of the bytes (regular files)
    or the file type (anything else: folders, links, FIFOs, devices, never opened)."""

    folder: Path
    contents: dict[str, str | int]


def snapshot(folder: Path) -> Snapshot:
    contents: dict[str, str | int] = {}
    for path in sorted(folder.rglob("*")):
        mode = path.lstat().st_mode
        contents[str(path.relative_to(folder))] = (
            hashlib.sha256(path.read_bytes()).hexdigest() if stat.S_ISREG(mode) else stat.S_IFMT(mode)
        )
    return Snapshot(folder, contents)


def assert_refused(result: subprocess.CompletedProcess, *words: str, unchanged: Snapshot | None = None,
                   absent: Iterable[Path] = (), stdout: str | None = None) -> str:
    """Assert that the command ``result`` was refused as a user error: exit code 2, one stderr
    line starting ``error: `` and holding every one of ``words``, no traceback on either stream;
    with ``unchanged``, its folder holds exactly what it held then; no path of ``absent`` exists;
    with ``stdout``, that was the whole standard output. Returns the line."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    for word in words:
        assert word in lines[0], (word, lines[0])
    if stdout is not None:
        assert result.stdout == stdout
    for path in absent:  # (lexists: a dangling link counts; a name too long to exist does not)
        assert not os.path.lexists(path), f"{path} was left behind"
    if unchanged is not None:
        assert snapshot(unchanged.folder) == unchanged, "a refused command changed its folder"
    return lines[0]


# ---------------------------------------------------------------------------------- running it

_SERVER_SCRIPT = Path(__file__).with_name("bumptool_forkserver.py")
EXEC_SWITCH = "BUMPTOOL_TEST_EXEC"
# Variables that act when an interpreter starts or a library is imported (the fork server's
# children inherit what they did when the server started): a request that changes one runs on a
# fresh interpreter. The server adds the names its imports read (its "env_read").
_START_PREFIXES = ("PYTHON", "LD_", "PYOPENGL_", "OPENBLAS", "GOTO", "OMP_", "MKL_", "NPY_", "NUMPY_", "LC_",
                   "MALLOC_", "GLIBC_")
_START_NAMES = frozenset({"LANG"})
_BASE_ENV = dict(os.environ)  # as the tests were collected, before any test changed it


def _cli_command(args: Iterable[str | os.PathLike]) -> list[str]:
    return [sys.executable, "-m", "bumptool", *map(os.fspath, args)]


def _acts_at_start(name: str) -> bool:
    return name.startswith(_START_PREFIXES) or name in _START_NAMES


def _value(env: Mapping[str, str], name: str) -> str | None:
    value = env.get(name)
    return None if value == "" and name.startswith("PYTHON") else value  # "" counts as unset there


class _ForkServer:
    """One tests/bumptool_forkserver.py process for this test process, started on first use."""

    def __init__(self, flavour: str = "cli", env: Mapping[str, str] | None = None) -> None:
        self.folder = tempfile.mkdtemp(prefix="bumptool-fork-")
        self.path = os.path.join(self.folder, "socket")
        self.env = _BASE_ENV if env is None else dict(env)
        self.owner = os.getpid()
        self.process = subprocess.Popen([sys.executable, str(_SERVER_SCRIPT), self.path, flavour],
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=self.env)
        hello = json.loads(self.process.stdout.readline() or b"null")  # type: ignore[union-attr]
        if not isinstance(hello, dict):
            self.close()
            raise RuntimeError("the fork server did not start")
        self.env_read = frozenset(hello["env_read"])

    def serves(self, env: Mapping[str, str]) -> bool:
        """Whether a run with ``env`` behaves as it would on a fresh interpreter."""
        if self.process.poll() is not None or "*" in self.env_read:
            return False
        if any(part and not os.path.isabs(part) for part in env.get("PYTHONPATH", "").split(os.pathsep)):
            return False  # resolved against the server's working directory, not the run's
        names = {name for name in {*env, *self.env} if _acts_at_start(name)} | self.env_read
        return all(_value(env, name) == _value(self.env, name) for name in names)

    def close(self) -> None:
        if os.getpid() != self.owner:  # a forked copy of the test process: the server is not its own
            return
        if self.process.poll() is None:
            self.process.stdin.close()  # type: ignore[union-attr]  # end of file: the server stops
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.process.stdout.close()  # type: ignore[union-attr]
        shutil.rmtree(self.folder, ignore_errors=True)


_servers: dict[str, list[_ForkServer]] = {}  # flavour -> this process's servers, oldest first
_failed: set[tuple] = set()  # (flavour, start environment) whose server would not start
_asked: dict[tuple, int] = {}  # (flavour, start environment) -> runs that found no server for it
_MAX_SERVERS = 6  # per flavour; a new one beyond that replaces the oldest
forked_cpu = [0.0]  # user+system seconds of the forked runs so far (benchmarks/suite_cost.py reads it)


def _start_environment(env: Mapping[str, str]) -> tuple:
    return tuple(sorted((name, _value(env, name)) for name in env if _acts_at_start(name) and _value(env, name) is not None))


def _fork_server(flavour: str, env: Mapping[str, str], insist: bool = False) -> _ForkServer | None:
    """This process's server of ``flavour`` that can run a command with ``env``, or None.

    The first "cli" server starts with the tests' environment; the first "view" one with the
    first viewer run's (the display it names is read at import). A run whose start environment
    (PYTHONPATH, PYTHONWARNINGS, ...) no server has goes afresh the first time; the second run
    with that environment starts a server of its own, started with it, which serves the rest
    (``insist``: the first already)."""
    servers = _servers.setdefault(flavour, [])
    for server in servers:
        if server.serves(env):
            return server
    key = (flavour, _start_environment(env))
    if key in _failed:
        return None
    _asked[key] = _asked.get(key, 0) + 1
    if servers and _asked[key] < 2 and not insist:
        return None
    try:
        server = _ForkServer(flavour, env if servers or flavour == "view" else None)
    except (OSError, RuntimeError, ValueError):
        _failed.add(key)
        return None
    atexit.register(server.close)
    servers.append(server)
    if len(servers) > _MAX_SERVERS:
        servers.pop(0).close()
    return server if server.serves(env) else None


def _decode(data: bytes) -> str:
    """Bytes as subprocess's text mode gives them: the locale's encoding, universal newlines."""
    return data.decode(locale.getpreferredencoding(False)).replace("\r\n", "\n").replace("\r", "\n")


def _read_line(conn: socket.socket, pending: bytearray, deadline: float | None) -> dict | None:
    """The server's next JSON line (None at end of file); ``pending`` holds what came after it."""
    while b"\n" not in pending:
        conn.settimeout(None if deadline is None else max(deadline - time.monotonic(), 0.001))
        chunk = conn.recv(4096)
        if not chunk:
            return None
        pending += chunk
    line, _, rest = bytes(pending).partition(b"\n")
    pending[:] = rest
    return json.loads(line)


def _run_forked(server: _ForkServer, args: list[str], cwd: str, env: dict[str, str], timeout: float | None,
                input: str | None, rlimits: Mapping[int, int]) -> subprocess.CompletedProcess | None:
    """The run on the fork server; None when the server took no request (run it the plain way)."""
    command = _cli_command(args)
    umask = os.umask(0o22)
    os.umask(umask)
    request = json.dumps({"argv": command[3:], "cwd": cwd, "env": env, "umask": umask,
                          "rlimits": [[which, limit] for which, limit in rlimits.items()]}).encode()
    with (tempfile.TemporaryFile() if input is not None else open(os.devnull, "rb")) as stdin, \
            tempfile.TemporaryFile() as stdout, tempfile.TemporaryFile() as stderr, \
            socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as conn:
        if input is not None:
            stdin.write(input.encode(locale.getpreferredencoding(False)))
            stdin.seek(0)
        deadline = None if timeout is None else time.monotonic() + timeout
        try:
            conn.connect(server.path)
            socket.send_fds(conn, [struct.pack(">I", len(request)) + request],
                            [stdin.fileno(), stdout.fileno(), stderr.fileno()])
            pending = bytearray()
            started = _read_line(conn, pending, deadline)
        except TimeoutError:  # the server never started it: a stuck server fails the test, not hangs it
            raise subprocess.TimeoutExpired(command, timeout) from None
        except OSError:
            return None
        if started is None:
            return None
        try:
            ended = _read_line(conn, pending, deadline)
        except TimeoutError:
            try:
                os.killpg(started["pid"], signal.SIGKILL)  # its session: the command and what it started
            except ProcessLookupError:
                pass
            _read_line(conn, pending, None)
            stdout.seek(0)
            stderr.seek(0)
            raise subprocess.TimeoutExpired(command, timeout, output=stdout.read(), stderr=stderr.read()) from None
        if ended is None:
            raise RuntimeError(f"the fork server ended during {command}")
        stdout.seek(0)
        stderr.seek(0)
        forked_cpu[0] += ended["cpu"]
        return subprocess.CompletedProcess(command, ended["returncode"], _decode(stdout.read()), _decode(stderr.read()))


def run_bumptool(args: Iterable[str | os.PathLike], *, cwd: str | os.PathLike | None = None,
                 env: Mapping[str, str] | None = None, timeout: float | None = 300,
                 input: str | None = None, fork: bool | None = None, flavour: str = "cli",
                 rlimits: Mapping[int, int] | None = None) -> subprocess.CompletedProcess:
    """``python -m bumptool ARGS`` in ``cwd`` with ``env`` (default: this process's), output
    captured as text, stdin ``input`` or empty; like ``subprocess.run(..., capture_output=True,
    text=True, timeout=timeout)``, raising subprocess.TimeoutExpired after killing the command.

    The run is forked from this test process's fork server (tests/bumptool_forkserver.py), which
    has imported bumptool already: a separate process with its own exit code, file descriptors,
    signal handlers, working directory and environment, minus the interpreter's start. It runs
    on a fresh interpreter instead when ``env`` changes a variable that acts at start or import
    (PYTHONPATH and the other PYTHON* ones, LD_*, PYOPENGL_*, OpenBLAS/OpenMP/MKL, the locale,
    those the server's imports read), and always with BUMPTOOL_TEST_EXEC=1 in the tests'
    environment (``BUMPTOOL_TEST_EXEC=1 make test``: the whole suite the old way, to compare).
    ``fork=True`` insists on the fork server (RuntimeError when it cannot take the run),
    ``fork=False`` runs a fresh interpreter: for tests that compare the two. ``flavour="view"``:
    a `view` run, on a server that has imported the viewer too (one per display). ``rlimits``:
    {resource.RLIMIT_*: limit}, set (soft and hard) in the command's process before it starts."""
    env = dict(os.environ if env is None else env)
    cwd = os.fspath(os.getcwd() if cwd is None else cwd)
    args = [os.fspath(arg) for arg in args]
    if fork or (fork is None and os.environ.get(EXEC_SWITCH) != "1"):
        server = _fork_server(flavour, env, insist=bool(fork))
        if server is not None and server.serves(env):
            result = _run_forked(server, args, os.path.abspath(cwd), env, timeout, input, rlimits or {})
            if result is not None:
                return result
        if fork:
            raise RuntimeError(f"the fork server cannot run bumptool {args} with this environment")

    def limit() -> None:
        for which, value in (rlimits or {}).items():
            resource.setrlimit(which, (value, value))

    return subprocess.run(_cli_command(args), cwd=cwd, env=env, input=input, capture_output=True, text=True,
                          timeout=timeout, stdin=None if input is not None else subprocess.DEVNULL,
                          preexec_fn=limit if rlimits else None)
