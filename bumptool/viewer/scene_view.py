"""The viewer's handle on the shared renderer: the scene it edits, its camera, light selection, drawing.

:class:`SceneView` owns a :class:`bumptool.render.renderer.Renderer` on the window's context and
the :class:`bumptool.render.scene.Scene` the panels edit in place; everything it draws goes
through ``Renderer.draw`` (one call per compare viewport). The panels call only the methods
here, which stay generic: technique names, labels, parameters, debug views and overlay facts all
come from the technique registry and the renderer's per-draw stats.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bumptool.errors import InputError
from bumptool.render.camera import as_camera
from bumptool.viewer.controls import (
    FlyControls,
    OrbitControls,
    camera_state,
    orbit_around,
    orbit_from_camera,
)
from bumptool.viewer.widgets import total_ms

SEAMS_VIEW = "uv_seams"  # the viewer's own debug view: the renderer's UV checker + seam lines
ORBIT, FLY = "orbit", "fly"
CAMERA_MODES = (ORBIT, FLY)
FRAME_LIGHTS_WITHIN = 2.5  # lights this many object radii from the centre are framed in the start view


def load_scene(options, registry):
    """The scene ``options`` ask for (file, mesh or default, ``--technique`` applied), checked
    against the registry; InputError for anything wrong. Needs no GL, so it runs before the window opens."""
    from bumptool.render.commands import apply_relief_options
    from bumptool.render.scene_reader import load_scene_or_mesh

    scene = load_scene_or_mesh(options.scene, registry)
    apply_relief_options(scene, getattr(options, "relief", None), getattr(options, "preset", None))
    if getattr(options, "shading", None) is not None:
        from bumptool.render.scene import set_shading

        set_shading(scene, options.shading)
    if getattr(options, "textures", None):
        from bumptool.render.commands import apply_texture_options

        apply_texture_options(scene, options.textures, getattr(options, "normal_convention", None))
    if options.technique is not None:
        registry.get(options.technique)  # InputError naming the known techniques
        for obj in scene.objects:
            obj.technique = options.technique
    for name in options.compare or []:
        registry.get(name)
    for name in getattr(options, "wipe", None) or []:
        if name not in registry:
            raise InputError(f"--wipe: unknown technique {name!r} (known: {', '.join(registry.names())})")
    return scene


class SceneView:
    """The scene, camera and lights the viewer shows, drawn with the shared renderer."""

    def __init__(self, ctx, options, gl_version: tuple[int, int], scene=None):
        from bumptool.render.assets import scene_bounds
        from bumptool.render.registry import default_registry
        from bumptool.render.renderer import is_software, make_renderer

        self.ctx = ctx
        self.gl_version = gl_version
        self.registry = default_registry()
        # The same renderer set-up as `bumptool render`: 16x anisotropic filtering costs llvmpipe
        # several times the frame time, so it is off on software GL.
        self.renderer = make_renderer(ctx, self.registry)
        self.software_gl = is_software(self.renderer.gl_renderer)
        self.scene = scene if scene is not None else load_scene(options, self.registry)
        self._initial = self.scene.copy()
        self.notices = [*self.scene.notices, *self.renderer.prepare(self.scene)]
        lo, hi = scene_bounds(self.scene, self.renderer.assets)
        self.center = (lo + hi) / 2.0
        self.radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
        self.light_speed = self.radius * 0.5
        self.controls = FlyControls(speed=self.radius * 0.6)
        self.orbit_controls = OrbitControls()
        mesh_alone = options.scene is not None and Path(options.scene).suffix.lower() != ".toml"
        self._home_aspect = options.width / max(options.height, 1)
        self.home_mode, self.home = self._home_camera(self._home_aspect, *self._framing_bounds(), mesh_alone)
        self.reset_camera()
        self.selected_light = 0 if self.scene.lights else -1
        self.show_gizmos = True
        self.headlight = False  # a white light just behind the eye, following the camera
        self.orbit_light = False  # the selected light orbits the scene's vertical axis ...
        self.orbit_speed = 45.0  # ... at this many degrees per second
        self.seams: set[int] = set()
        self._seam_overlay = None
        self.last_stats: list[Any] = []  # DrawStats of the last frame, one per viewport
        self.last_techniques: list[str | None] = []
        self.gizmos_drawn = 0
        self.last_size = (0, 0)
        self.frame_size = (0, 0)  # the 3D view's size in the last draw (compare cells fit their camera to it)
        self.fb_total = (0, 0)  # the window's framebuffer size in the last draw
        self.view = (0, 0, 0, 0)  # the 3D view's rectangle (GL pixels) in the last draw
        # the offscreen framebuffers the last draw went through, one per viewport, with the
        # window rectangle (GL pixels) each was copied to
        self._targets: list[tuple[tuple[int, int, int, int], Any]] = []
        self._target_pool: dict[tuple[int, int, int], Any] = {}
        self._status: dict[str, tuple[bool, str]] = {}
        self._matrices: dict[tuple[int, int], Any] = {}

    def _home_camera(self, aspect: float, lo, hi, mesh_alone: bool = False):
        """(mode, camera): the scene file's camera in its own mode; else one framing the scene,
        a turntable orbit for a mesh opened alone and the fly camera for a scene."""
        from bumptool.render.camera import OrbitCamera, frame_bounds

        if self.scene.camera is not None:
            mode = ORBIT if isinstance(self.scene.camera, OrbitCamera) else FLY
            return mode, self.scene.camera.copy()
        return (ORBIT if mesh_alone else FLY), frame_bounds(lo, hi, aspect)

    # ------------------------------------------------------------------ camera and lights
    @property
    def camera(self):
        """The free-look :class:`Camera` drawn with: the fly camera, or the orbit camera's pose."""
        return self.orbit.camera() if self.camera_mode == ORBIT else self.free

    def _set_pose(self, mode: str, camera) -> None:
        from bumptool.render.camera import OrbitCamera

        self.camera_mode = mode
        if isinstance(camera, OrbitCamera):
            self.orbit = camera.copy()
            self.free = camera.camera()
        else:
            self.free = camera.copy()
            self.orbit = orbit_from_camera(self.free, float(np.linalg.norm(self.center - np.asarray(camera.position))))

    def set_camera_mode(self, mode: str) -> None:
        """Orbit or fly from the pose shown now (the view does not jump); the orbit goes round the
        point as far ahead as the scene's centre."""
        if mode not in CAMERA_MODES:
            raise InputError(f"unknown camera mode {mode!r} (known: {', '.join(CAMERA_MODES)})")
        if mode != self.camera_mode:
            self._set_pose(mode, self.orbit if self.camera_mode == ORBIT else self.free)
            self.camera_mode = mode

    def look(self, dx: float, dy: float) -> None:
        if self.camera_mode == FLY:
            self.controls.look(self.free, dx, dy)

    def rotate(self, dx: float, dy: float) -> None:
        """Orbit: a drag of (dx, dy) window pixels turns the camera round its target."""
        self.orbit_controls.rotate(self.orbit, dx, dy)

    def pan(self, dx: float, dy: float, viewport_height: float) -> None:
        self.orbit_controls.pan(self.orbit, dx, dy, viewport_height)

    def fly(self, forward: float, strafe: float, up: float, dt: float) -> None:
        if self.camera_mode == FLY:
            self.controls.fly(self.free, forward, strafe, up, dt)
            return
        # orbit: W/S dolly, A/D and Q/E slide the target sideways and up
        step = self.controls.speed * dt
        self.orbit.zoom(max(0.05, 1.0 - forward * step / max(self.orbit.distance, 1e-3)))
        camera = self.orbit.camera()
        shift = strafe * step * camera.right + up * step * camera.up
        self.orbit.target = tuple(float(c) for c in np.asarray(self.orbit.target, float) + shift)

    def zoom(self, notches: float) -> None:
        """Scroll: the fly camera narrows its field of view; the orbit camera dollies in."""
        if self.camera_mode == FLY:
            self.controls.zoom(self.free, notches)
        else:
            self.orbit_controls.dolly(self.orbit, notches)

    def reset_camera(self) -> None:
        self._set_pose(self.home_mode, self.home)

    def _framing_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """What the framed start view shows: the visible objects and the lights near them (within
        :data:`FRAME_LIGHTS_WITHIN` of the objects' radius from their centre), so that the lights'
        gizmos start in view without a far light shrinking a small mesh to a few pixels."""
        from bumptool.render.assets import scene_bounds

        lo, hi = scene_bounds(self.scene, self.renderer.assets)
        centre, radius = (lo + hi) / 2.0, max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-3)
        for light in self.scene.lights:
            if np.linalg.norm(np.asarray(light.position) - centre) <= FRAME_LIGHTS_WITHIN * radius:
                lo, hi = np.minimum(lo, light.position), np.maximum(hi, light.position)
        return lo, hi

    def fit_home(self, aspect: float) -> None:
        """Frame the scene for the 3D view's aspect (once the panels leave it a different shape
        than the window); a camera the user has not moved yet goes along. Scene-file cameras stay."""
        from bumptool.render.camera import frame_bounds

        if self.scene.camera is not None or aspect <= 0 or abs(aspect - self._home_aspect) < 0.01 * self._home_aspect:
            return
        untouched = camera_state(self.camera) == camera_state(as_camera(self.home))
        self.home = frame_bounds(*self._framing_bounds(), aspect)
        self._home_aspect = aspect
        if untouched:
            self.reset_camera()

    def frame(self, index: int | None, aspect: float) -> None:
        """F: fit object ``index`` (None: the whole scene) in view from the current direction."""
        from bumptool.render.assets import scene_bounds
        from bumptool.render.camera import frame_bounds

        if index is None:
            lo, hi = scene_bounds(self.scene, self.renderer.assets)
        elif 0 <= index < len(self.scene.objects):
            lo, hi = scene_bounds(replace(self.scene, objects=[self.scene.objects[index]]), self.renderer.assets)
        else:
            return
        current = self.orbit if self.camera_mode == ORBIT else orbit_from_camera(self.free, 1.0)
        fitted = frame_bounds(lo, hi, aspect, azimuth=current.azimuth, elevation=current.elevation, fov=current.fov)
        self._set_pose(self.camera_mode, fitted if self.camera_mode == ORBIT else fitted.camera())

    def pivot_at(self, point) -> None:
        """Double-click: orbit round ``point`` (world) from where the camera stands."""
        self._set_pose(ORBIT, orbit_around(self.camera, point))

    def lights(self) -> list:
        return self.scene.lights

    def max_lights(self) -> int:
        from bumptool.render.scene import MAX_LIGHTS

        return MAX_LIGHTS

    def add_light(self) -> None:
        """A white light half-way along the view towards the scene's centre, on a ring round the
        line of sight, as far from the other lights as the ring allows (so it is in view, lights
        what is seen and never lands on another); it becomes the selected light."""
        from bumptool.render.scene import Light
        from bumptool.viewer.lights import place_apart

        if len(self.scene.lights) >= self.max_lights():
            return
        position = place_apart(self.camera, self.center, self.radius, [light.position for light in self.scene.lights])
        self.scene.lights.append(Light(position=tuple(float(c) for c in position)))
        self.selected_light = len(self.scene.lights) - 1

    def save_scene(self, path) -> list[str]:
        """Write the scene as shown (camera in its mode) to a new TOML file ``path``; returns
        notices about what a scene file cannot hold. OutputError when ``path`` exists."""
        from bumptool.fileio import atomic_output
        from bumptool.viewer.scene_file import camera_fields, scene_toml

        text, notices = scene_toml(self.scene, camera_fields(self.camera_mode, self.orbit, self.free), self.registry)
        if self.headlight:
            notices.append("the headlight is a viewer setting; not saved")
        with atomic_output(Path(path), exclusive=True) as tmp:
            tmp.write_text(text, encoding="utf-8")
        return notices

    def animate_lights(self, dt: float) -> None:
        """The orbiting-light animation: the selected light turns round the scene's vertical axis."""
        from bumptool.viewer.lights import orbit_position

        if self.orbit_light and 0 <= self.selected_light < len(self.scene.lights) and dt > 0:
            light = self.scene.lights[self.selected_light]
            turned = orbit_position(light.position, self.center, self.orbit_speed * dt)
            light.position = tuple(float(c) for c in turned)

    def light_at(self, x: float, y: float, reach: float = 12.0) -> int | None:
        """The light whose gizmo is nearest window-framebuffer pixel (x, y from the top-left), within ``reach`` pixels."""
        vx, vy, vw, vh = self.view
        top = self.fb_total[1] - vy - vh
        best, index = reach, None
        for i, light in enumerate(self.scene.lights):
            hit = self.project(light.position, vw, vh)
            if hit is None or not -1.0 <= hit[2] <= 1.0:
                continue
            d = float(np.hypot(vx + hit[0] - x, top + hit[1] - y))
            if d <= best:
                best, index = d, i
        return index

    def drag_light(self, index: int, dx: float, dy: float) -> None:
        """Move light ``index`` so that its gizmo follows a drag of (dx, dy) framebuffer pixels."""
        from bumptool.viewer.lights import drag_on_screen

        light = self.scene.lights[index]
        moved = drag_on_screen(light.position, self.view_camera(self.view[2], self.view[3]), dx, dy, self.view[3])
        light.position = tuple(float(c) for c in moved)

    def remove_light(self, index: int) -> None:
        lights = self.scene.lights
        if 0 <= index < len(lights):
            del lights[index]
        self.selected_light = min(self.selected_light, len(lights) - 1)

    def set_light(self, index: int, **fields: Any) -> None:
        light = self.scene.lights[index]
        for name, value in fields.items():
            setattr(light, name, tuple(float(v) for v in value) if isinstance(value, (list, tuple)) else float(value))

    def move_selected_light(self, delta) -> None:
        if 0 <= self.selected_light < len(self.scene.lights):
            light = self.scene.lights[self.selected_light]
            light.position = tuple(float(a + b) for a, b in zip(light.position, delta))

    # ------------------------------------------------------------------ lighting constants
    def lighting_params(self):
        from bumptool.render.scene import LIGHTING_PARAMS

        return LIGHTING_PARAMS

    def lighting_values(self) -> dict[str, Any]:
        return {p.name: getattr(self.scene.lighting, p.name) for p in self.lighting_params()}

    def set_lighting(self, name: str, value: Any) -> None:
        param = next(p for p in self.lighting_params() if p.name == name)
        setattr(self.scene.lighting, name, param.coerce(value))

    def reset_lighting(self) -> None:
        self.scene.lighting = replace(self._initial.lighting)

    # ------------------------------------------------------------------ techniques
    def technique_names(self) -> list[str]:
        return self.renderer.technique_names()

    def technique_label(self, name: str) -> str:
        return self.registry.get(name).label if name in self.registry else name

    def technique_description(self, name: str) -> str:
        return self.registry.get(name).description if name in self.registry else ""

    def technique_status(self, name: str) -> tuple[bool, str]:
        """(usable, reason) — GL version too low or shaders failed to compile; compiled on first ask."""
        if name not in self.registry:
            return False, self.registry.explain(name)  # disabled, or which plugin failed and where
        status = self._status.get(name)
        if status is None:
            status = self._status[name] = self.renderer.technique_status(name)
            if not status[0]:  # the whole log (file:line per message), once
                sys.stderr.write(f"technique {name!r} cannot run: {status[1]}\n")
        return status

    def runnable_techniques(self) -> list[str]:
        return [name for name in self.technique_names() if self.technique_status(name)[0]]

    # ------------------------------------------------------------------ objects
    def object_names(self) -> list[str]:
        return [obj.name for obj in self.scene.objects]

    def _technique(self, index: int):
        name = self.scene.objects[index].technique
        return self.registry.get(name) if name in self.registry else None

    def technique_params(self, index: int):
        technique = self._technique(index)
        return technique.params if technique is not None else ()

    def object_settings(self, index: int) -> dict[str, Any]:
        obj = self.scene.objects[index]
        technique = self._technique(index)
        params = dict(technique.defaults()) if technique is not None else {}
        params.update({k: v for k, v in obj.params.items() if k in params})
        textures = {}
        for role in self.texture_roles():
            value = obj.textures.get(role)
            if value is None:
                textures[role] = None
            elif isinstance(value, (str, Path)):
                textures[role] = str(value)
            else:
                textures[role] = "(embedded image)"
        view = SEAMS_VIEW if index in self.seams else obj.debug_view
        overrides = {p.name: params[p.name] for p in self.technique_params(index) if p.is_override and params.get(p.name) is not None}
        return {
            "name": obj.name,
            "technique": obj.technique,
            "params": params,
            "relief": {"depth": float(obj.relief_depth), "midlevel": float(obj.relief_midlevel), "overrides": overrides},
            "texture_set": obj.texture_set,
            "textures": textures,
            "repetitions": tuple(obj.repetitions),
            "debug_view": view,
            "shading": self.scene.shading_of(obj),
            "normal_convention": obj.normal_convention,
            "metallic_factor": float(obj.metallic_factor),
            "roughness_factor": float(obj.roughness_factor),
        }

    def set_technique(self, index: int, name: str) -> None:
        ok, reason = self.technique_status(name)
        if not ok:
            raise InputError(f"technique {name!r} cannot run here: {reason}")
        obj = self.scene.objects[index]
        obj.technique = name
        technique = self.registry.get(name)
        if obj.debug_view not in technique.all_debug_views:
            obj.debug_view = "none"

    def debug_views(self, index: int) -> list[str]:
        technique = self._technique(index)
        views = list(technique.all_debug_views) if technique is not None else ["none"]
        return views + [SEAMS_VIEW]

    def set_debug_view(self, index: int, view: str) -> None:
        obj = self.scene.objects[index]
        if view == SEAMS_VIEW:
            self.seams.add(index)
            obj.debug_view = "uv_checker" if "uv_checker" in self.debug_views(index) else "none"
        else:
            self.seams.discard(index)
            obj.debug_view = view

    def set_param(self, index: int, name: str, value: Any) -> None:
        technique = self._technique(index)
        if technique is None:
            return
        self.scene.objects[index].params[name] = technique.param(name).coerce(value)

    def follow_relief(self, index: int, name: str) -> None:
        """Unset an override parameter: the technique follows the object's relief again."""
        self.scene.objects[index].params.pop(name, None)

    def set_relief(self, index: int, depth: float | None = None, midlevel: float | None = None) -> None:
        """The object's relief depth (>= 0, world units) and/or midlevel (in [0, 1]); InputError otherwise."""
        from bumptool.render.scene import check_relief

        obj = self.scene.objects[index]
        try:
            obj.relief_depth, obj.relief_midlevel = check_relief(
                obj.relief_depth if depth is None else depth, obj.relief_midlevel if midlevel is None else midlevel
            )
        except ValueError as error:
            raise InputError(str(error)) from None

    def reset_params(self, index: int) -> None:
        obj = self.scene.objects[index]
        for param in self.technique_params(index):
            obj.params.pop(param.name, None)

    def set_material_choice(self, index: int, key: str, value: str) -> None:
        """The object's ``shading`` (SHADING_MODELS) or ``normal_convention`` (preprocess.choices.CONVENTIONS)."""
        from bumptool.errors import check_choice
        from bumptool.preprocess.choices import CONVENTIONS
        from bumptool.render.scene import SHADING_MODELS

        known = {"shading": SHADING_MODELS, "normal_convention": CONVENTIONS}[key]
        try:
            setattr(self.scene.objects[index], key, check_choice(key.replace("_", " "), value, known))
        except ValueError as error:
            raise InputError(str(error)) from None

    def set_material_factor(self, index: int, key: str, value: float) -> None:
        """The object's ``metallic_factor`` or ``roughness_factor``, clamped to [0, 1]."""
        if key not in ("metallic_factor", "roughness_factor"):
            raise InputError(f"unknown material factor {key!r}")
        setattr(self.scene.objects[index], key, min(max(float(value), 0.0), 1.0))

    def set_repetitions(self, index: int, repetitions) -> None:
        self.scene.objects[index].repetitions = tuple(float(r) for r in repetitions)

    def texture_roles(self) -> tuple[str, ...]:
        from bumptool.render.scene import TEXTURE_ROLES

        return TEXTURE_ROLES

    def texture_sets(self) -> list[str]:
        from bumptool.preprocess.textures import TEXTURE_SETS

        return list(TEXTURE_SETS)

    def texture_choices(self, role: str) -> list[str]:
        """The texture sets whose ``role`` map can be picked on its own."""
        return self.texture_sets()

    def set_texture_set(self, index: int, name: str | None) -> None:
        """All three maps from one set (None: no set); per-map overrides are cleared."""
        obj = self.scene.objects[index]
        if name is not None and name not in self.texture_sets():
            raise InputError(f"unknown texture set {name!r} (known: {', '.join(self.texture_sets())})")
        obj.texture_set = name
        obj.textures.clear()

    def set_texture(self, index: int, role: str, value: str | None) -> None:
        """One map: a texture set's map of that role, an image file path, or None (the set's own).

        The file is opened and decoded first, so a bad file is an InputError here (shown in the
        panel) and never reaches a frame.
        """
        from bumptool.render.assets import file_source, load_colour, load_height

        obj = self.scene.objects[index]
        if value is None:
            obj.textures.pop(role, None)
            return
        if value in self.texture_sets():
            from bumptool.preprocess.textures import texture_set

            path = Path(getattr(texture_set(value), role))
        else:
            path = Path(value).expanduser()
        source = file_source(path)
        (load_height if role == "height" else load_colour)(source)
        obj.textures[role] = path

    def describe(self, index: int) -> dict[str, str]:
        """The technique's overlay facts for this object, from the last draw (e.g. POM layers, tess levels)."""
        name = self.scene.objects[index].name
        for stats in self.last_stats[:1]:
            for entry in stats.objects:
                if entry.name == name:
                    facts = dict(entry.info)
                    if entry.error:
                        facts["error"] = entry.error.splitlines()[0]
                    return facts
        return {}

    # ------------------------------------------------------------------ drawing
    def draw(self, width: int, height: int, layout, wipe=None, view=None) -> None:
        """:meth:`_draw_frame`, with the headlight (when on) among the lights for this frame only."""
        from bumptool.render.scene import Light
        from bumptool.viewer.lights import headlight_position

        if not self.headlight or len(self.scene.lights) >= self.max_lights():
            self._draw_frame(width, height, layout, wipe, view)
            return
        position = headlight_position(self.camera, self.radius)
        self.scene.lights.append(Light(position=tuple(float(c) for c in position)))
        try:
            self._draw_frame(width, height, layout, wipe, view)
        finally:
            self.scene.lights.pop()
        self.gizmos_drawn = min(len(self.scene.lights), self.max_lights()) if self.show_gizmos else 0

    def _draw_frame(self, width: int, height: int, layout, wipe=None, view=None) -> None:
        """Draw the scene into the window's framebuffer of ``width`` x ``height``: into ``view``
        (x, y, w, h, GL pixels; default the whole framebuffer; the 3D view beside docked panels)
        whole, one compare viewport per cell, or as an A/B wipe (``wipe``: a
        :class:`bumptool.viewer.compare.Wipe`, when there is no layout)."""
        screen = self.ctx.screen
        view = tuple(int(v) for v in view) if view is not None else (0, 0, width, height)
        self.fb_total = (width, height)
        self.view = view
        self.frame_size = (view[2], view[3])
        if view != (0, 0, width, height):  # what the 3D view leaves (under docked panels): background
            screen.use()
            self.ctx.viewport = (0, 0, width, height)
            self.ctx.scissor = None
            screen.clear(*self.scene.background, 1.0, depth=1.0, viewport=(0, 0, width, height))
        if wipe is not None and not layout:
            self._draw_wipe(view, wipe)
            return
        cells = [(view, None)] if not layout else layout
        if layout:  # cells the grid leaves empty get the background too
            screen.use()
            self.ctx.viewport = (0, 0, width, height)
            self.ctx.scissor = None
            screen.clear(*self.scene.background, 1.0, depth=1.0, viewport=(0, 0, width, height))
        stats, techniques = [], []
        self._targets = []
        for k, (rect, technique) in enumerate(cells):
            target, own = self._target(k, rect)
            drawn = self.renderer.draw(
                self.scene, self.view_camera(rect[2], rect[3]), framebuffer=target, viewport=own,
                technique=technique, gizmos=self.show_gizmos,
            )
            stats.append(replace(drawn, viewport=tuple(int(v) for v in rect)))  # where it shows in the window
            techniques.append(technique)
            if self.seams:
                self._draw_seams(own)
            self._show(target, rect)
        self._release_targets(lambda k: k[0] >= len(cells))  # compare viewports no longer shown
        self.last_stats, self.last_techniques = stats, techniques
        self.last_size = (view[2], view[3])
        self.gizmos_drawn = min(len(self.scene.lights), self.max_lights()) if self.show_gizmos else 0

    def _draw_wipe(self, view, wipe) -> None:
        """The left technique over the whole view, then the right one over the columns from the
        divider on (scissored; same camera, viewport and projection, so each side is exactly
        what a full draw of its technique gives there)."""
        _, _, width, height = view
        self._targets = []
        target, full = self._target(0, view)
        split = min(width, max(0, wipe.split(width)))
        stats = [
            self.renderer.draw(
                self.scene, self.camera, framebuffer=target, viewport=full, technique=wipe.left,
                gizmos=self.show_gizmos,
            )
        ]
        if split < width:
            right = (split, 0, width - split, height)
            target.use()
            self.ctx.viewport = full
            target.clear(*self.scene.background, 1.0, depth=1.0, viewport=right)
            self.ctx.scissor = right
            try:
                stats.append(
                    self.renderer.draw(
                        self.scene, self.camera, framebuffer=target, viewport=full, technique=wipe.right,
                        gizmos=self.show_gizmos, clear=False,
                    )
                )
            finally:
                self.ctx.scissor = None
        if self.seams:
            self._draw_seams(full)
        self._show(target, view)
        stats = [replace(drawn, viewport=tuple(int(v) for v in view)) for drawn in stats]  # in the window
        self.last_stats, self.last_techniques = stats, [wipe.left, wipe.right][: len(stats)]
        self.last_size = (width, height)
        self.gizmos_drawn = min(len(self.scene.lights), self.max_lights()) if self.show_gizmos else 0

    def _target(self, index: int, rect) -> tuple[Any, tuple[int, int, int, int]]:
        """The offscreen framebuffer viewport ``index`` is drawn into, the size of ``rect``, and its
        whole area as a viewport. Each viewport is drawn at the origin of a framebuffer of its own
        size, as `bumptool render` draws: a rasteriser's pixel quads (the derivatives texture
        filtering and the techniques use) and tiles then line up the same way, which they do not
        at the 3D view's place in the window (beside a docked column, at an odd x), nor in a
        window system's framebuffer; so the viewer shows exactly what a render of the saved scene
        gives."""
        x, y, w, h = (int(v) for v in rect)
        if w <= 0 or h <= 0:  # nothing to draw (the renderer returns at once): the window itself
            return self.ctx.screen, (x, y, w, h)
        key = (index, w, h)
        fbo = self._target_pool.get(key)
        if fbo is None:
            self._release_targets(lambda k: k[0] == index)  # this viewport's, at its old size
            fbo = self.ctx.framebuffer(self.ctx.renderbuffer((w, h), 4), self.ctx.depth_renderbuffer((w, h)))
            self._target_pool[key] = fbo
        return fbo, (0, 0, w, h)

    def _release_targets(self, which) -> None:
        for key in [k for k in self._target_pool if which(k)]:
            fbo = self._target_pool.pop(key)
            for attachment in (*fbo.color_attachments, fbo.depth_attachment):
                attachment.release()
            fbo.release()

    def _show(self, target, rect) -> None:
        """Copy ``target``'s colour into ``rect`` (GL pixels) of the window's framebuffer."""
        from OpenGL import GL

        x, y, w, h = (int(v) for v in rect)
        if target is self.ctx.screen:
            return
        self.ctx.scissor = None  # the scissor test clips blits too
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, target.glo)
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self.ctx.screen.glo)
        GL.glBlitFramebuffer(0, 0, w, h, x, y, x + w, y + h, GL.GL_COLOR_BUFFER_BIT, GL.GL_NEAREST)
        self.ctx.screen.use()
        self._targets.append(((x, y, w, h), target))

    def depth_image(self, width: int, height: int) -> np.ndarray:
        """The last draw's depth over the window's framebuffer (``height`` x ``width``, GL rows:
        bottom first); 1.0 (nothing) outside the viewports."""
        depth = np.ones((height, width), np.float32)
        for (x, y, w, h), target in self._targets:
            x0, y0, x1, y1 = max(0, x), max(0, y), min(width, x + w), min(height, y + h)
            if x1 <= x0 or y1 <= y0:
                continue
            raw = target.read(components=1, attachment=-1, dtype="f4")
            own = np.frombuffer(raw, np.float32).reshape(h, w)
            depth[y0:y1, x0:x1] = own[y0 - y : y1 - y, x0 - x : x1 - x]
        return depth

    def depth_at(self, x: int, y: int) -> float:
        """The last draw's depth at window framebuffer pixel (``x``, ``y``; GL: y from the bottom)."""
        for (rx, ry, w, h), target in reversed(self._targets):
            if rx <= x < rx + w and ry <= y < ry + h:
                raw = target.read(viewport=(x - rx, y - ry, 1, 1), components=1, attachment=-1, dtype="f4")
                return float(np.frombuffer(raw, np.float32)[0])
        return 1.0

    def view_camera(self, width: int, height: int):
        """The camera for a viewport of this size: a compare cell narrower than the frame widens
        its field of view so that it shows all the frame shows (:func:`compare.cell_camera`)."""
        from bumptool.viewer.compare import cell_camera

        fw, fh = self.frame_size
        if width <= 0 or height <= 0 or fw <= 0 or fh <= 0:
            return self.camera
        return cell_camera(self.camera, fw / fh, width / height)

    def _draw_seams(self, rect) -> None:
        from bumptool.viewer.seams import SeamOverlay

        if self._seam_overlay is None:
            self._seam_overlay = SeamOverlay(self.ctx)
        x, y, w, h = rect
        if w <= 0 or h <= 0:
            return
        view, projection, _ = self.matrices(w, h)
        for index in sorted(self.seams):
            if index >= len(self.scene.objects) or not self.scene.objects[index].visible:
                continue
            obj = self.scene.objects[index]
            mesh = self.renderer.assets.mesh(obj)
            self._seam_overlay.draw(
                self.renderer.assets.mesh_key(obj), mesh, obj.transform.matrix(), view, projection, rect
            )

    def begin_frame(self) -> None:
        """Forget the cached camera matrices (the camera may have moved since the last frame)."""
        self._matrices.clear()

    def matrices(self, width: int, height: int):
        """The renderer's (view, projection, eye) for a viewport of this size, cached within a frame."""
        key = (int(width), int(height))
        if key not in self._matrices:
            self._matrices[key] = self.renderer.camera_matrices(self.scene, self.view_camera(width, height), width / height)
        return self._matrices[key]

    def project(self, point, width: int, height: int) -> tuple[float, float, float] | None:
        """Pixel (x, y from the top-left of a width x height viewport) and NDC depth of a world point; None behind the camera."""
        if width <= 0 or height <= 0:
            return None
        view, projection, _ = self.matrices(width, height)
        clip = projection.astype(float) @ view.astype(float) @ np.array([*point, 1.0])
        if clip[3] <= 1e-9:
            return None
        ndc = clip[:3] / clip[3]
        return (ndc[0] * 0.5 + 0.5) * width, (0.5 - ndc[1] * 0.5) * height, ndc[2]

    def unproject(self, x: float, y: float, depth: float):
        """The world point at framebuffer pixel (x from the left, y from the top) with depth-buffer
        value ``depth`` (0..1), through the viewport of the last frame drawn there; None outside them."""
        gy = self.fb_total[1] - y
        for stats in self.last_stats:
            vx, vy, vw, vh = stats.viewport
            if vw > 0 and vh > 0 and vx <= x < vx + vw and vy <= gy < vy + vh:
                view, projection, _ = self.matrices(vw, vh)
                ndc = np.array([(x - vx) / vw * 2 - 1, (gy - vy) / vh * 2 - 1, depth * 2 - 1, 1.0])
                world = np.linalg.inv(projection.astype(float) @ view.astype(float)) @ ndc
                return world[:3] / world[3]
        return None

    def gizmo_edge(self, position) -> np.ndarray:
        """A point on the rim of a light's gizmo (the renderer draws spheres of 2.5 % of the scene radius)."""
        return np.asarray(position, float) + 0.025 * self.radius * np.asarray(self.camera.up, float)

    def frame_stats(self) -> dict[str, Any]:
        """GPU ms and primitives summed over the last frame's draws, and overlay facts: one line
        per object (single view) or per viewport (compare mode), from the technique's ``describe``."""
        gpu = total_ms(s.gpu_ms for s in self.last_stats)  # None where a timer query saturated
        primitives = sum(s.primitives for s in self.last_stats)
        facts = []
        if len(self.last_stats) > 1:
            for slot, (stats, technique) in enumerate(zip(self.last_stats, self.last_techniques)):
                info: dict[str, str] = {}
                for entry in stats.objects:
                    for key, value in entry.info.items():
                        info.setdefault(key, value)
                extra = "".join(f", {k} {v}" for k, v in info.items() if k != "triangles")
                facts.append(f"{slot + 1} {technique}: {stats.primitives:,} prims{extra}")
        elif self.last_stats:
            for entry in self.last_stats[0].objects:
                info = ", ".join(f"{k} {v}" for k, v in entry.info.items())
                line = f"{entry.name}: {self.technique_label(entry.technique)}"
                if entry.error:
                    line += "  (not drawn: " + entry.error.splitlines()[0][:60] + ")"
                elif info:
                    line += f"  [{info}]"
                facts.append(line)
        return {"gpu_ms": gpu, "primitives": primitives, "facts": facts}

    def viewport_stats(self) -> list[dict[str, Any]]:
        out = []
        for stats, technique in zip(self.last_stats, self.last_techniques):
            errors = [o.error for o in stats.objects if o.error]
            out.append(
                {
                    "technique": technique,
                    "rect": list(stats.viewport),
                    "gpu_ms": stats.gpu_ms,
                    "cpu_ms": stats.cpu_ms,
                    "primitives": stats.primitives,
                    "errors": errors,
                }
            )
        return out

    def state(self) -> dict[str, Any]:
        frame = self.frame_stats()
        return {
            "camera": camera_state(self.camera),
            "camera_mode": self.camera_mode,
            "orbit": {k: ([round(float(c), 6) for c in v] if isinstance(v, list) else round(float(v), 6))
                      for k, v in self.orbit.to_dict().items() if k != "mode"},
            "lights": [light.to_dict() for light in self.scene.lights],
            "selected_light": self.selected_light,
            "headlight": self.headlight,
            "orbit_light": {"on": self.orbit_light, "speed": self.orbit_speed},
            "lighting": self.scene.lighting.to_dict(),
            "objects": [
                {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.object_settings(i).items()}
                for i in range(len(self.scene.objects))
            ],
            "gizmos_drawn": self.gizmos_drawn,
            "light_screen": [  # framebuffer pixels from the window's top-left
                (lambda hit: [round(self.view[0] + hit[0], 2), round(self.fb_total[1] - self.view[1] - self.view[3] + hit[1], 2)] if hit else None)(
                    self.project(light.position, *self.last_size)
                )
                for light in self.scene.lights
            ],
            "view_rect": list(self.view),
            "gpu_ms": frame["gpu_ms"],
            "primitives": frame["primitives"],
            "overlay_facts": frame["facts"],
            "viewports": self.viewport_stats(),
            "notices": list(self.notices),
            "techniques": {
                name: {"label": self.technique_label(name), "checked": name in self._status}
                for name in self.technique_names()
            },
            "technique_status": {name: list(status) for name, status in self._status.items()},
        }

    def release(self) -> None:
        self._release_targets(lambda k: True)
        self._targets = []
        if self._seam_overlay is not None:
            self._seam_overlay.release()
        self.renderer.release()
