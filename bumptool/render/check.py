"""``bumptool plugins --check``: validate, compile, link and render every technique once.

Load-time failures (import, hook, validation, timeout) are already on the plugin records; here
every registered technique is compiled and linked on one headless context, drawn for one frame
of the default scene, and its parameters are compared with the linked program's active uniforms
(a parameter whose ``u_<name>`` is not active does nothing: usually a typo in the shader).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from bumptool.errors import InputError

CHECK_SIZE = (160, 90)

# Where a check failed, as TechniqueCheck.phase and the JSON show it: "load" is any of the
# registry's LoadPhase, "compile" any CompilePhase, "render" drawing the frame; "ok": none.
CheckPhase = Literal["ok", "load", "compile", "render"]


@dataclass
class TechniqueCheck:
    """The outcome of checking one technique (or a plugin that registered none)."""

    name: str
    plugin: str
    ok: bool
    phase: CheckPhase = "ok"
    error: str | None = None
    warnings: list[str] = field(default_factory=list)
    primitives: int = 0
    lit_fraction: float = 0.0  # share of pixels that differ from the background

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def technique_frame(
    renderer,
    name: str,
    scene=None,
    params: Mapping[str, Any] | None = None,
    size: tuple[int, int] = CHECK_SIZE,
):
    """One frame of ``scene`` (default: the default scene; a Scene or a scene/mesh path) with
    every object drawn by technique ``name`` and ``params`` applied (checked against its
    declaration). Returns :class:`bumptool.render.headless.RenderResult`."""
    from bumptool.render import commands, headless
    from bumptool.render.scene import Scene

    registry = renderer.registry
    if isinstance(scene, Scene):
        scene = scene.copy()
        commands.techniques_drawn(scene, name, registry)
        for obj in scene.objects:
            obj.technique = name
        commands.apply_params(scene, dict(params or {}), [name], registry)
    else:
        request = commands.RenderRequest(
            source=Path(scene) if scene is not None else None, technique=name,
            size=size, params=dict(params or {}),
        )
        scene, _ = commands.build_scene(request, registry)
    camera = commands.effective_camera(scene, renderer.assets, None, size)
    return headless.render_frames(renderer, scene, size, technique=name, camera=camera, frames=1)


def inactive_params(renderer, name: str) -> list[str]:
    """Declared parameters of ``name`` whose uniform is not active in its linked program."""
    program = renderer.program(name)
    return [p.name for p in renderer.technique(name).params if p.uniform not in program]


def check_techniques(
    renderer, names: Sequence[str] | None = None, size: tuple[int, int] = CHECK_SIZE
) -> list[TechniqueCheck]:
    """Check ``names`` (technique or plugin names; default every technique and every plugin
    that failed to register one). InputError for a name that is neither."""
    from bumptool.render.programs import TechniqueUnavailable

    registry = renderer.registry
    unavailable = dict(registry.unavailable())
    wanted: list[str] = []
    if names:
        for item in names:
            record = next((r for r in registry.plugins if item in (r.name, r.entry_point)), None)
            if item in registry or item in unavailable:
                wanted.append(item)
            elif record is not None and record.techniques:
                wanted.extend(record.techniques)
            else:
                raise InputError(registry.explain(item))
    else:
        wanted = registry.names() + list(unavailable)
    results = []
    for name in dict.fromkeys(wanted):
        if name not in registry:
            owner = next((r.name for r in registry.plugins if r.name == name or any(f.technique == name for f in r.errors)), "")
            results.append(TechniqueCheck(name, owner, False, "load", unavailable.get(name) or registry.explain(name)))
            continue
        record = registry.plugin_for(name)
        check = TechniqueCheck(name, record.name if record else "", True)
        results.append(check)
        try:
            for param in inactive_params(renderer, name):
                check.warnings.append(
                    f"parameter {param!r}: uniform u_{param} is not active in the linked program "
                    "(not declared, misspelt, or unused by the shader), so the parameter does nothing"
                )
        except TechniqueUnavailable as error:
            check.ok, check.phase, check.error = False, "compile", error.problem
            continue
        fragment = renderer.technique(name).stages["fragment"]
        code = re.sub(r"//[^\n]*|/\*.*?\*/", "", fragment.read_text(errors="replace"), flags=re.S)
        if not re.search(r"\bsurface_output\s*\(", code):
            check.warnings.append(
                f"{fragment.name} never calls surface_output(): the debug views and the back-face marker do nothing "
                "(end main() with f_color = surface_output(...))"
            )
        try:
            result = technique_frame(renderer, name, size=size)
        except Exception as error:  # noqa: BLE001 - a plugin's failure to draw is the report
            check.ok, check.phase, check.error = False, "render", f"{type(error).__name__}: {error}"
            continue
        failed = [o for o in result.objects if o.get("error")]
        check.primitives = int(result.primitives)
        background = result.image[0, 0].astype(int)
        check.lit_fraction = float(np.mean(np.any(np.abs(result.image.astype(int) - background) > 8, axis=2)))
        if failed:
            check.ok, check.phase = False, "render"
            check.error = "; ".join(f"object {o['name']!r}: {o['error']}" for o in failed)
        elif check.primitives == 0 or check.lit_fraction == 0.0:
            check.ok, check.phase = False, "render"
            check.error = f"drew nothing ({check.primitives} primitives, no pixel differs from the background)"
        error = str(renderer.ctx.error)
        if error != "GL_NO_ERROR" and check.ok:
            check.ok, check.phase, check.error = False, "render", f"left a GL error: {error}"
        if record is not None:
            record.warnings.extend(w for w in check.warnings if w not in record.warnings)
    return results


__all__ = ["CHECK_SIZE", "TechniqueCheck", "check_techniques", "inactive_params", "technique_frame"]
