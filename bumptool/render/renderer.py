"""The renderer every front end shares: compiles techniques, caches GPU resources, draws scenes.

One :class:`Renderer` per moderngl context (an EGL standalone context for ``bumptool render``,
or the viewer's window context from ``moderngl.create_context()``). Each :meth:`Renderer.draw`
reads the scene dataclasses afresh, so the viewer edits the scene and draws again.

The host contract for technique shaders (attributes, varyings, uniforms with units, samplers
and their fallbacks, includes, ``#version``) is :mod:`bumptool.render.contract`.
"""

from __future__ import annotations

import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bumptool.errors import InputError
from bumptool.render import glsl
from bumptool.render.contract import DEFINES, TEXTURE_UNITS, include_search_paths
from bumptool.render.assets import AssetCache, TextureSource, load_colour, load_height, scene_bounds
from bumptool.render.camera import Camera, OrbitCamera, as_camera, gl_bytes, perspective
from bumptool.render.plugins import TechniqueRegistry, default_registry
from bumptool.render.scene import MAX_LIGHTS, LIGHTING_PARAMS, Scene, SceneObject
from bumptool.render.technique import DEBUG_VIEWS, Technique
from bumptool.resources import shaders_dir

GL_SRGB8, GL_SRGB8_ALPHA8 = 0x8C41, 0x8C43  # diffuse maps: sRGB-encoded, sampled as linear


def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    """sRGB-encoded values in [0, 1] → linear (IEC 61966-2-1), float32; alpha (a 4th channel) untouched."""
    values = np.asarray(values, np.float32)
    colour = values[..., :3]
    linear = np.where(colour <= 0.04045, colour / 12.92, ((colour + 0.055) / 1.055) ** 2.4)
    return np.concatenate([linear, values[..., 3:]], axis=-1).astype(np.float32)
_STAGE_HEADING = re.compile(r"^(vertex|fragment|tess_control|tess_evaluation|geometry)_shader$", re.M)


class TechniqueUnavailable(InputError):
    """The technique cannot be used on this context (compile failure, GL version too low)."""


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


@dataclass
class _GpuMesh:
    buffers: dict[str, Any]
    index: Any
    face_count: int
    mesh: Any = None
    vaos: dict[Any, Any] = field(default_factory=dict)
    welded: dict[str, Any] | None = None

    def release(self) -> None:
        for buffer in (self.welded or {}).values():
            buffer.release()
        for vao in self.vaos.values():
            vao.release()
        for buffer in self.buffers.values():
            buffer.release()
        self.index.release()


def _gizmo_sphere(subdivisions: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """A unit icosphere: (N, 3) float32 positions, (M, 3) uint32 faces."""
    t = (1.0 + 5 ** 0.5) / 2.0
    verts = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    faces = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    for _ in range(subdivisions):
        a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
        edges = np.concatenate([np.stack([a, b], 1), np.stack([b, c], 1), np.stack([c, a], 1)])
        edges.sort(axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mids = (verts[unique[:, 0]] + verts[unique[:, 1]]) / 2.0
        base = len(verts)
        verts = np.concatenate([verts, mids])
        m = inverse.reshape(3, -1) + base
        ab, bc, ca = m[0], m[1], m[2]
        faces = np.concatenate([np.stack([a, ab, ca], 1), np.stack([b, bc, ab], 1),
                                np.stack([c, ca, bc], 1), np.stack([ab, bc, ca], 1)])
    verts /= np.linalg.norm(verts, axis=1, keepdims=True)
    return verts.astype(np.float32), faces.astype(np.uint32)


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
        self.gl_version = int(ctx.version_code)
        self.gl_renderer = str(ctx.info.get("GL_RENDERER", "unknown"))
        self._programs: dict[str, Any] = {}
        self._failures: dict[str, str] = {}
        self._meshes: dict[Any, _GpuMesh] = {}
        self._textures: dict[str, Any] = {}
        self._defaults: dict[str, Any] = {}
        self._fbos: dict[tuple, Any] = {}
        self._queries: list[Any] = []
        self._gizmo: tuple[Any, Any, Any] | None = None
        available = float(getattr(ctx, "max_anisotropy", 0.0) or 0.0)
        # Anisotropic filtering level for new textures (0 or 1 = off); default the context's maximum, capped at 16.
        self._anisotropy = min(available, 16.0) if anisotropy is None else min(float(anisotropy), available)
        # Tessellated draws are split into chunks of this many patches (None = one draw). Mesa's
        # llvmpipe drops and garbles triangles when one draw tessellates tens of thousands of
        # vertices from high-level patches (e.g. 32 patches at level 64), so chunk there.
        software = any(name in self.gl_renderer.lower() for name in ("llvmpipe", "softpipe", "swrast"))
        self.max_patches_per_draw: int | None = 8 if software else None

    @property
    def anisotropy(self) -> float:
        """Anisotropic filtering for textures created from now on (0/1 = off)."""
        return self._anisotropy

    @anisotropy.setter
    def anisotropy(self, value: float) -> None:
        self._anisotropy = max(0.0, min(float(value), float(getattr(self.ctx, "max_anisotropy", 0.0) or 0.0)))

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
        """The compiled program of a technique; raises TechniqueUnavailable (recorded on the
        plugin) when it needs a newer GL or its shaders do not compile."""
        if name in self._programs:
            return self._programs[name]
        if name in self._failures:
            raise TechniqueUnavailable(self._failures[name])
        technique = self.registry.get(name)
        try:
            program = self._compile(technique)
        except TechniqueUnavailable as error:
            self._failures[name] = error.problem
            phase = "gl_version" if "needs OpenGL" in error.problem else "compile"
            location = glsl.first_location(error.problem)
            self.registry.mark_failed(name, error.problem, location, phase=phase)
            raise
        self._programs[name] = program
        return program

    def _compile(self, technique: Technique):
        import moderngl

        if technique.min_gl > self.gl_version:
            raise TechniqueUnavailable(
                f"technique {technique.name!r} needs OpenGL {technique.min_gl // 100}.{technique.min_gl % 100 // 10}"
                f" (this context is {self.gl_version // 100}.{self.gl_version % 100 // 10})"
            )
        search = include_search_paths(technique.shader_dir)
        sources: dict[str, glsl.ShaderSource] = {}
        try:
            for stage, path in technique.stages.items():
                sources[stage] = glsl.preprocess_file(path, search, DEFINES)
        except glsl.GLSLError as error:
            raise TechniqueUnavailable(f"technique {technique.name!r}: {error}") from None
        try:
            return self.ctx.program(**{f"{stage}_shader": source.text for stage, source in sources.items()})
        except moderngl.Error as error:
            raise TechniqueUnavailable(
                f"technique {technique.name!r}: shaders failed to compile:\n"
                + _map_compile_error(str(error), sources)
            ) from None

    # ------------------------------------------------------------------------------ resources
    def _mesh(self, obj: SceneObject) -> tuple[_GpuMesh, Any]:
        key = self.assets.mesh_key(obj)
        gpu = self._meshes.get(key)
        mesh = self.assets.mesh(obj)
        if gpu is None:
            ctx = self.ctx
            buffers = {
                "a_position": ctx.buffer(mesh.positions.astype("f4").tobytes()),
                "a_normal": ctx.buffer(mesh.normals.astype("f4").tobytes()),
                "a_uv": ctx.buffer(mesh.uvs.astype("f4").tobytes()),
                "a_tangent": ctx.buffer(mesh.tangents.astype("f4").tobytes()),
            }
            index = ctx.buffer(mesh.faces.astype("u4").tobytes())
            gpu = _GpuMesh(buffers, index, mesh.face_count, mesh)
            self._meshes[key] = gpu
        return gpu, mesh

    def _welded(self, gpu: _GpuMesh) -> None:
        """Unindexed corner buffers with the welded attributes (for techniques needing "welded"):
        every face's three corners carry ``a_weld_uv``, ``a_weld_normal`` and ``a_edge_uv``
        (vec4: the owner UVs of the edge opposite that corner), so per-face data needs neither
        gl_PrimitiveID nor a lookup texture."""
        if gpu.welded is not None:
            return
        from bumptool.render.assets import welded_attributes

        mesh = gpu.mesh
        welded = welded_attributes(mesh)
        corners = mesh.faces.reshape(-1)
        arrays = {
            "a_position": mesh.positions[corners],
            "a_normal": mesh.normals[corners],
            "a_uv": mesh.uvs[corners],
            "a_tangent": mesh.tangents[corners],
            "a_weld_uv": welded.uv[corners],
            "a_weld_normal": welded.normal[corners],
            "a_edge_uv": welded.edge_uvs.reshape(-1, 4),
        }
        gpu.welded = {name: self.ctx.buffer(np.ascontiguousarray(a, dtype="f4").tobytes()) for name, a in arrays.items()}

    def _vao(self, gpu: _GpuMesh, program, welded: bool = False):
        key = (program.glo, welded)
        vao = gpu.vaos.get(key)
        if vao is None:
            formats = {"a_position": "3f", "a_normal": "3f", "a_uv": "2f", "a_tangent": "4f",
                       "a_weld_uv": "2f", "a_weld_normal": "3f", "a_edge_uv": "4f"}
            buffers = gpu.welded if welded else gpu.buffers
            content = [(buffers[name], fmt, name) for name, fmt in formats.items()
                       if name in program and name in buffers]
            if welded:
                vao = self.ctx.vertex_array(program, content)
            else:
                vao = self.ctx.vertex_array(program, content, gpu.index, index_element_size=4)
            gpu.vaos[key] = vao
        return vao

    def _texture(self, source: TextureSource, role: str):
        key = f"{role}|{source.key}"
        texture = self._textures.get(key)
        if texture is not None:
            return texture
        import moderngl

        internal: dict[str, int] = {}
        if role == "height":
            data = np.flipud(load_height(source)).astype("f4")
            components, dtype = 1, "f4"
        else:
            data = np.flipud(load_colour(source))
            components = data.shape[2]
            dtype = "f1" if data.dtype == np.uint8 else "f4"
            if role == "diffuse" and dtype == "f1":  # sRGB colour: decoded to linear when sampled
                internal = {"internal_format": GL_SRGB8_ALPHA8 if components == 4 else GL_SRGB8}
            elif role == "diffuse":
                data = srgb_to_linear(data)
            if dtype == "f4":
                data = data.astype("f4")
        h, w = data.shape[:2]
        texture = self.ctx.texture((w, h), components, np.ascontiguousarray(data).tobytes(), dtype=dtype,
                                   alignment=1, **internal)
        texture.repeat_x = texture.repeat_y = True
        texture.build_mipmaps()
        texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        if self._anisotropy > 1.0:
            texture.anisotropy = self._anisotropy
        self._textures[key] = texture
        return texture

    def _default_texture(self, role: str):
        texture = self._defaults.get(role)
        if texture is None:
            if role == "height":
                texture = self.ctx.texture((1, 1), 1, np.zeros(1, "f4").tobytes(), dtype="f4")
            elif role == "normal":
                texture = self.ctx.texture((1, 1), 3, bytes([128, 128, 255]))
            else:
                texture = self.ctx.texture((1, 1), 3, bytes([255, 255, 255]))
            texture.repeat_x = texture.repeat_y = True
            self._defaults[role] = texture
        return texture

    def prepare(self, scene: Scene, technique: str | None = None) -> list[str]:
        """Load every mesh, texture and program the scene needs now (so timing excludes it).
        Returns the notices collected so far (made-up normals, missing UVs, ...)."""
        for obj in scene.objects:
            if not obj.visible:
                continue
            name = technique or obj.technique
            self._mesh(obj)
            try:
                declared = self.registry.get(name)
                self.program(name)
            except InputError:
                continue
            for role, source in self.assets.texture_sources(obj, declared.needs).items():
                self._texture(source, role)
        return list(self.assets.notices)

    # ---------------------------------------------------------------------------------- draw
    def camera_matrices(
        self, scene: Scene, camera: Camera | OrbitCamera | None, aspect: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(view, projection, eye) for a camera (None: the scene's, else one framing it)."""
        camera = camera if camera is not None else scene.camera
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
        return free.view_matrix(), perspective(free.fov, aspect, near, far), eye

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
        for obj in scene.objects:
            if not obj.visible:
                continue
            name = technique or obj.technique
            entry = ObjectStats(obj.name, name)
            stats.append(entry)
            try:
                declared = self.registry.get(name)
                program = self.program(name)
            except InputError as error:
                entry.error = str(error)
                continue
            gpu, mesh = self._mesh(obj)
            params = {p.name: p.default for p in declared.params}
            for key, value in obj.params.items():
                if key in params:
                    try:
                        params[key] = declared.param(key).coerce(value)
                    except InputError as error:
                        entry.error = str(error)
            if declared.describe is not None:
                try:
                    entry.info = dict(declared.describe(params, gpu.face_count))
                except Exception as error:  # noqa: BLE001 - a plugin's overlay text must not stop drawing
                    entry.info = {"error": f"{type(error).__name__}: {error}"}
            entry.relief = {
                "depth": float(obj.relief_depth),
                "midlevel": float(obj.relief_midlevel),
                "overrides": {p.name: params[p.name] for p in declared.params if p.is_override and params[p.name] is not None},
            }
            model = obj.transform.matrix()
            normal_matrix = np.linalg.inv(model[:3, :3]).T
            view_name = debug_view or obj.debug_view
            values: dict[str, Any] = {
                "u_model": gl_bytes(model),
                "u_view": gl_bytes(view),
                "u_projection": gl_bytes(projection),
                "u_normal_matrix": gl_bytes(normal_matrix),
                "u_camera_pos": tuple(float(c) for c in eye),
                "u_repetitions": tuple(float(r) for r in obj.repetitions),
                "u_debug_view": DEBUG_VIEWS.get(view_name, 0) if view_name in declared.all_debug_views else 0,
                "u_backface_marker": marker,
                "u_face_count": int(gpu.face_count),
                "u_viewport_size": (float(w), float(h)),
                "u_light_count": len(lights),
                "u_relief_depth": float(obj.relief_depth),
                "u_relief_midlevel": float(obj.relief_midlevel),
            }
            values.update(_light_arrays(lights))
            for param in LIGHTING_PARAMS:
                values[param.uniform] = param.uniform_value(getattr(scene.lighting, param.name))
            for param in declared.params:
                values[param.uniform] = param.uniform_value(params[param.name])
            try:  # a bad texture (e.g. picked in the viewer) skips this object, not the frame
                sources = self.assets.texture_sources(obj, declared.needs)
                textures = {
                    role: (self._texture(sources[role], role) if role in sources else self._default_texture(role))
                    for role in TEXTURE_UNITS
                    if f"u_{role}_map" in program
                }
            except InputError as error:
                entry.error = str(error)
                continue
            for role, texture in textures.items():
                texture.use(TEXTURE_UNITS[role])
                values[f"u_{role}_map"] = TEXTURE_UNITS[role]
            values["u_normal_map_slope"] = self.assets.normal_map_slope(sources.get("normal"))
            welded = "welded" in declared.needs
            if welded:
                self._welded(gpu)
            _set_uniforms(program, values)
            vao = self._vao(gpu, program, welded)
            if declared.primitive == "patches":
                ctx.patch_vertices = declared.patch_vertices
                mode = moderngl.PATCHES
            else:
                mode = moderngl.TRIANGLES
            if timing:
                query = self._query(len(pending))
                with query:
                    self._render(vao, mode, declared, gpu)
                pending.append((entry, query))
            else:
                self._render(vao, mode, declared, gpu)
        if gizmos and lights:
            lo, hi = scene_bounds(scene, self.assets)
            radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
            self._draw_gizmos(lights, view, projection, radius * 0.025)
        cpu_ms = (time.perf_counter() - start) * 1000.0
        saturated = False
        for entry, query in pending:
            elapsed = int(query.elapsed)
            if elapsed >= 0xFFFFFFFF:  # moderngl reads the 32-bit result: > 4.29 s saturates
                saturated = True
                entry.gpu_ms = None
            else:
                entry.gpu_ms = elapsed / 1e6
            entry.primitives = int(query.primitives)
        return DrawStats(
            cpu_ms=cpu_ms,
            gpu_ms=None if saturated else sum(e.gpu_ms or 0.0 for e in stats),
            primitives=sum(e.primitives for e in stats),
            objects=stats,
            viewport=(x, y, w, h),
        )

    def _render(self, vao, mode, declared: Technique, gpu: _GpuMesh) -> None:
        """One object's draw; patches go in chunks of :attr:`max_patches_per_draw`."""
        chunk = self.max_patches_per_draw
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
            positions, faces = _gizmo_sphere()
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
        for program in self._programs.values():
            program.release()
        for mesh in self._meshes.values():
            mesh.release()
        for texture in list(self._textures.values()) + list(self._defaults.values()):
            texture.release()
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
        self._programs.clear()
        self._meshes.clear()
        self._textures.clear()
        self._defaults.clear()
        self._queries.clear()
        self._gizmo = None


def frame_bounds(
    lo: np.ndarray,
    hi: np.ndarray,
    aspect: float,
    azimuth: float = 0.0,
    elevation: float = 15.0,
    fov: float = 35.0,
    margin: float = 1.08,
) -> OrbitCamera:
    """An orbit camera around the bounds' centre, just far enough that all eight corners of
    the box are in view (with ``margin``)."""
    import math

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    center = (lo + hi) / 2.0
    probe = OrbitCamera(target=tuple(center), azimuth=azimuth, elevation=elevation, distance=1.0, fov=fov).camera()
    backward, right, up = -probe.forward, probe.right, probe.up
    tan_v = math.tan(math.radians(fov) / 2.0) / margin
    tan_h = tan_v * max(aspect, 1e-3)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]) - center
    depth = corners @ backward
    need = depth + np.maximum(np.abs(corners @ right) / tan_h, np.abs(corners @ up) / tan_v)
    distance = max(float(need.max()), float(np.linalg.norm(hi - lo)) * 0.05, 1e-3)
    return OrbitCamera(target=tuple(float(c) for c in center), azimuth=azimuth, elevation=elevation, distance=distance, fov=fov)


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


def _set_uniforms(program, values: dict[str, Any]) -> None:
    for name, value in values.items():
        if name not in program:
            continue
        uniform = program[name]
        if isinstance(value, np.ndarray):  # an array uniform: only the elements kept by the linker
            length = max(int(getattr(uniform, "array_length", 1)), 1)
            uniform.write(np.ascontiguousarray(value[:length]).tobytes())
        elif isinstance(value, bytes):
            uniform.write(value)
        else:
            if isinstance(value, bool):
                value = int(value)
            uniform.value = value


def _map_compile_error(message: str, sources: dict[str, glsl.ShaderSource]) -> str:
    """moderngl's "GLSL Compiler failed ... <stage>_shader ==== log" with file:line locations."""
    roots = [shaders_dir()]
    parts = _STAGE_HEADING.split(message)
    if len(parts) < 3:
        # A linker error: no stage heading; map with the fragment stage's files, best effort.
        source = sources.get("fragment") or next(iter(sources.values()))
        return glsl.map_log(message.strip(), source, roots)
    out = []
    for stage, body in zip(parts[1::2], parts[2::2]):
        body = body.strip().lstrip("=").strip()
        source = sources.get(stage)
        mapped = glsl.map_log(body, source, roots) if source else body
        out.append(f"[{stage}] {mapped}")
    return "\n".join(out)


__all__ = [
    "DrawStats",
    "ObjectStats",
    "Renderer",
    "TechniqueUnavailable",
    "frame_bounds",
]
