"""Load technique plugins from the ``bumptool`` entry-point group, each one on its own.

Every entry point is imported in its own ``try`` and every plugin's ``register_techniques`` is
called separately (not as one pluggy hook call, which aborts on the first exception), so one
broken plugin cannot stop the others. Each registration is validated; failures are recorded on
the plugin's :class:`PluginRecord` with the error and ``file:line`` where known.

Environment switches (datasette / llm style):

- ``BUMPTOOL_PLUGINS``: comma-separated allowlist of plugin (entry point) or distribution
  names; set but empty loads none.
- ``BUMPTOOL_BLOCK_PLUGINS``: comma-separated names never to load.
- ``BUMPTOOL_STRICT_PLUGINS=1``: re-raise the first plugin error (for plugin authors and CI).
"""

from __future__ import annotations

import inspect
import os
import traceback
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import pluggy

from bumptool.errors import InputError
from bumptool.render import hookspecs
from bumptool.render.technique import Technique, TechniqueError

GROUP = "bumptool"

_HOST_FILES = (
    str(Path(__file__).resolve()),
    str(Path(pluggy.__file__).resolve().parent),
    str(Path(metadata.__file__).resolve().parent),
)


@dataclass
class PluginFailure:
    """One recorded plugin problem."""

    phase: str  # "import" | "register" | "validate" | "compile"
    message: str
    location: str | None = None  # "file:line" where known
    technique: str | None = None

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

    def fail(self, failure: PluginFailure) -> None:
        self.errors.append(failure)
        self.status = "failed"

    @property
    def error(self) -> str | None:
        if not self.errors:
            return None
        first = self.errors[0]
        return f"{first.location}: {first.message}" if first.location else first.message

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "module": self.module,
            "distribution": self.distribution,
            "version": self.version,
            "hooks": list(self.hooks),
            "techniques": list(self.techniques),
            "status": self.status,
            "error": self.error,
            "errors": [e.to_dict() for e in self.errors],
            "technique_errors": {
                e.technique: (f"{e.location}: {e.message}" if e.location else e.message)
                for e in self.errors
                if e.technique and e.technique in self.techniques
            },
        }


class TechniqueRegistry:
    """The techniques every plugin registered, and a record per plugin."""

    def __init__(self) -> None:
        self.plugins: list[PluginRecord] = []
        self.techniques: dict[str, Technique] = {}

    def names(self) -> list[str]:
        """Technique names in listing order (``Technique.order``, then name)."""
        return [t.name for t in sorted(self.techniques.values(), key=lambda t: (t.order, t.name))]

    def get(self, name: str) -> Technique:
        try:
            return self.techniques[name]
        except KeyError:
            known = ", ".join(self.techniques) or "none loaded"
            raise InputError(f"unknown technique {name!r} (known: {known})") from None

    def __contains__(self, name: object) -> bool:
        return name in self.techniques

    def __iter__(self):
        return iter([self.techniques[name] for name in self.names()])

    def plugin_for(self, technique: str) -> PluginRecord | None:
        for record in self.plugins:
            if technique in record.techniques:
                return record
        return None

    def mark_failed(self, technique: str, message: str, location: str | None, phase: str = "compile") -> None:
        """Record a technique failure found later (e.g. a shader compile error) on its plugin."""
        record = self.plugin_for(technique)
        if record is not None and not any(
            e.technique == technique and e.phase == phase for e in record.errors
        ):
            record.fail(PluginFailure(phase, message, location, technique))

    def to_list(self) -> list[dict]:
        return [record.to_dict() for record in self.plugins]


def _names_from_env(variable: str) -> set[str] | None:
    value = os.environ.get(variable)
    if value is None:
        return None
    return {part.strip() for part in value.split(",") if part.strip()}


def _location_from_exception(error: BaseException) -> str | None:
    if isinstance(error, SyntaxError) and error.filename:
        return f"{error.filename}:{error.lineno}"
    frames = traceback.extract_tb(error.__traceback__)
    for frame in reversed(frames):
        filename = str(Path(frame.filename).resolve()) if frame.filename else ""
        if filename.startswith("<frozen") or filename.startswith(_HOST_FILES):
            continue
        return f"{frame.filename}:{frame.lineno}"
    if frames:
        return f"{frames[-1].filename}:{frames[-1].lineno}"
    return None


def _message(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}"


def _strict() -> bool:
    return os.environ.get("BUMPTOOL_STRICT_PLUGINS", "").strip() not in ("", "0", "false", "no")


def _entry_points() -> list[metadata.EntryPoint]:
    seen: set[tuple[str, str]] = set()
    result = []
    for entry in metadata.entry_points().select(group=GROUP):
        key = (entry.name, entry.value)
        if key in seen:
            continue
        seen.add(key)
        result.append(entry)
    # A fixed order (distribution, then entry point name) so name clashes resolve the same way
    # whatever sys.path looks like: the first registration of a name wins.
    def key(entry: metadata.EntryPoint) -> tuple[str, str]:
        dist = getattr(entry, "dist", None)
        return ((dist.metadata["Name"] or "") if dist is not None else "", entry.name)

    return sorted(result, key=key)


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


class _Loader:
    def __init__(self, registry: TechniqueRegistry, strict: bool) -> None:
        self.registry = registry
        self.strict = strict
        self.manager = pluggy.PluginManager(GROUP)
        self.manager.add_hookspecs(hookspecs)

    def add(self, record: PluginRecord, plugin: Any) -> None:
        """Register ``plugin`` (a module or object) with pluggy and call its hooks on their own."""
        self.registry.plugins.append(record)
        try:
            self.manager.register(plugin, name=record.name)
        except Exception as error:  # PluginValidationError, ValueError (already registered)
            record.fail(PluginFailure("register", _message(error), _location_from_exception(error)))
            if self.strict:
                raise
            return
        impls = [
            impl
            for impl in self.manager.hook.register_techniques.get_hookimpls()
            if impl.plugin_name == record.name
        ]
        record.hooks = ["register_techniques"] if impls else []
        for impl in impls:
            self._call(record, impl)

    def _call(self, record: PluginRecord, impl: pluggy.HookImpl) -> None:
        def register(technique: Technique) -> None:
            location = _caller_location()
            try:
                if not isinstance(technique, Technique):
                    raise TechniqueError(
                        f"register() needs a bumptool Technique, got {type(technique).__name__}"
                    )
                technique.validate()
                if technique.name in self.registry.techniques:
                    owner = self.registry.techniques[technique.name].plugin
                    raise TechniqueError(
                        f"technique {technique.name!r} is already registered by plugin {owner!r}"
                    )
            except TechniqueError as error:
                name = getattr(technique, "name", None)
                record.fail(PluginFailure("validate", str(error), location, name if isinstance(name, str) else None))
                if self.strict:
                    raise
                return
            technique.plugin = record.name
            self.registry.techniques[technique.name] = technique
            record.techniques.append(technique.name)

        arguments = {"register": register}
        try:
            impl.function(*[arguments[name] for name in impl.argnames])
        except Exception as error:
            record.fail(PluginFailure("register", _message(error), _location_from_exception(error)))
            if self.strict:
                raise


def load_plugins(
    *,
    entry_points: Iterable[metadata.EntryPoint] | None = None,
    extra: Iterable[tuple[str, Any]] = (),
    strict: bool | None = None,
) -> TechniqueRegistry:
    """Load every plugin of the ``bumptool`` entry-point group (plus ``extra`` (name, object)).

    Honours ``BUMPTOOL_PLUGINS``, ``BUMPTOOL_BLOCK_PLUGINS`` and ``BUMPTOOL_STRICT_PLUGINS``.
    Never raises for a plugin's fault unless strict.
    """
    strict = _strict() if strict is None else strict
    allow = _names_from_env("BUMPTOOL_PLUGINS")
    block = _names_from_env("BUMPTOOL_BLOCK_PLUGINS") or set()
    registry = TechniqueRegistry()
    loader = _Loader(registry, strict)
    for entry in _entry_points() if entry_points is None else entry_points:
        dist = getattr(entry, "dist", None)
        dist_name = dist.metadata["Name"] if dist is not None else None
        record = PluginRecord(
            name=entry.name,
            module=entry.value,
            distribution=dist_name,
            version=dist.version if dist is not None else None,
        )
        names = {entry.name, dist_name} - {None}
        if (allow is not None and not names & allow) or names & block:
            record.status = "disabled"
            registry.plugins.append(record)
            continue
        try:
            plugin = entry.load()
        except Exception as error:  # noqa: BLE001 - any import failure is the plugin's
            record.fail(PluginFailure("import", _message(error), _location_from_exception(error)))
            registry.plugins.append(record)
            if strict:
                raise
            continue
        loader.add(record, plugin)
    for name, plugin in extra:
        loader.add(PluginRecord(name=name, module=getattr(plugin, "__name__", repr(plugin))), plugin)
    return registry


_DEFAULT: TechniqueRegistry | None = None


def default_registry(reload: bool = False) -> TechniqueRegistry:
    """The process-wide registry, loaded on first use."""
    global _DEFAULT
    if _DEFAULT is None or reload:
        _DEFAULT = load_plugins()
    return _DEFAULT


__all__ = [
    "GROUP",
    "PluginFailure",
    "PluginRecord",
    "TechniqueRegistry",
    "default_registry",
    "load_plugins",
]
