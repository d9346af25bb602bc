"""The renderer every front end shares: draws scenes with their techniques' programs.

Its programs (:mod:`bumptool.render.programs`) and GPU buffers and textures
(:mod:`bumptool.render.gpu`) are made on first use and cached; here are the frame: the
camera, the uniforms, the texture bindings, the draw calls and their GPU timings.

One :class:`Renderer` per moderngl context (an EGL standalone context for ``bumptool render``,
or the viewer's window context from ``moderngl.create_context()``). Each :meth:`Renderer.draw`
reads the scene dataclasses afresh, so the viewer edits the scene and draws again.

The host contract for technique shaders (attributes, varyings, uniforms with units, samplers
and their fallbacks, includes, ``#version``) is :mod:`bumptool.render.contract`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError, check_choice
from bumptool.render import glsl
from bumptool.render.assets import AssetCache, TextureSource, scene_bounds
from bumptool.render.camera import (
    Camera,
    OrbitCamera,
    as_camera,
    frame_bounds,
    gl_bytes,
    perspective,
)
from bumptool.render.contract import TEXTURE_UNITS
from bumptool.render.gpu import GpuMesh, GpuResources
from bumptool.render.programs import Programs, TechniqueUnavailable
from bumptool.render.registry import TechniqueRegistry, default_registry
from bumptool.render.scene import (
    LIGHTING_PARAMS,
    LIGHTING_UNIFORMS,
    MAX_LIGHTS,
    SHADING_MODELS,
    Scene,
    SceneObject,
)
from bumptool.render.technique import Technique
from bumptool.resources import shaders_dir

SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast")  # GL_RENDERER names of software rasterisers


@dataclass
class ObjectStats:
    """One object's draw: GPU time (timer query), primitives generated (GL query)."""

    name: str
    technique: str
    gpu_ms: float | None = 0.0  # None: the timer query saturated (a draw longer than 4.29 s)
    primitives: int = 0
    info: dict[str, str] = field(default_factory=dict)
    error: str | None = None
    # The relief drawn: the object's depth and midlevel, and the technique's override
    # parameters that are set (name -> value; empty: the technique follows the object).
    relief: dict[str, Any] = field(default_factory=dict)
    shading: str = ""  # the lighting model it was drawn with (SHADING_MODELS)


@dataclass
class DrawStats:
    """One :meth:`Renderer.draw`: CPU ms to issue it, GPU ms and primitives summed over objects."""

    cpu_ms: float
    gpu_ms: float | None  # None when a timer query saturated
    primitives: int
    objects: list[ObjectStats]
    viewport: tuple[int, int, int, int]

    def to_dict(self) -> dict:
        return {
            "cpu_ms": self.cpu_ms,
            "gpu_ms": self.gpu_ms,
            "primitives": self.primitives,
            "viewport": list(self.viewport),
            "objects": [o.__dict__ for o in self.objects],
        }


class Renderer:
    """Draws :class:`~bumptool.render.scene.Scene` objects with their techniques on one context."""

    def __init__(
        self,
        ctx,
        registry: TechniqueRegistry | None = None,
        assets: AssetCache | None = None,
        *,
        anisotropy: float | None = None,
    ):
        self.ctx = ctx
        self.registry = registry if registry is not None else default_registry()
        self.assets = assets if assets is not None else AssetCache()
        self.gl_renderer = str(ctx.info.get("GL_RENDERER", "unknown"))
        self.programs = Programs(ctx, self.registry, forget=self._forget_program)
        self.gl_version = self.programs.gl_version
        self.resources = GpuResources(ctx, self.assets, anisotropy, cpu_mipmaps=is_software(self.gl_renderer))
        self._fbos: dict[tuple, Any] = {}
        self._queries: list[Any] = []
        self._gizmo: tuple[Any, Any, Any] | None = None
        # Per-frame work done once (issue 11 section 4): uniform handles per program and the
        # values last written to them, matrices per transform / camera, light arrays per lights.
        self._uniforms: dict[int, _ProgramUniforms] = {}
        self._camera_cache: dict[Any, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._model_cache: dict[Any, tuple[np.ndarray, bytes, bytes]] = {}
        self._frame_cache: dict[Any, dict[str, Any]] = {}
        self._sources_cache: dict[Any, tuple[float, dict[str, TextureSource], tuple]] = {}
        self._box_cache: dict[Any, tuple[tuple[float, ...], tuple[float, ...], float]] = {}
        self._params_cache: dict[Any, tuple] = {}
        # Tessellated draws are split into chunks (None = one draw). Mesa's llvmpipe drops and
        # garbles triangles when one draw tessellates more than ~64 k vertices (64 patches at
        # level 51 break, 32 do not) and slows down well before (4 k vertices a draw measured
        # fastest, 16 k already 2-4x slower), so there a draw holds at most
        # max_tess_vertices_per_draw vertices by the technique's max_patch_vertices bound, or
        # max_patches_per_draw patches when it declares none (benchmarks/bench_tess.py).
        software = is_software(self.gl_renderer)
        self.max_patches_per_draw: int | None = 8 if software else None
        self.max_tess_vertices_per_draw: int | None = 4096 if software else None

    @property
    def anisotropy(self) -> float:
        """Anisotropic filtering for textures created from now on (0/1 = off)."""
        return self.resources.anisotropy

    @anisotropy.setter
    def anisotropy(self, value: float) -> None:
        self.resources.anisotropy = value

    # ----------------------------------------------------------------------------- techniques
    def technique_names(self) -> list[str]:
        """Every registered technique, in listing order (runnable or not)."""
        return self.registry.names()

    def technique(self, name: str) -> Technique:
        return self.registry.get(name)

    def technique_status(self, name: str) -> tuple[bool, str]:
        """(usable, reason): compiles the technique on first use; reason is '' when usable."""
        try:
            self.program(name)
        except TechniqueUnavailable as error:
            return False, error.problem
        except InputError as error:
            return False, str(error)
        return True, ""

    def check_techniques(self) -> dict[str, tuple[bool, str]]:
        """Compile every technique; name → (usable, reason)."""
        return {name: self.technique_status(name) for name in self.technique_names()}

    def runnable_techniques(self) -> list[str]:
        return [name for name, (ok, _) in self.check_techniques().items() if ok]

    def program(self, name: str):
        """The compiled program of a technique (:meth:`Programs.program`)."""
        return self.programs.program(name)

    def technique_files(self, name: str) -> set[Path]:
        """The files a technique's programs are built from (:meth:`Programs.technique_files`)."""
        return self.programs.technique_files(name)

    def compiled_techniques(self) -> list[str]:
        """The techniques compiled so far, or tried and failed (the ones in use)."""
        return self.programs.compiled()

    def reload(self, name: str) -> str | None:
        """Recompile a technique now (:meth:`Programs.reload`): None on success, else the
        whole file:line log, the last good program staying in use."""
        return self.programs.reload(name)

    def _forget_program(self, glo: int) -> None:
        """Drop what is cached by a program's GL name before it is released (a new program may reuse it)."""
        self._uniforms.pop(glo, None)
        self.resources.forget_program(glo)

    def prepare(self, scene: Scene, technique: str | None = None) -> list[str]:
        """Load every mesh, texture and program the scene needs now (so timing excludes it).
        Returns the notices collected so far (made-up normals, missing UVs, ...)."""
        for obj in scene.objects:
            if not obj.visible:
                continue
            name = technique or obj.technique
            self.resources.mesh(obj)
            try:
                declared = self.registry.get(name)
                self.programs.draw_program(name, len(scene.lights))
            except InputError:
                continue
            for role, source in self.assets.texture_sources(obj, declared.needs).items():
                self.resources.texture(source, role)
        return list(self.assets.notices)

    # ---------------------------------------------------------------------------------- draw
    def camera_matrices(
        self, scene: Scene, camera: Camera | OrbitCamera | None, aspect: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(view, projection, eye) for a camera (None: the scene's, else one framing it)."""
        camera = camera if camera is not None else scene.camera
        bounds_key = tuple((self.assets.mesh_key(o), _transform_key(o.transform)) for o in scene.objects if o.visible)
        key = (bounds_key, _state_key(camera), float(aspect))
        cached = self._camera_cache.get(key)
        if cached is not None:
            return cached
        lo, hi = scene_bounds(scene, self.assets)
        center = (lo + hi) / 2.0
        radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
        if camera is None:
            camera = frame_bounds(lo, hi, aspect)
        free = as_camera(camera)
        eye = np.asarray(free.position, float)
        distance = float(np.linalg.norm(eye - center))
        near = free.near or max(radius * 1e-3, min(radius * 0.05, (distance - radius) * 0.5) if distance > radius else radius * 1e-3)
        far = free.far or (distance + radius * 4.0)
        result = (free.view_matrix(), perspective(free.fov, aspect, near, far), eye)
        if len(self._camera_cache) > 64:
            self._camera_cache.clear()
        self._camera_cache[key] = result
        return result

    def draw(
        self,
        scene: Scene,
        camera: Camera | OrbitCamera | None = None,
        *,
        framebuffer=None,
        viewport: tuple[int, int, int, int] | None = None,
        technique: str | None = None,
        debug_view: str | None = None,
        gizmos: bool = False,
        clear: bool = True,
        backface_marker: Sequence[float] | None = None,
        cull_back_faces: bool = False,
        timing: bool = True,
    ) -> DrawStats:
        """Draw ``scene`` into ``viewport`` (x, y, w, h; default the whole framebuffer) of
        ``framebuffer`` (default the context's current one).

        ``technique``/``debug_view`` override every object's (compare mode, ``--technique all``).
        ``backface_marker`` (RGB): back faces are drawn in that colour (crack checks).
        An object whose technique is unknown or unusable is skipped and reported in its
        :class:`ObjectStats` ``error``. ``timing``: GPU ms and primitives from GL queries
        (reading them waits for the GPU).
        """
        import moderngl

        start = time.perf_counter()
        ctx = self.ctx
        fbo = framebuffer if framebuffer is not None else ctx.fbo
        if viewport is None:
            viewport = (0, 0, *fbo.size)
        x, y, w, h = (int(v) for v in viewport)
        fbo.use()
        ctx.viewport = (x, y, w, h)
        if clear:
            ctx.scissor = (x, y, w, h)
            fbo.clear(*scene.background, 1.0, depth=1.0)
            ctx.scissor = None
        flags = moderngl.DEPTH_TEST | (moderngl.CULL_FACE if cull_back_faces else 0)
        ctx.enable_only(flags)
        stats: list[ObjectStats] = []
        pending: list[tuple[ObjectStats, Any]] = []
        if w <= 0 or h <= 0:
            return DrawStats(0.0, 0.0, 0, stats, (x, y, w, h))
        view, projection, eye = self.camera_matrices(scene, camera, w / h)
        lights = scene.lights[:MAX_LIGHTS]
        marker = (*backface_marker, 1.0) if backface_marker is not None else (0.0, 0.0, 0.0, 0.0)
        shared = self._frame_values(scene, lights, view, projection, eye, marker, (w, h))
        bound: dict[int, Any] = {}  # texture unit -> texture bound during this draw
        culling = bool(cull_back_faces)
        for obj in scene.objects:
            if not obj.visible:
                continue
            name = technique or obj.technique
            entry = ObjectStats(obj.name, name)
            stats.append(entry)
            try:
                declared = self.registry.get(name)
                program = self.programs.draw_program(name, len(lights))
            except InputError as error:
                entry.error = str(error)
                continue
            gpu, _ = self.resources.mesh(obj)
            params, values, model = self._object_uniforms(scene, obj, declared, gpu, debug_view or obj.debug_view, entry)
            try:  # a bad texture (e.g. picked in the viewer) skips this object, not the frame
                sources = self._bind_textures(obj, declared, program, bound, values)
            except InputError as error:
                entry.error = str(error)
                continue
            values["u_normal_map_slope"] = self.assets.normal_map_slope(sources.get("normal"))
            if "height" in declared.needs and "height" not in sources:
                self._flat_relief(obj, name, declared, values, entry)
            # Back faces of a closed mesh seen from outside are hidden behind its front: GL culls
            # them (the same image, a third less fragment work for the default scene's sphere)
            # and the technique is told (u_back_faces_hidden). Not with the back-face marker.
            hidden = cull_back_faces or (backface_marker is None and gpu.closed and not self._eye_near(obj, gpu, model, eye))
            values["u_back_faces_hidden"] = int(hidden)
            if hidden != culling:
                (ctx.enable if hidden else ctx.disable)(moderngl.CULL_FACE)
                culling = hidden
            uniforms = self._program_uniforms(program)
            uniforms.set_shared(shared)
            uniforms.set(values)
            query = self._query(len(pending)) if timing else None
            self._issue(program, declared, gpu, params, query)
            if query is not None:
                pending.append((entry, query))
        if culling != bool(cull_back_faces):  # leave the state as the flags above set it
            (ctx.enable if cull_back_faces else ctx.disable)(moderngl.CULL_FACE)
        if gizmos and lights:
            lo, hi = scene_bounds(scene, self.assets)
            radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
            self._draw_gizmos(lights, view, projection, radius * 0.025)
        cpu_ms = (time.perf_counter() - start) * 1000.0
        saturated = self._read_queries(pending)
        return DrawStats(
            cpu_ms=cpu_ms,
            gpu_ms=None if saturated else sum(e.gpu_ms or 0.0 for e in stats),
            primitives=sum(e.primitives for e in stats),
            objects=stats,
            viewport=(x, y, w, h),
        )

    def _object_uniforms(
        self, scene: Scene, obj: SceneObject, declared: Technique, gpu: GpuMesh, view_name: str,
        entry: ObjectStats,
    ) -> tuple[dict[str, Any], dict[str, Any], np.ndarray]:
        """(technique parameters, uniform values, model matrix) of one object's draw: its
        transform, debug view, relief, the technique's parameters and its material. The
        parameters' info and error, the relief and the shading go on ``entry``."""
        params, info, overrides, param_values, error = self._object_params(declared, obj, gpu.face_count)
        if error is not None:
            entry.error = error
        entry.info = dict(info)
        entry.relief = {
            "depth": float(obj.relief_depth),
            "midlevel": float(obj.relief_midlevel),
            "overrides": dict(overrides),
        }
        model, model_bytes, normal_bytes = self._model(obj.transform)
        values: dict[str, Any] = {}
        values["u_model"] = model_bytes
        values["u_normal_matrix"] = normal_bytes
        values["u_repetitions"] = tuple(float(r) for r in obj.repetitions)
        values["u_debug_view"] = declared.debug_view_ids().get(view_name, 0)
        values["u_face_count"] = int(gpu.face_count)
        values["u_relief_depth"] = float(obj.relief_depth)
        values["u_relief_midlevel"] = float(obj.relief_midlevel)
        values.update(param_values)
        entry.shading = scene.shading_of(obj)
        values.update(material_uniforms(obj, entry.shading))
        return params, values, model

    def _bind_textures(
        self, obj: SceneObject, declared: Technique, program, bound: dict[int, Any], values: dict[str, Any]
    ) -> dict[str, TextureSource]:
        """Bind each map the program samples (the object's, else its default texture) to its
        unit, unless ``bound`` (unit -> texture bound during this draw) has it there already, and
        set the sampler uniforms in ``values``. Returns the object's texture sources; raises
        InputError, binding nothing, for a map that cannot be loaded."""
        sources = self._texture_sources(obj, declared.needs)
        members = self._program_uniforms(program).members
        textures = {
            role: (self.resources.texture(sources[role], role) if role in sources else self.resources.default_texture(role))
            for role in TEXTURE_UNITS
            if f"u_{role}_map" in members
        }
        for role, texture in textures.items():
            unit = TEXTURE_UNITS[role]
            if bound.get(unit) is not texture:  # bindings made in this draw stay until changed
                texture.use(unit)
                bound[unit] = texture
            values[f"u_{role}_map"] = unit
        return sources

    def _issue(self, program, declared: Technique, gpu: GpuMesh, params: dict[str, Any], query=None) -> None:
        """Issue one object's draw with ``program`` (its uniforms set): the mesh's vertex array
        (the welded corner buffers when the technique needs "welded"), as triangles or patches
        (in chunks, :meth:`_patches_per_draw`), inside ``query`` (GPU time, primitives) unless None."""
        import moderngl

        welded = "welded" in declared.needs
        if welded:
            self.resources.welded(gpu)
        vao = self.resources.vao(gpu, program, welded)
        if declared.primitive == "patches":
            self.ctx.patch_vertices = declared.patch_vertices
            mode = moderngl.PATCHES
        else:
            mode = moderngl.TRIANGLES
        chunk = self._patches_per_draw(declared, params, gpu)
        if query is None:
            self._render(vao, mode, declared, gpu, chunk)
            return
        with query:
            self._render(vao, mode, declared, gpu, chunk)

    @staticmethod
    def _read_queries(pending: list[tuple[ObjectStats, Any]]) -> bool:
        """Each timed object's GPU ms and primitives from its query (waiting for the GPU);
        True when a timer query saturated (its GPU ms is None then)."""
        saturated = False
        for entry, query in pending:
            elapsed = int(query.elapsed)
            if elapsed >= 0xFFFFFFFF:  # moderngl reads the 32-bit result: > 4.29 s saturates
                saturated = True
                entry.gpu_ms = None
            else:
                entry.gpu_ms = elapsed / 1e6
            entry.primitives = int(query.primitives)
        return saturated

    def _flat_relief(self, obj: SceneObject, name: str, declared: Technique, values: dict, entry: ObjectStats) -> None:
        """No height map for a technique that needs one: a flat relief (depth 0, overrides
        unset) instead of reading the default texture's h = 0 as the deepest point; one notice."""
        values["u_relief_depth"] = 0.0
        for param in declared.params:
            if param.is_override:
                values[param.uniform] = param.uniform_value(None)
        entry.relief = {**entry.relief, "depth": 0.0, "overrides": {}}
        notice = (f"object {obj.name!r} ({name}): no height map, so the relief is flat (depth 0); "
                  "give one (textures.height, --texture height=PATH) to see it")
        if notice not in self.assets.notices:
            self.assets.notices.append(notice)

    def _object_params(self, declared: Technique, obj: SceneObject, face_count: int):
        """(params, describe's info, set overrides, uniform values, error) of an object's
        parameters for a technique, cached per technique, parameter values and face count."""
        key = (declared.name, id(declared), face_count,
               tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in obj.params.items()))
        try:
            cached = self._params_cache.get(key)
        except TypeError:  # an unhashable value: no caching
            key, cached = None, None
        if cached is not None:
            return cached
        error = None
        params = {p.name: p.default for p in declared.params}
        for name, value in obj.params.items():
            if name in params:
                try:
                    params[name] = declared.param(name).coerce(value)
                except InputError as problem:
                    error = str(problem)
        info: dict[str, str] = {}
        if declared.describe is not None:
            try:
                info = dict(declared.describe(params, face_count))
            except Exception as problem:  # noqa: BLE001 - a plugin's overlay text must not stop drawing
                info = {"error": f"{type(problem).__name__}: {problem}"}
        overrides = {p.name: params[p.name] for p in declared.params if p.is_override and params[p.name] is not None}
        values = {p.uniform: p.uniform_value(params[p.name]) for p in declared.params}
        result = (params, info, overrides, values, error)
        if key is not None:
            if len(self._params_cache) > 256:
                self._params_cache.clear()
            self._params_cache[key] = result
        return result

    def _program_uniforms(self, program) -> _ProgramUniforms:
        uniforms = self._uniforms.get(program.glo)
        if uniforms is None:
            uniforms = self._uniforms[program.glo] = _ProgramUniforms(program)
        return uniforms

    def _model(self, transform) -> tuple[np.ndarray, bytes, bytes]:
        """(model matrix, its GL bytes, the normal matrix's GL bytes), cached per transform."""
        key = _transform_key(transform)
        cached = self._model_cache.get(key)
        if cached is None:
            model = transform.matrix()
            cached = (model, gl_bytes(model), gl_bytes(np.linalg.inv(model[:3, :3]).T))
            if len(self._model_cache) > 256:
                self._model_cache.clear()
            self._model_cache[key] = cached
        return cached

    def _frame_values(self, scene: Scene, lights, view, projection, eye, marker, size) -> dict[str, Any]:
        """The uniforms every object of a frame shares, rebuilt only when one of them changes."""
        key = (id(view), id(projection), tuple(_state_key(light) for light in lights), _state_key(scene.lighting),
               tuple(marker), tuple(size))
        values = self._frame_cache.get(key)
        if values is None:
            values = {
                "u_view": gl_bytes(view),
                "u_projection": gl_bytes(projection),
                "u_camera_pos": tuple(float(c) for c in eye),
                "u_backface_marker": tuple(float(c) for c in marker),
                "u_viewport_size": (float(size[0]), float(size[1])),
                "u_light_count": len(lights),
            }
            values.update(_light_arrays(lights))
            for param in LIGHTING_PARAMS:
                values[LIGHTING_UNIFORMS[param.name]] = param.uniform_value(getattr(scene.lighting, param.name))
            # view and projection are the camera cache's arrays (keyed by id above): keep them alive
            values["_keep"] = (view, projection)
            if len(self._frame_cache) > 16:
                self._frame_cache.clear()
            self._frame_cache[key] = values
        return values

    def _texture_sources(self, obj: SceneObject, needs: frozenset[str]) -> dict[str, TextureSource]:
        """:meth:`AssetCache.texture_sources`, re-resolved (a file stat per map) at most every
        half second per object and whenever its textures change."""
        textures = tuple(obj.textures.items())
        key = (obj.texture_set, tuple((role, id(value)) for role, value in textures), obj.normal_strength, needs)
        now = time.monotonic()
        cached = self._sources_cache.get(key)
        if cached is not None and now - cached[0] < 0.5:
            return cached[1]
        sources = self.assets.texture_sources(obj, needs)
        if len(self._sources_cache) > 32:
            self._sources_cache.clear()
        # the entry holds the texture values, so their ids in the key cannot be reused meanwhile
        self._sources_cache[key] = (now, sources, textures)
        return sources

    def _eye_near(self, obj: SceneObject, gpu: GpuMesh, model: np.ndarray, eye: np.ndarray) -> bool:
        """True when the eye lies in the object's world bounding box grown by 1 % of its diagonal
        and the relief depth: there it may be inside a closed mesh, whose back faces it then sees."""
        key = (gpu.key, _transform_key(obj.transform))
        box = self._box_cache.get(key)
        if box is None:
            lo, hi = self.assets.mesh_bounds(obj)
            corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            world = (model @ corners.T).T[:, :3]
            low, high = world.min(axis=0), world.max(axis=0)
            box = (tuple(map(float, low)), tuple(map(float, high)), 0.01 * float(np.linalg.norm(high - low)))
            if len(self._box_cache) > 256:
                self._box_cache.clear()
            self._box_cache[key] = box
        low, high, margin = box
        margin += float(obj.relief_depth)
        return all(lo - margin <= float(e) <= hi + margin for lo, e, hi in zip(low, eye, high, strict=True))

    def _patches_per_draw(self, declared: Technique, params: dict[str, Any], gpu: GpuMesh) -> int | None:
        """How many patches one draw may hold (None: no limit); see :attr:`max_patches_per_draw`."""
        if declared.primitive != "patches" or self.max_patches_per_draw is None:
            return None
        if declared.max_patch_vertices is not None and self.max_tess_vertices_per_draw:
            try:
                per_patch = int(declared.max_patch_vertices(params, gpu.face_count))
            except Exception:  # noqa: BLE001 - a plugin's bound must not stop drawing
                return self.max_patches_per_draw
            return max(1, self.max_tess_vertices_per_draw // max(per_patch, 1))
        return self.max_patches_per_draw

    def _render(self, vao, mode, declared: Technique, gpu: GpuMesh, chunk: int | None = None) -> None:
        """One object's draw; patches go in chunks of ``chunk`` patches (None: one draw)."""
        if declared.primitive != "patches" or not chunk or gpu.face_count <= chunk:
            vao.render(mode)
            return
        per_patch = declared.patch_vertices
        total = gpu.face_count * per_patch
        step = chunk * per_patch
        for first in range(0, total, step):
            vao.render(mode, vertices=min(step, total - first), first=first)

    def _query(self, index: int):
        while len(self._queries) <= index:
            self._queries.append(self.ctx.query(time=True, primitives=True))
        return self._queries[index]

    def _draw_gizmos(self, lights, view, projection, radius: float) -> None:
        import moderngl

        if self._gizmo is None:
            vertex = glsl.preprocess_file(shaders_dir() / "lib" / "gizmo.vert", [shaders_dir()])
            fragment = glsl.preprocess_file(shaders_dir() / "lib" / "gizmo.frag", [shaders_dir()])
            program = self.ctx.program(vertex_shader=vertex.text, fragment_shader=fragment.text)
            from bumptool.preprocess.primitives import icosphere

            positions, faces = icosphere()
            vbo = self.ctx.buffer(positions.tobytes())
            ibo = self.ctx.buffer(faces.tobytes())
            vao = self.ctx.vertex_array(program, [(vbo, "3f", "a_position")], ibo, index_element_size=4)
            self._gizmo = (program, vao, (vbo, ibo))
        program, vao, _ = self._gizmo
        program["u_view"].write(gl_bytes(view))
        program["u_projection"].write(gl_bytes(projection))
        program["u_gizmo_radius"].value = float(radius)
        for light in lights:
            program["u_gizmo_center"].value = tuple(float(c) for c in light.position)
            colour = np.asarray(light.colour, float)
            program["u_gizmo_color"].value = tuple(float(c) for c in colour / max(colour.max(), 1e-6))
            vao.render(moderngl.TRIANGLES)

    # --------------------------------------------------------------------------- offscreen
    def render_image(
        self,
        scene: Scene,
        size: tuple[int, int],
        camera: Camera | OrbitCamera | None = None,
        *,
        samples: int = 0,
        **draw_options: Any,
    ) -> tuple[np.ndarray, DrawStats]:
        """Draw into an offscreen framebuffer of ``size`` (w, h); returns ((h, w, 3) uint8 with
        row 0 at the top, the draw's stats)."""
        fbo = self.offscreen(size, samples)
        stats = self.draw(scene, camera, framebuffer=fbo, **draw_options)
        return self.read(fbo), stats

    def offscreen(self, size: tuple[int, int], samples: int = 0):
        """An RGBA8 + depth framebuffer of ``size``, reused while the size stays the same."""
        key = (tuple(int(v) for v in size), int(samples))
        fbo = self._fbos.get(key)
        if fbo is None:
            colour = self.ctx.renderbuffer(key[0], 4, samples=samples)
            depth = self.ctx.depth_renderbuffer(key[0], samples=samples)
            fbo = self.ctx.framebuffer(colour, depth)
            self._fbos[key] = fbo
        return fbo

    def read(self, fbo) -> np.ndarray:
        """The framebuffer's pixels as (h, w, 3) uint8, row 0 at the top."""
        if fbo.samples:
            w, h = fbo.size
            plain = self.offscreen((w, h), 0)
            self.ctx.copy_framebuffer(plain, fbo)
            fbo = plain
        w, h = fbo.size
        data = fbo.read(components=3, alignment=1)
        return np.flipud(np.frombuffer(data, np.uint8).reshape(h, w, 3)).copy()

    def release(self) -> None:
        """Free every GL object this renderer made."""
        self.programs.release()
        self.resources.release()
        if any(self.ctx.fbo is fbo for fbo in self._fbos.values()):
            # moderngl rebinds its last-used framebuffer (ctx.fbo) whenever it makes a new one:
            # bind framebuffer 0 instead of one released here, else the context's next
            # framebuffer (the next renderer's) raises GL_INVALID_OPERATION
            self.ctx.detect_framebuffer(0).use()
        for fbo in self._fbos.values():
            for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                if attachment is not None:
                    attachment.release()
            fbo.release()
        self._fbos.clear()
        for query in self._queries:
            release = getattr(query, "release", None)
            if release is not None:
                release()
        if self._gizmo is not None:
            program, vao, buffers = self._gizmo
            vao.release()
            program.release()
            for buffer in buffers:
                buffer.release()
        self._uniforms.clear()
        self._camera_cache.clear()
        self._model_cache.clear()
        self._frame_cache.clear()
        self._sources_cache.clear()
        self._box_cache.clear()
        self._params_cache.clear()
        self._queries.clear()
        self._gizmo = None


def is_software(gl_renderer: str) -> bool:
    """Whether GL_RENDERER names a software rasteriser (llvmpipe, softpipe, swrast).

    The one home of this check: GPU timer queries are not representative there (bench and
    ``render --json`` report GPU ms as n/a) and the renderer and viewer pick cheaper settings.
    """
    return any(name in str(gl_renderer).lower() for name in SOFTWARE_RENDERERS)


def make_renderer(
    ctx, registry: TechniqueRegistry | None, assets: AssetCache | None = None, anisotropy: float | None = None
) -> Renderer:
    """A :class:`Renderer` with anisotropic filtering as asked (None: off on software renderers):
    the set-up every front end uses (``bumptool render``, ``bench``, ``plugins``, the viewer)."""
    renderer = Renderer(ctx, registry, assets, anisotropy=anisotropy)
    if anisotropy is None and is_software(renderer.gl_renderer):
        renderer.anisotropy = 0.0  # 16x costs llvmpipe several times the frame time
    return renderer


def material_uniforms(obj: SceneObject, shading: str) -> dict[str, Any]:
    """The object's material as the shared library reads it (lib/material.glsl, lib/pbr.glsl)."""
    try:
        check_choice("shading", shading, SHADING_MODELS)
    except ValueError as error:
        raise InputError(f"object {obj.name!r}: {error}") from None
    return {
        "u_shading": SHADING_MODELS.index(shading),
        "u_base_color_factor": tuple(float(v) for v in obj.base_color_factor),
        "u_metallic_factor": float(obj.metallic_factor),
        "u_roughness_factor": float(obj.roughness_factor),
        "u_occlusion_strength": float(obj.occlusion_strength),
        "u_emissive_factor": tuple(float(v) for v in obj.emissive_factor),
    }


def _light_arrays(lights) -> dict[str, bytes]:
    def pad(rows: list, width: int) -> np.ndarray:
        array = np.zeros((MAX_LIGHTS, width), np.float32)
        if rows:
            array[: len(rows)] = np.asarray(rows, np.float32).reshape(len(rows), width)
        return array

    return {
        "u_light_position": pad([light.position for light in lights], 3),
        "u_light_color": pad([light.colour for light in lights], 3),
        "u_light_intensity": pad([[light.intensity] for light in lights], 1),
        "u_light_attenuation": pad([light.attenuation for light in lights], 3),
    }


def _state_key(state: Any) -> Any:
    """A hashable key of a small dataclass's fields (a camera, a light, the lighting)."""
    if state is None:
        return None
    return (type(state).__name__, *(tuple(v) if isinstance(v, list) else v for v in vars(state).values()))


def _transform_key(transform: Any) -> tuple:
    return (tuple(transform.position), tuple(transform.rotation), tuple(transform.scale))


class _ProgramUniforms:
    """One program's active uniforms, looked up once, and the values last written to them: a
    value equal to the last one is not written again (the program keeps it)."""

    def __init__(self, program) -> None:
        import moderngl

        self.members: dict[str, Any] = {}
        self.lengths: dict[str, int] = {}
        for name in program:
            member = program[name]
            if isinstance(member, moderngl.Uniform):
                self.members[name] = member
                self.lengths[name] = max(int(getattr(member, "array_length", 1)), 1)
        self.last: dict[str, Any] = {}
        self.shared: Any = None

    def set_shared(self, values: dict[str, Any]) -> None:
        """:meth:`set` for a frame's shared values: skipped when this very dict was set last."""
        if self.shared is not values:
            self.set(values)
            self.shared = values

    def set(self, values: dict[str, Any]) -> None:
        last = self.last
        for name, value in values.items():
            uniform = self.members.get(name)
            if uniform is None:
                continue
            if isinstance(value, np.ndarray):  # an array uniform: only the elements kept by the linker
                if last.get(name) is value:
                    continue
                uniform.write(np.ascontiguousarray(value[: self.lengths[name]]).tobytes())
            else:
                if isinstance(value, bool):
                    value = int(value)
                previous = last.get(name)
                if previous is not None and type(previous) is type(value) and previous == value:
                    continue
                if isinstance(value, bytes):
                    uniform.write(value)
                else:
                    uniform.value = value
            last[name] = value


__all__ = [
    "DrawStats",
    "ObjectStats",
    "Renderer",
    "is_software",
    "make_renderer",
]
