"""A rendering technique declared as data: shader stages, parameters, needs, GL requirements.

The host builds uniforms (``u_<param name>``) and GUI widgets from :class:`Param`; a technique
writes shader code only for its own idea (perturb the normal, offset the UV, displace).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bumptool.errors import InputError

PARAM_TYPES = ("float", "int", "bool", "colour", "choice")
# "welded": the mesh is drawn unindexed (three corners per face) with extra attributes for
# watertight tessellation: a_weld_uv, a_weld_normal (per position) and a_edge_uv (vec4, the
# owner face's UVs of the edge opposite the corner), see bumptool.render.assets.welded_attributes.
NEEDS = frozenset({"uvs", "tangents", "diffuse", "height", "normal", "welded"})
PRIMITIVES = ("triangles", "patches")

# Debug views every technique gets from the shared library, and the optional ones a technique
# may declare in ``debug_views``. The value is the ``u_debug_view`` integer.
COMMON_DEBUG_VIEWS = {
    "none": 0,
    "tangent": 1,
    "bitangent": 2,
    "normal": 3,
    "shading_normal": 4,
    "handedness": 5,
    "uv_checker": 6,
}
OPTIONAL_DEBUG_VIEWS = {"pom_layers": 7, "tess_level": 8}
DEBUG_VIEWS = {**COMMON_DEBUG_VIEWS, **OPTIONAL_DEBUG_VIEWS}
# A technique's own debug views (DebugView entries) get ids from here, in declaration order; ids
# are per technique (each technique is its own program), so two techniques' views never clash.
OWN_DEBUG_VIEW_BASE = 100

# Technique names with a meaning of their own on the command line (``--technique all``).
RESERVED_NAMES = frozenset({"all"})


def host_uniforms() -> frozenset[str]:
    """Host uniform names without ``u_`` (from :mod:`bumptool.render.contract`): a parameter
    must not shadow one."""
    from bumptool.render import contract  # contract -> scene -> technique: imported late

    return frozenset(name[2:] for name in contract.host_uniform_names())


_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


class TechniqueError(InputError):
    """A technique declaration or its parameter values are invalid."""


@dataclass(frozen=True)
class Param:
    """One technique parameter; the host sets uniform ``u_<name>`` and builds a widget from it.

    ``type``: float | int | bool | colour (RGB tuple in [0, 1]) | choice (one of ``choices``,
    sent to the shader as its index). ``min``/``max``/``step`` bound and step float/int values.
    A float whose ``default`` is None is an *override* of a host value (the relief parameters:
    unset, the technique follows the object's relief): None is then a valid value ("follow"),
    and the shader receives -1.0 for it (see lib/relief.glsl).
    """

    name: str
    type: str = "float"
    default: Any = 0.0
    min: float | None = None
    max: float | None = None
    step: float | None = None
    label: str = ""
    group: str = ""
    help: str = ""
    choices: tuple[str, ...] = ()

    @property
    def uniform(self) -> str:
        return f"u_{self.name}"

    @property
    def is_override(self) -> bool:
        """True for an override parameter (default None: unset follows a host value)."""
        return self.default is None and self.type == "float"

    @property
    def display_label(self) -> str:
        return self.label or self.name.replace("_", " ")

    def validate(self) -> None:
        """Raise TechniqueError if the declaration is inconsistent."""
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise TechniqueError(f"parameter name {self.name!r} must match [a-z][a-z0-9_]*")
        if self.name in host_uniforms():
            raise TechniqueError(f"parameter {self.name!r} shadows the host uniform u_{self.name}")
        if self.type not in PARAM_TYPES:
            raise TechniqueError(
                f"parameter {self.name!r}: type {self.type!r} is not one of {', '.join(PARAM_TYPES)}"
            )
        if self.type == "choice":
            if not self.choices or not all(isinstance(c, str) for c in self.choices):
                raise TechniqueError(f"parameter {self.name!r}: a choice needs string choices")
        if self.type in ("float", "int"):
            for key in ("min", "max", "step"):
                value = getattr(self, key)
                if value is not None and (
                    not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value)
                ):
                    raise TechniqueError(f"parameter {self.name!r}: {key} must be a finite number")
            if self.min is not None and self.max is not None and self.min > self.max:
                raise TechniqueError(f"parameter {self.name!r}: min {self.min} > max {self.max}")
        if self.default is None and self.type != "float":
            raise TechniqueError(f"parameter {self.name!r}: only a float may default to None (an override)")
        self.coerce(self.default)  # the default must itself be a valid value

    def coerce(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise TechniqueError.

        Strings are parsed (for ``--param KEY=VALUE``): numbers, true/false, "r,g,b" colours,
        choice names. Out-of-range numbers are an error, not clamped.
        """
        where = f"parameter {self.name!r}"
        if self.is_override and (value is None or (isinstance(value, str) and value.strip().lower() in ("", "follow", "none"))):
            return None  # unset: follow the host's value
        try:
            if self.type == "bool":
                if isinstance(value, str):
                    lowered = value.strip().lower()
                    if lowered in ("1", "true", "yes", "on"):
                        return True
                    if lowered in ("0", "false", "no", "off"):
                        return False
                    raise ValueError(value)
                if isinstance(value, (bool, int)) and value in (0, 1):
                    return bool(value)
                raise ValueError(value)
            if self.type == "choice":
                if isinstance(value, str) and value in self.choices:
                    return value
                if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(self.choices):
                    return self.choices[value]
                raise ValueError(value)
            if self.type == "colour":
                if isinstance(value, str):
                    value = [float(part) for part in value.split(",")]
                colour = tuple(float(c) for c in value)
                if len(colour) != 3 or not all(math.isfinite(c) and 0.0 <= c <= 1.0 for c in colour):
                    raise ValueError(value)
                return colour
            if isinstance(value, bool):
                raise ValueError(value)
            if self.type == "int":
                number = float(value) if isinstance(value, str) else value
                if not isinstance(number, (int, float)) or not float(number).is_integer():
                    raise ValueError(value)
                number = int(number)
            else:
                number = float(value)
                if not math.isfinite(number):
                    raise ValueError(value)
        except (TypeError, ValueError):
            expected = {
                "bool": "true or false",
                "choice": "one of " + ", ".join(self.choices),
                "colour": "three numbers in [0, 1] (R,G,B)",
                "int": "an integer",
                "float": "a number",
            }[self.type]
            raise TechniqueError(f"{where}: {value!r} is not {expected}") from None
        if self.min is not None and number < self.min:
            raise TechniqueError(f"{where}: {number} is below the minimum {self.min}")
        if self.max is not None and number > self.max:
            raise TechniqueError(f"{where}: {number} is above the maximum {self.max}")
        return number

    def uniform_value(self, value: Any) -> Any:
        """The value as the shader receives it (choice → index, bool → int)."""
        if self.type == "choice":
            return self.choices.index(value)
        if self.type == "bool":
            return int(bool(value))
        if value is None:  # an unset override
            return -1.0
        return value

    def to_dict(self) -> dict:
        data = {
            "name": self.name,
            "type": self.type,
            "default": list(self.default) if self.type == "colour" else self.default,
            "label": self.display_label,
            "group": self.group,
        }
        for key in ("min", "max", "step"):
            if getattr(self, key) is not None:
                data[key] = getattr(self, key)
        if self.choices:
            data["choices"] = list(self.choices)
        if self.help:
            data["help"] = self.help
        return data


@dataclass(frozen=True)
class DebugView:
    """A debug view a technique declares for itself, as data: the host gives it an id, defines
    ``DEBUG_<NAME>`` (the name in upper case) as that id in every stage, and lists it in the
    viewer with ``meaning`` as its legend. The fragment stage shows it while
    ``u_debug_view == DEBUG_<NAME>`` (e.g. ``f_color = vec4(heat_map(t), 1.0); return;``).
    ``heat``: the value is drawn with the library's ``heat_map`` (the legend shows its colour bar).
    """

    name: str
    label: str = ""
    meaning: str = ""
    heat: bool = False

    @property
    def define(self) -> str:
        return f"DEBUG_{self.name.upper()}"

    @property
    def display_label(self) -> str:
        return self.label or self.name.replace("_", " ")

    def validate(self) -> None:
        """Raise TechniqueError if the declaration is inconsistent."""
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise TechniqueError(f"debug view name {self.name!r} must match [a-z][a-z0-9_]*")
        if self.name in DEBUG_VIEWS:
            raise TechniqueError(f"debug view {self.name!r} is one of the library's: name it as a string instead")
        if not isinstance(self.label, str) or not isinstance(self.meaning, str):
            raise TechniqueError(f"debug view {self.name!r}: label and meaning must be strings")
        if not isinstance(self.heat, bool):
            raise TechniqueError(f"debug view {self.name!r}: heat must be true or false")

    def to_dict(self) -> dict:
        return {"name": self.name, "label": self.display_label, "meaning": self.meaning, "heat": self.heat}


@dataclass
class Technique:
    """A technique: what the host needs to compile, feed and draw it, as data.

    Stage paths are relative to ``shader_dir``; ``#include "lib/..."`` resolves against the
    including file's folder, then ``shader_dir``, then :func:`bumptool.resources.shaders_dir`.
    ``vertex=None`` (the default) uses the host's standard vertex stage, ``lib/standard.vert``
    (:data:`bumptool.render.contract.STANDARD_VERTEX`): a technique that only changes shading
    ships only a fragment stage.
    ``describe`` (optional) returns short facts for overlays, e.g. the POM layer range, from the
    current parameter values and the object's face count. ``max_patch_vertices`` (optional,
    for patches) returns an upper bound on the vertices one patch tessellates into, from the
    same two inputs; software GL, which garbles draws that tessellate more than ~64 k vertices,
    then draws as many patches at once as that bound allows (else 8 at a time).
    """

    name: str
    label: str
    description: str
    shader_dir: Path
    vertex: str | None = None  # None: the host's standard vertex stage (contract.STANDARD_VERTEX)
    fragment: str = ""
    tess_control: str | None = None
    tess_evaluation: str | None = None
    params: tuple[Param, ...] = ()
    needs: frozenset[str] = frozenset({"uvs"})
    primitive: str = "triangles"
    patch_vertices: int = 3
    min_gl: int = 330
    debug_views: tuple[str | DebugView, ...] = ()  # library views by name, or the technique's own
    describe: Callable[[Mapping[str, Any], int], dict[str, str]] | None = None
    max_patch_vertices: Callable[[Mapping[str, Any], int], int] | None = None
    order: int = 1000  # listing order (lower first; ties by name)
    plugin_api: int | None = None  # the bumptool.PLUGIN_API it was written for (a mismatch is reported)
    plugin: str = ""  # filled in by the plugin manager

    def __post_init__(self) -> None:
        self.shader_dir = Path(self.shader_dir)
        self.params = tuple(self.params)
        self.needs = frozenset(self.needs)
        self.debug_views = tuple(self.debug_views)

    @property
    def uses_standard_vertex(self) -> bool:
        """True when the technique names no vertex stage and gets the host's standard one."""
        return self.vertex is None

    @property
    def stages(self) -> dict[str, Path]:
        """Stage name (moderngl keyword prefix) → absolute file path, for the stages present
        (the vertex stage is the host's standard one when ``vertex`` is None)."""
        from bumptool.render.contract import STANDARD_VERTEX  # contract -> scene -> technique: late
        from bumptool.resources import shaders_dir

        pairs = {
            "vertex": self.vertex,
            "tess_control": self.tess_control,
            "tess_evaluation": self.tess_evaluation,
            "fragment": self.fragment,
        }
        stages = {stage: self.shader_dir / rel for stage, rel in pairs.items() if rel}
        if self.vertex is None:
            stages = {"vertex": shaders_dir() / STANDARD_VERTEX, **stages}
        return stages

    @property
    def all_debug_views(self) -> tuple[str, ...]:
        """Every debug view's name: the common ones, then those declared, in order."""
        names = [v.name if isinstance(v, DebugView) else v for v in self.debug_views]
        return tuple(COMMON_DEBUG_VIEWS) + tuple(n for n in names if n not in COMMON_DEBUG_VIEWS)

    @property
    def own_debug_views(self) -> tuple[DebugView, ...]:
        """The debug views this technique declares itself (not the library's)."""
        return tuple(v for v in self.debug_views if isinstance(v, DebugView))

    def debug_view_ids(self) -> dict[str, int]:
        """Debug view name -> its ``u_debug_view`` value for this technique's programs."""
        ids = {name: DEBUG_VIEWS[name] for name in self.all_debug_views if name in DEBUG_VIEWS}
        for number, view in enumerate(self.own_debug_views):
            ids[view.name] = OWN_DEBUG_VIEW_BASE + number
        return ids

    def debug_view_defines(self) -> dict[str, int]:
        """``DEBUG_<NAME>`` -> id for the technique's own views (defined in every stage)."""
        ids = self.debug_view_ids()
        return {view.define: ids[view.name] for view in self.own_debug_views}

    def debug_view(self, name: str) -> DebugView | None:
        """The technique's own declaration of debug view ``name`` (None for the library's)."""
        return next((v for v in self.own_debug_views if v.name == name), None)

    def param(self, name: str) -> Param:
        for param in self.params:
            if param.name == name:
                return param
        known = ", ".join(p.name for p in self.params) or "none"
        raise TechniqueError(f"technique {self.name!r} has no parameter {name!r} (known: {known})")

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.params}

    def resolve_params(self, values: Mapping[str, Any] | None) -> dict[str, Any]:
        """Defaults overlaid with ``values`` (each coerced); unknown names raise TechniqueError."""
        result = self.defaults()
        for name, value in (values or {}).items():
            result[name] = self.param(name).coerce(value)
        return result

    def validate(self) -> None:
        """Raise TechniqueError describing the first problem with this declaration."""
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise TechniqueError(f"technique name {self.name!r} must match [a-z][a-z0-9_]*")
        where = f"technique {self.name!r}"
        if self.name in RESERVED_NAMES:
            raise TechniqueError(f"{where}: the name is reserved (--technique {self.name} means every technique)")
        if self.plugin_api is not None and (not isinstance(self.plugin_api, int) or isinstance(self.plugin_api, bool)):
            raise TechniqueError(f"{where}: plugin_api must be an integer (bumptool.PLUGIN_API), got {self.plugin_api!r}")
        if not isinstance(self.label, str) or not self.label:
            raise TechniqueError(f"{where}: label must be a non-empty string")
        if self.primitive not in PRIMITIVES:
            raise TechniqueError(f"{where}: primitive {self.primitive!r} is not triangles or patches")
        unknown = self.needs - NEEDS
        if unknown:
            raise TechniqueError(f"{where}: unknown needs {sorted(unknown)} (known: {sorted(NEEDS)})")
        if not self.fragment or not isinstance(self.fragment, str):
            raise TechniqueError(f"{where}: a fragment stage is required")
        if self.vertex is not None and (not self.vertex or not isinstance(self.vertex, str)):
            raise TechniqueError(f"{where}: vertex must be a stage file name, or None for the host's standard vertex stage")
        if (self.tess_control is None) != (self.tess_evaluation is None):
            raise TechniqueError(f"{where}: tessellation needs both tess_control and tess_evaluation")
        if self.primitive == "patches" and self.tess_evaluation is None:
            raise TechniqueError(f"{where}: primitive 'patches' needs tessellation stages")
        if self.tess_evaluation is not None and self.primitive != "patches":
            raise TechniqueError(f"{where}: tessellation stages need primitive 'patches'")
        if self.tess_evaluation is not None and self.min_gl < 400:
            raise TechniqueError(f"{where}: tessellation needs min_gl >= 400")
        if not isinstance(self.patch_vertices, int) or not 1 <= self.patch_vertices <= 32:
            raise TechniqueError(f"{where}: patch_vertices must be an integer in [1, 32]")
        for stage, path in self.stages.items():
            if not path.is_file():
                raise TechniqueError(f"{where}: {stage} shader file not found: {path}")
        seen = set()
        for param in self.params:
            if not isinstance(param, Param):
                raise TechniqueError(f"{where}: params must be Param objects, got {param!r}")
            try:
                param.validate()
            except TechniqueError as error:
                raise TechniqueError(f"{where}: {error}") from None
            if param.name in seen:
                raise TechniqueError(f"{where}: duplicate parameter {param.name!r}")
            seen.add(param.name)
        for view in self.debug_views:
            if isinstance(view, DebugView):
                try:
                    view.validate()
                except TechniqueError as error:
                    raise TechniqueError(f"{where}: {error}") from None
            elif view not in DEBUG_VIEWS:
                raise TechniqueError(
                    f"{where}: unknown debug view {view!r} (known: {', '.join(DEBUG_VIEWS)};"
                    " declare a view of the technique's own with DebugView)"
                )
        names = [v.name if isinstance(v, DebugView) else v for v in self.debug_views]
        duplicate = next((n for n in names if names.count(n) > 1), None)
        if duplicate is not None:
            raise TechniqueError(f"{where}: duplicate debug view {duplicate!r}")
        if self.describe is not None and not callable(self.describe):
            raise TechniqueError(f"{where}: describe must be callable")
        if self.max_patch_vertices is not None and not callable(self.max_patch_vertices):
            raise TechniqueError(f"{where}: max_patch_vertices must be callable")

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "label": self.label,
            "description": self.description,
            "plugin": self.plugin,
            "stages": {k: str(v) for k, v in self.stages.items()},
            "standard_vertex": self.uses_standard_vertex,
            "params": [p.to_dict() for p in self.params],
            "needs": sorted(self.needs),
            "primitive": self.primitive,
            "min_gl": self.min_gl,
            "order": self.order,
            "plugin_api": self.plugin_api,
            "debug_views": list(self.all_debug_views),
            "own_debug_views": [v.to_dict() for v in self.own_debug_views],
        }
