"""Load technique plugins from the ``bumptool`` entry-point group, each one on its own.

Every entry point is imported in its own ``try`` and every plugin's ``register_techniques`` is
called separately (not as one pluggy hook call, which aborts on the first exception), so one
broken plugin cannot stop the others. Each registration is validated; failures are recorded on
the plugin's :class:`PluginRecord` with the error and ``file:line`` where known.

Isolation (what a plugin cannot do to the host while it loads):

- Any exception is the plugin's failure, ``BaseException`` included: ``sys.exit()``,
  ``sys.exit(5)`` and a ``KeyboardInterrupt`` raised by plugin code mark the plugin failed. A
  real Ctrl-C still stops bumptool: imports and hooks run on a worker thread (one for all
  plugins; a fresh one after a timeout), and a SIGINT is always delivered to the main thread,
  which is only waiting.
- Import and registration are bounded in time: a plugin that has not finished after
  ``BUMPTOOL_PLUGIN_TIMEOUT`` seconds (default 10) is marked failed with the file:line it is
  stuck at, and bumptool goes on without it. Python cannot kill a thread: the abandoned import
  keeps running in its daemon thread until the process exits (its output still goes to stderr,
  and anything it registers later is refused). A plugin stuck in C code that holds the GIL, or
  one calling ``os._exit``, can still stop the process; no in-process loader can prevent that.
- Output a plugin prints on ``sys.stdout`` while it loads goes to stderr (Python ``print`` and,
  through file descriptor 1, C code and ``os.write``), so ``--json`` output stays clean.
- Built-ins (the ``bumptool`` distribution's own entry points) load first, so they win a
  technique-name clash and the clash is recorded on the newcomer. An entry point named like one
  of another distribution is registered as ``DISTRIBUTION:NAME``, so both stay loaded and each
  can be allowed or blocked on its own.

Environment switches (datasette / llm style):

- ``BUMPTOOL_PLUGINS``: comma-separated allowlist of plugin (entry point), ``DIST:NAME`` or
  distribution names; set but empty loads none.
- ``BUMPTOOL_BLOCK_PLUGINS``: comma-separated names never to load.
- ``BUMPTOOL_STRICT_PLUGINS=1``: any plugin failure (import, hook, validation, timeout, and a
  shader that does not compile) fails the command with a :class:`PluginError` (exit 2) naming
  the plugin and the location; the original exception is chained (``--debug`` shows it).
- ``BUMPTOOL_PLUGIN_PATH``: module files or package folders to load as plugins without
  packaging (``os.pathsep``-separated; the CLI's ``--plugin PATH`` adds to it).
- ``BUMPTOOL_PLUGIN_TIMEOUT``: seconds each plugin's import, and each hook call, may take.
"""

from __future__ import annotations

import importlib.util
import inspect
import math
import os
import queue
import sys
import threading
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Literal

import pluggy

from bumptool import PLUGIN_API, interrupts
from bumptool.errors import BumptoolError, InputError
from bumptool.render import hookspecs
from bumptool.render.technique import Technique, TechniqueError

GROUP = "bumptool"
HOST_DISTRIBUTION = "bumptool"
DEFAULT_TIMEOUT = 10.0
PATH_ENV = "BUMPTOOL_PLUGIN_PATH"
TIMEOUT_ENV = "BUMPTOOL_PLUGIN_TIMEOUT"

_HOST_FILES = (
    str(Path(__file__).resolve()),
    str(Path(threading.__file__).resolve()),
    str(Path(pluggy.__file__).resolve().parent),
    str(Path(metadata.__file__).resolve().parent),
    str(Path(importlib.util.__file__).resolve().parent),
)


# Where a plugin failed, as PluginFailure.phase and the JSON show it: while it loaded (its import,
# pluggy's registration, calling its hook, validating what it registered, any of those running
# past the timeout) or when a technique it registered was compiled (its shaders, or the OpenGL
# version it needs).
LoadPhase = Literal["import", "register", "validate", "timeout"]
CompilePhase = Literal["compile", "gl_version"]
FailurePhase = Literal[LoadPhase, CompilePhase]


class PluginError(BumptoolError):
    """Strict mode: a plugin failed; names the plugin, the phase and the location (exit 2)."""


@dataclass
class PluginFailure:
    """One recorded plugin problem."""

    phase: FailurePhase
    message: str
    location: str | None = None  # "file:line" where known
    technique: str | None = None

    def describe(self) -> str:
        return f"{self.location}: {self.message}" if self.location else self.message

    def to_dict(self) -> dict:
        return {
            "phase": self.phase,
            "message": self.message,
            "location": self.location,
            "technique": self.technique,
        }


@dataclass
class PluginRecord:
    """What is known about one plugin: where it came from, what it registered, how it went."""

    name: str
    module: str
    distribution: str | None = None
    version: str | None = None
    hooks: list[str] = field(default_factory=list)
    techniques: list[str] = field(default_factory=list)
    status: str = "ok"  # "ok" | "failed" | "disabled"
    errors: list[PluginFailure] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    disabled_by: str | None = None  # the environment variable that disabled it
    entry_point: str | None = None  # the entry point's own name (``name`` may be DIST:NAME)
    abandoned: bool = False  # its import or hook did not finish in time

    def fail(self, failure: PluginFailure) -> None:
        self.errors.append(failure)
        self.status = "failed"

    @property
    def error(self) -> str | None:
        return self.errors[0].describe() if self.errors else None

    @property
    def origin(self) -> str:
        """``'name' (distribution version)`` for messages."""
        if self.distribution:
            return f"plugin {self.name!r} ({self.distribution} {self.version or ''})".replace(" )", ")")
        return f"plugin {self.name!r} ({self.module})"

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "module": self.module,
            "distribution": self.distribution,
            "version": self.version,
            "hooks": list(self.hooks),
            "techniques": list(self.techniques),
            "status": self.status,
            "disabled_by": self.disabled_by,
            "error": self.error,
            "errors": [e.to_dict() for e in self.errors],
            "warnings": list(self.warnings),
            "technique_errors": {e.technique: e.describe() for e in self.errors if e.technique},
        }


def _one_line(message: str) -> str:
    from bumptool.render.commands import one_line  # the one home of "a log on one line"

    return one_line(message)


def _strict() -> bool:
    return os.environ.get("BUMPTOOL_STRICT_PLUGINS", "").strip() not in ("", "0", "false", "no")


def strict_error(record: PluginRecord, failure: PluginFailure) -> PluginError:
    """The one-line strict-mode error for ``failure`` of ``record``."""
    what = f" technique {failure.technique!r}:" if failure.technique else ""
    where = f" at {failure.location}" if failure.location else ""
    message = _one_line(failure.message) or failure.phase
    return PluginError(
        f"{record.origin}:{what} {failure.phase} failed{where}: {message} (BUMPTOOL_STRICT_PLUGINS is set)"
    )


class TechniqueRegistry:
    """The techniques every plugin registered, and a record per plugin."""

    def __init__(self, strict: bool = False) -> None:
        self.plugins: list[PluginRecord] = []
        self.techniques: dict[str, Technique] = {}
        self.strict = strict

    def names(self) -> list[str]:
        """Technique names in listing order (``Technique.order``, then name)."""
        return [t.name for t in sorted(self.techniques.values(), key=lambda t: (t.order, t.name))]

    def get(self, name: str) -> Technique:
        try:
            return self.techniques[name]
        except KeyError:
            raise InputError(self.explain(name)) from None

    def explain(self, name: str) -> str:
        """Why ``name`` is not a registered technique: which plugin failed, what and where, or
        which plugin is disabled and by what; else the known names."""
        for record in self.plugins:
            for failure in record.errors:
                if failure.technique == name and name not in self.techniques:
                    return f"technique {name!r} is unavailable: {record.origin} failed ({failure.phase}) at {failure.location or '?'}: {_one_line(failure.message)}"
        for record in self.plugins:
            if name in (record.name, record.entry_point) and not record.techniques:
                if record.status == "disabled":
                    return f"technique {name!r} is unavailable: {record.origin} is disabled by {record.disabled_by}"
                if record.errors:
                    failure = record.errors[0]
                    return f"technique {name!r} is unavailable: {record.origin} failed to load ({failure.phase}) at {failure.location or '?'}: {_one_line(failure.message)}"
        known = ", ".join(self.names()) or "none loaded"
        return f"unknown technique {name!r} (known: {known})"

    def unavailable(self) -> list[tuple[str, str]]:
        """(name, reason) for every technique or plugin that failed before registering a
        technique: validation failures by technique name, failed imports/hooks by plugin name."""
        result = []
        for record in self.plugins:
            named = [f for f in record.errors if f.technique and f.technique not in self.techniques]
            for failure in named:
                result.append((failure.technique, f"{record.origin}: {failure.phase} failed: {failure.describe()}"))
            if record.status == "failed" and not record.techniques and not named:
                failure = record.errors[0]
                result.append((record.name, f"{record.origin}: {failure.phase} failed: {failure.describe()}"))
        return result

    def __contains__(self, name: object) -> bool:
        return name in self.techniques

    def __iter__(self):
        return iter([self.techniques[name] for name in self.names()])

    def plugin_for(self, technique: str) -> PluginRecord | None:
        for record in self.plugins:
            if technique in record.techniques:
                return record
        return None

    def mark_failed(self, technique: str, message: str, location: str | None, phase: CompilePhase = "compile") -> None:
        """Record a technique failure found later (e.g. a shader compile error) on its plugin.
        In strict mode this raises :class:`PluginError`."""
        record = self.plugin_for(technique)
        if record is None:
            return
        failure = PluginFailure(phase, message, location, technique)
        if not any(e.technique == technique and e.phase == phase for e in record.errors):
            record.fail(failure)
        if self.strict:
            raise strict_error(record, failure)

    def to_list(self) -> list[dict]:
        return [record.to_dict() for record in self.plugins]


def _names_from_env(variable: str) -> set[str] | None:
    value = os.environ.get(variable)
    if value is None:
        return None
    return {part.strip() for part in value.split(",") if part.strip()}


def _is_host(filename: str) -> bool:
    if not filename or filename.startswith("<frozen"):
        return True
    return str(Path(filename).resolve()).startswith(_HOST_FILES)


def _location_from_frames(frames: traceback.StackSummary) -> str | None:
    for frame in reversed(frames):
        if not _is_host(frame.filename):
            return f"{frame.filename}:{frame.lineno}"
    if frames:
        return f"{frames[-1].filename}:{frames[-1].lineno}"
    return None


def _location_from_exception(error: BaseException) -> str | None:
    if isinstance(error, SyntaxError) and error.filename:
        return f"{error.filename}:{error.lineno}"
    return _location_from_frames(traceback.extract_tb(error.__traceback__))


def _message(error: BaseException) -> str:
    if isinstance(error, SystemExit):
        return f"SystemExit: the plugin called sys.exit({'' if error.code is None else repr(error.code)})"
    if isinstance(error, KeyboardInterrupt):
        return "KeyboardInterrupt raised by the plugin (not by the user)"
    return f"{type(error).__name__}: {error}"


def plugin_timeout() -> float:
    """``BUMPTOOL_PLUGIN_TIMEOUT`` in seconds (default 10); InputError when not a positive number."""
    text = os.environ.get(TIMEOUT_ENV, "").strip()
    if not text:
        return DEFAULT_TIMEOUT
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"{TIMEOUT_ENV}={text!r}: expected a positive number of seconds")
    return value


Distributed = tuple[metadata.EntryPoint, "str | None", "str | None"]  # entry, distribution, version


def _entry_points() -> list[Distributed]:
    """The group's entry points (duplicates dropped) with their distribution's name and version,
    built-ins first."""
    seen: set[tuple[str, str]] = set()
    result = []
    for entry in metadata.entry_points().select(group=GROUP):
        key = (entry.name, entry.value)
        if key in seen:
            continue
        seen.add(key)
        result.append((entry, *_distribution(entry)))
    # A fixed order so name clashes resolve the same way whatever sys.path looks like: the
    # built-ins first (they win every clash), then by distribution and entry point name.
    return sorted(result, key=lambda e: (0 if e[1] == HOST_DISTRIBUTION else 1, e[1] or "", e[0].name))


def _distribution(entry: metadata.EntryPoint) -> tuple[str | None, str | None]:
    """(name, version) of the entry point's distribution (parses its METADATA: call once)."""
    dist = getattr(entry, "dist", None)
    if dist is None:
        return None, None
    return dist.metadata["Name"], dist.version


def _caller_location() -> str | None:
    """file:line of the plugin code that called ``register`` (the frame above the callback)."""
    frame = inspect.currentframe()
    try:
        caller = frame.f_back.f_back if frame and frame.f_back else None
        if caller is None:
            return None
        return f"{caller.f_code.co_filename}:{caller.f_lineno}"
    finally:
        del frame


class _PluginStdout:
    """``sys.stdout`` while plugins load: plugin threads write to stderr, others to stdout."""

    def __init__(self, stdout, stderr) -> None:
        self.stdout = stdout
        self.stderr = stderr
        self.threads: set[threading.Thread] = set()

    def _target(self):
        return self.stderr if threading.current_thread() in self.threads else self.stdout

    def write(self, text: str) -> int:
        return self._target().write(text)

    def flush(self) -> None:
        self._target().flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._target(), name)


class _Worker:
    """A daemon thread running plugin code (imports, hooks) one job at a time."""

    def __init__(self, router: _PluginStdout) -> None:
        self.router = router
        self.jobs: queue.SimpleQueue = queue.SimpleQueue()
        self.thread = threading.Thread(target=self._run, name="bumptool-plugin-loader", daemon=True)
        router.threads.add(self.thread)
        self.thread.start()

    def _run(self) -> None:
        while True:
            job = self.jobs.get()
            if job is None:
                return
            function, done, box = job
            try:
                box["value"] = function()
            except BaseException as error:  # noqa: BLE001 - sys.exit, KeyboardInterrupt: the plugin's
                box["error"] = error
            done.set()

    def submit(self, function: Callable[[], Any]) -> tuple[threading.Event, dict[str, Any]]:
        done, box = threading.Event(), {}
        self.jobs.put((function, done, box))
        return done, box

    def stop(self) -> None:
        """End the thread once its current job (normally none) is done. A thread still busy
        (the load was interrupted) keeps its stdout routing and is left to the process exit."""
        self.jobs.put(None)
        self.thread.join(0.5)
        if not self.thread.is_alive():
            self.router.threads.discard(self.thread)


class _Stop(BaseException):
    """Raised out of ``register`` in strict mode to end the plugin's hook at once."""


class _Abandoned(BaseException):
    """Raised out of ``register`` in a plugin thread the host has given up on."""


class _Loader:
    def __init__(self, registry: TechniqueRegistry, strict: bool, timeout: float, router: _PluginStdout) -> None:
        self.registry = registry
        self.strict = strict
        self.timeout = timeout
        self.router = router
        self.lock = threading.Lock()  # registry changes vs. abandoning a plugin thread
        self.worker: _Worker | None = None
        self.manager = pluggy.PluginManager(GROUP)
        self.manager.add_hookspecs(hookspecs)

    def fail(self, record: PluginRecord, failure: PluginFailure, error: BaseException | None = None) -> None:
        record.fail(failure)
        if self.strict:
            raise strict_error(record, failure) from error

    def bounded(self, record: PluginRecord, phase: LoadPhase, function: Callable[[], Any]) -> tuple[bool, Any]:
        """Run ``function`` (plugin code) on the worker thread for at most the timeout.

        (True, result) when it returned; (False, None) when it raised (any BaseException) or
        did not finish, with the failure recorded on ``record``. A worker that did not finish
        is abandoned (it is a daemon thread) and the next call starts a fresh one."""
        if self.worker is None:
            self.worker = _Worker(self.router)
        done, box = self.worker.submit(function)
        if not any(done.wait(piece) for piece in interrupts.slices(self.timeout)):  # a Ctrl-C ends it at once
            thread, self.worker = self.worker.thread, None
            with self.lock:  # register() checks this under the lock: nothing more gets in
                record.abandoned = True
                for name in record.techniques:  # what it registered before it hung goes too
                    if self.registry.techniques.get(name) is not None and self.registry.techniques[name].plugin == record.name:
                        del self.registry.techniques[name]
                record.techniques.clear()
            frame = sys._current_frames().get(thread.ident)
            location = _location_from_frames(traceback.extract_stack(frame)) if frame is not None else None
            self.fail(
                record,
                PluginFailure(
                    "timeout",
                    f"{phase} did not finish within {self.timeout:g} s ({TIMEOUT_ENV}); abandoned, "
                    "bumptool continues without this plugin",
                    location,
                ),
            )
            return False, None
        if "error" in box:
            error = box["error"]
            if isinstance(error, _Stop):
                raise error.args[0]
            self.fail(record, PluginFailure(phase, _message(error), _location_from_exception(error)), error)
            return False, None
        return True, box.get("value")

    def close(self) -> None:
        """Stop the (healthy) worker thread; abandoned ones keep their stdout routing."""
        if self.worker is not None:
            self.worker.stop()
            self.worker = None

    def add(self, record: PluginRecord, load: Callable[[], Any]) -> None:
        """Import the plugin with ``load()``, register it with pluggy and call its hooks on their own."""
        self.registry.plugins.append(record)
        ok, plugin = self.bounded(record, "import", load)
        if not ok:
            return
        try:
            self.manager.register(plugin, name=record.name)
        except Exception as error:  # noqa: BLE001 - PluginValidationError, ValueError
            self.fail(record, PluginFailure("register", _message(error), _location_from_exception(error)), error)
            return
        impls = [
            impl
            for impl in self.manager.hook.register_techniques.get_hookimpls()
            if impl.plugin_name == record.name
        ]
        record.hooks = ["register_techniques"] if impls else []
        for impl in impls:
            arguments = {"register": self._register_callback(record)}
            self.bounded(record, "register", lambda impl=impl, a=arguments: impl.function(*[a[n] for n in impl.argnames]))
            if record.abandoned:
                return

    def _register_callback(self, record: PluginRecord) -> Callable[[Technique], None]:
        def register(technique: Technique) -> None:
            location = _caller_location()
            try:
                if not isinstance(technique, Technique):
                    raise TechniqueError(
                        f"register() needs a bumptool Technique, got {type(technique).__name__}"
                    )
                technique.validate()
                with self.lock:
                    if record.abandoned:  # the host gave up on this thread: nothing more from it
                        raise _Abandoned()
                    if technique.name in self.registry.techniques:
                        owner = self.registry.plugin_for(technique.name)
                        by = owner.origin if owner is not None else repr(self.registry.techniques[technique.name].plugin)
                        raise TechniqueError(f"technique {technique.name!r} is already registered by {by}")
                    self._accept(record, technique)
            except TechniqueError as error:
                name = getattr(technique, "name", None)
                failure = PluginFailure("validate", str(error), location, name if isinstance(name, str) else None)
                record.fail(failure)
                if self.strict:
                    stop = strict_error(record, failure)
                    stop.__cause__ = error
                    raise _Stop(stop) from None
                return

        return register

    def _accept(self, record: PluginRecord, technique: Technique) -> None:
        wanted = technique.plugin_api
        if wanted is not None and wanted != PLUGIN_API:
            record.warnings.append(
                f"technique {technique.name!r} was written for plugin API {wanted}; "
                f"this bumptool has plugin API {PLUGIN_API}"
            )
        technique.plugin = record.name
        self.registry.techniques[technique.name] = technique
        record.techniques.append(technique.name)


_EXTRA_PATHS: list[Path] = []


def add_plugin_paths(paths: Iterable[str | Path]) -> None:
    """Add module files or package folders to load as plugins (the CLI's ``--plugin PATH``)."""
    _EXTRA_PATHS.extend(Path(p) for p in paths)


def plugin_paths() -> list[Path]:
    """``BUMPTOOL_PLUGIN_PATH`` entries, then those given to :func:`add_plugin_paths`."""
    text = os.environ.get(PATH_ENV, "")
    return [Path(part) for part in text.split(os.pathsep) if part.strip()] + list(_EXTRA_PATHS)


def _path_loader(path: Path) -> tuple[str, Callable[[], Any]]:
    """(module name, import function) for a plugin module file or package folder;
    InputError naming the path when it is neither."""
    if path.is_dir():
        init = path / "__init__.py"
        if not init.is_file():
            raise InputError(f"{path}: a plugin folder needs an __init__.py")
        name, file, locations = path.resolve().name, init, [str(path.resolve())]
    elif path.is_file() and path.suffix == ".py":
        name, file, locations = path.stem, path, None
    elif not path.exists():
        raise InputError(f"{path}: no such plugin file or folder")
    else:
        raise InputError(f"{path}: a plugin must be a .py module file or a package folder")
    if not name.isidentifier():
        raise InputError(f"{path}: {name!r} is not a valid Python module name")

    def load() -> Any:
        if name in sys.modules:
            existing = getattr(sys.modules[name], "__file__", None)
            if existing and Path(existing).resolve() == Path(file).resolve():
                return sys.modules[name]
        spec = importlib.util.spec_from_file_location(name, file, submodule_search_locations=locations)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            sys.modules.pop(name, None)
            raise
        return module

    return name, load


def load_plugins(
    *,
    entry_points: Iterable[metadata.EntryPoint] | None = None,
    extra: Iterable[tuple[str, Any]] = (),
    paths: Iterable[str | Path] | None = None,
    strict: bool | None = None,
    timeout: float | None = None,
) -> TechniqueRegistry:
    """Load every plugin of the ``bumptool`` entry-point group, then the module files or
    folders in ``paths`` (default :func:`plugin_paths`), then ``extra`` (name, object) pairs.

    Honours ``BUMPTOOL_PLUGINS``, ``BUMPTOOL_BLOCK_PLUGINS``, ``BUMPTOOL_STRICT_PLUGINS`` and
    ``BUMPTOOL_PLUGIN_TIMEOUT``. Never raises for a plugin's fault unless strict (then
    :class:`PluginError`); a real Ctrl-C propagates as KeyboardInterrupt.
    """
    strict = _strict() if strict is None else strict
    timeout = plugin_timeout() if timeout is None else timeout
    allow = _names_from_env("BUMPTOOL_PLUGINS")
    block = _names_from_env("BUMPTOOL_BLOCK_PLUGINS") or set()
    registry = TechniqueRegistry(strict=strict)
    router = _PluginStdout(sys.stdout, sys.stderr)
    loader = _Loader(registry, strict, timeout, router)
    path_plugins = [(path, *_path_loader(path)) for path in (plugin_paths() if paths is None else map(Path, paths))]
    restore_fd = _stdout_fd_to_stderr()
    sys.stdout = router
    try:
        taken: dict[str, str | None] = {}
        given = None if entry_points is None else [(entry, *_distribution(entry)) for entry in entry_points]
        for entry, dist_name, version in _entry_points() if given is None else given:
            name = entry.name
            warnings = []
            if name in taken and taken[name] != dist_name:
                name = f"{dist_name}:{entry.name}"
                warnings.append(
                    f"entry point name {entry.name!r} is also used by {taken[entry.name] or 'another plugin'}; "
                    f"this plugin is named {name!r}"
                )
            taken.setdefault(entry.name, dist_name)
            record = PluginRecord(
                name=name, module=entry.value, distribution=dist_name, version=version,
                warnings=warnings, entry_point=entry.name,
            )
            names = {name, dist_name, f"{dist_name}:{entry.name}"} - {None}
            if name == entry.name:
                names.add(entry.name)
            if _disable(record, names, allow, block):
                registry.plugins.append(record)
                continue
            loader.add(record, entry.load)
        for path, name, load in path_plugins:
            record = PluginRecord(name=name, module=str(path), entry_point=name)
            if _disable(record, {name, str(path)}, allow, block):
                registry.plugins.append(record)
                continue
            loader.add(record, load)
        for name, plugin in extra:
            loader.add(PluginRecord(name=name, module=getattr(plugin, "__name__", repr(plugin))), lambda p=plugin: p)
    finally:
        loader.close()
        if sys.stdout is router:
            # An abandoned plugin thread may still print: keep routing it to stderr.
            sys.stdout = router if router.threads else router.stdout
        restore_fd()
    return registry


def _stdout_fd_to_stderr() -> Callable[[], None]:
    """Point file descriptor 1 at stderr while plugins load (output from C code or ``os.write``);
    returns the function that restores it. A no-op when either descriptor is unusable."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
    except (OSError, ValueError, AttributeError):
        return lambda: None

    def restore() -> None:
        os.dup2(saved, 1)
        os.close(saved)

    return restore


def _disable(record: PluginRecord, names: set[str], allow: set[str] | None, block: set[str]) -> bool:
    if allow is not None and not names & allow:
        record.status, record.disabled_by = "disabled", "BUMPTOOL_PLUGINS"
    elif names & block:
        record.status, record.disabled_by = "disabled", "BUMPTOOL_BLOCK_PLUGINS"
    return record.status == "disabled"


_DEFAULT: TechniqueRegistry | None = None


def default_registry(reload: bool = False) -> TechniqueRegistry:
    """The process-wide registry, loaded on first use."""
    global _DEFAULT
    if _DEFAULT is None or reload:
        _DEFAULT = load_plugins()
    return _DEFAULT


__all__ = [
    "DEFAULT_TIMEOUT",
    "GROUP",
    "PluginError",
    "PluginFailure",
    "PluginRecord",
    "TechniqueRegistry",
    "add_plugin_paths",
    "default_registry",
    "load_plugins",
    "plugin_paths",
    "plugin_timeout",
]
