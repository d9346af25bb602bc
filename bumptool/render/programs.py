"""Technique programs on one context: compiled from their stage files on first use, one per light count, recompiled on reload.

A technique that cannot run (its shaders do not compile or link, or it needs a newer OpenGL than
the context's) raises :class:`TechniqueUnavailable`, whose ``phase`` says which, and is recorded
failed on its plugin (:meth:`~bumptool.render.registry.TechniqueRegistry.mark_failed`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from bumptool.errors import InputError
from bumptool.render import glsl
from bumptool.render.contract import DEFINES, include_search_paths
from bumptool.render.registry import CompilePhase, TechniqueRegistry
from bumptool.render.scene import MAX_LIGHTS
from bumptool.render.technique import Technique
from bumptool.resources import shaders_dir


class TechniqueUnavailable(InputError):
    """The technique cannot be used on this context; ``phase`` says why: "compile" (its shaders
    do not compile or link) or "gl_version" (it needs a newer OpenGL than the context's)."""

    def __init__(self, message: str, path: str | Path | None = None, *, phase: CompilePhase = "compile"):
        super().__init__(message, path)
        self.phase: CompilePhase = phase


class Programs:
    """The compiled programs of a registry's techniques on ``ctx``. ``forget(glo)`` is called
    before a program replaced by :meth:`reload` is released, so caches keyed by its GL name
    (which a new program may reuse) can drop their entries."""

    def __init__(self, ctx, registry: TechniqueRegistry, forget: Callable[[int], None] | None = None):
        self.ctx = ctx
        self.registry = registry
        self.gl_version = int(ctx.version_code)
        self._forget = forget
        self._programs: dict[str, Any] = {}
        self._variants: dict[tuple[str, int], Any] = {}  # (technique, light count) -> program
        self._failures: dict[str, tuple[str, CompilePhase]] = {}  # technique -> (problem, phase)

    def program(self, name: str):
        """The compiled program of a technique; raises TechniqueUnavailable (recorded on the
        plugin) when it needs a newer GL or its shaders do not compile."""
        if name in self._programs:
            return self._programs[name]
        if name in self._failures:
            problem, phase = self._failures[name]
            raise TechniqueUnavailable(problem, phase=phase)
        technique = self.registry.get(name)
        try:
            program = self.compile(technique)
        except TechniqueUnavailable as error:
            self._failures[name] = (error.problem, error.phase)
            location = glsl.first_location(error.problem)
            self.registry.mark_failed(name, error.problem, location, phase=error.phase)
            raise
        self._programs[name] = program
        return program

    def draw_program(self, name: str, light_count: int):
        """The program that draws ``light_count`` lights: compiled with MAX_LIGHTS defined as
        that count (at least 1), so the shared light loop has a constant bound. llvmpipe runs
        every iteration of a loop up to its bound, masked, whatever ``u_light_count`` says: the
        default scene's 2 lights in a loop to 8 cost basic ~40 % of its frame. Falls back to
        :meth:`program` (MAX_LIGHTS lights) when the variant does not compile."""
        program = self.program(name)
        count = max(1, min(int(light_count), MAX_LIGHTS))
        if count == MAX_LIGHTS:
            return program
        variant = self._variants.get((name, count))
        if variant is None:
            try:
                variant = self.compile(self.registry.get(name), count)
            except TechniqueUnavailable:
                variant = program
            self._variants[(name, count)] = variant
        return variant

    def technique_files(self, name: str) -> set[Path]:
        """Every file the technique's programs are built from: its stage files and each file
        they include, through the whole chain (what a hot reload watches)."""
        technique = self.registry.get(name)
        search = include_search_paths(technique.shader_dir)
        files: set[Path] = set()
        for path in technique.stages.values():
            files.add(Path(path).resolve())
            try:
                files.update(glsl.preprocess_file(path, search, DEFINES).files)
            except glsl.GLSLError:
                continue  # a missing include: the stage file itself is still watched
        return files

    def compiled(self) -> list[str]:
        """The techniques compiled so far, or tried and failed (the ones in use)."""
        return [*self._programs, *(name for name in self._failures if name not in self._programs)]

    def reload(self, name: str) -> str | None:
        """Recompile a technique from its files now. On success the new program replaces the old
        one (and its light-count variants) and None is returned; on failure the last good
        program stays in use and the whole file:line log is returned."""
        try:
            program = self.compile(self.registry.get(name))
        except TechniqueUnavailable as error:
            return error.problem
        stale = [self._programs.pop(name, None)]
        for key in [key for key in self._variants if key[0] == name]:
            stale.append(self._variants.pop(key))
        self._failures.pop(name, None)
        self._programs[name] = program
        for old in {p.glo: p for p in stale if p is not None}.values():
            if self._forget is not None:
                self._forget(old.glo)
            old.release()
        return None

    def compile(self, technique: Technique, max_lights: int = MAX_LIGHTS):
        """A new program of ``technique``'s stages with MAX_LIGHTS defined as ``max_lights``
        (not cached); raises TechniqueUnavailable, its compile log mapped to file:line."""
        import moderngl

        if technique.min_gl > self.gl_version:
            raise TechniqueUnavailable(
                f"technique {technique.name!r} needs OpenGL {technique.min_gl // 100}.{technique.min_gl % 100 // 10}"
                f" (this context is {self.gl_version // 100}.{self.gl_version % 100 // 10})",
                phase="gl_version",
            )
        search = include_search_paths(technique.shader_dir)
        sources: dict[str, glsl.ShaderSource] = {}
        try:
            for stage, path in technique.stages.items():
                defines = {**DEFINES, **technique.debug_view_defines(), "MAX_LIGHTS": max_lights}
                sources[stage] = glsl.preprocess_file(path, search, defines)
        except glsl.GLSLError as error:
            raise TechniqueUnavailable(f"technique {technique.name!r}: {error}") from None
        try:
            return self.ctx.program(**{f"{stage}_shader": source.text for stage, source in sources.items()})
        except moderngl.Error as error:
            raise TechniqueUnavailable(
                f"technique {technique.name!r}: shaders failed to compile:\n"
                + glsl.map_compile_error(str(error), sources, [shaders_dir()])
            ) from None

    def release(self) -> None:
        """Free every program (each light-count variant once)."""
        canonical = {program.glo for program in self._programs.values()}
        for program in self._variants.values():
            if program.glo not in canonical:
                program.release()
        self._variants.clear()
        for program in self._programs.values():
            program.release()
        self._programs.clear()


__all__ = ["Programs", "TechniqueUnavailable"]
