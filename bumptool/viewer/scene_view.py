"""The viewer's side of the scene: its camera, light selection and drawing (placeholder until the renderer lands)."""

from __future__ import annotations

from typing import Any

import numpy as np

from bumptool.render.technique import Param
from bumptool.render.camera import Camera
from bumptool.viewer.controls import FlyControls, camera_state

LIGHTING = (
    Param("ambient", "float", 0.15, 0.0, 1.0, 0.01, "ambient"),
    Param("diffuse", "float", 0.8, 0.0, 2.0, 0.01, "diffuse"),
    Param("specular", "float", 0.5, 0.0, 2.0, 0.01, "specular"),
    Param("shininess", "float", 32.0, 1.0, 512.0, 1.0, "shininess"),
)


class SceneView:
    """Placeholder: clears each viewport to a colour that follows the camera (phase 1 only)."""

    light_speed = 2.0

    def __init__(self, ctx, options, gl_version: tuple[int, int]):
        self.ctx = ctx
        self.gl_version = gl_version
        self.home = Camera.looking_at((0.0, 2.0, 8.0), (0.0, 0.0, 0.0))
        self.controls = FlyControls()
        self.camera = self.home.copy()
        self._lights: list[dict[str, Any]] = []
        self.add_light()
        self.selected_light = 0
        self.show_gizmos = True
        self.lighting = {p.name: p.default for p in LIGHTING}
        self.objects = [
            {"name": n, "technique": "basic", "params": {}, "textures": {}, "repetitions": (1.0, 1.0), "debug_view": "none"}
            for n in ("plane", "sphere", "teapot")
        ]

    # techniques
    def technique_names(self):
        return ["basic", "displacement"]

    def runnable_techniques(self):
        return ["basic"]

    def technique_label(self, name):
        return name

    def technique_status(self, name):
        return (True, "") if name == "basic" else (False, "placeholder")

    # lighting
    def lighting_params(self):
        return LIGHTING

    def lighting_values(self):
        return self.lighting

    def set_lighting(self, name, value):
        self.lighting[name] = value

    def reset_lighting(self):
        self.lighting = {p.name: p.default for p in LIGHTING}

    # objects
    def object_names(self):
        return [o["name"] for o in self.objects]

    def object_settings(self, i):
        return self.objects[i]

    def set_technique(self, i, name):
        self.objects[i]["technique"] = name

    def debug_views(self, i):
        return ["none", "normal"]

    def set_debug_view(self, i, view):
        self.objects[i]["debug_view"] = view

    def texture_roles(self):
        return ["diffuse", "height", "normal"]

    def texture_choices(self, role):
        return ["bricks"]

    def set_texture(self, i, role, value):
        self.objects[i]["textures"][role] = value

    def set_repetitions(self, i, reps):
        self.objects[i]["repetitions"] = tuple(reps)

    def height_scale_param(self, i):
        return None

    def technique_params(self, i):
        return []

    def set_param(self, i, name, value):
        self.objects[i]["params"][name] = value

    def reset_params(self, i):
        self.objects[i]["params"] = {}

    def describe(self, i):
        return {}

    # lights
    def lights(self):
        return self._lights

    def add_light(self):
        self._lights.append({"position": (3.0, 4.0, 3.0), "color": (1.0, 1.0, 1.0), "intensity": 1.0, "attenuation": (1.0, 0.0, 0.0)})
        self.selected_light = len(self._lights) - 1

    def remove_light(self, i):
        if 0 <= i < len(self._lights):
            del self._lights[i]
        self.selected_light = min(self.selected_light, len(self._lights) - 1)

    def set_light(self, i, **fields):
        self._lights[i].update(fields)

    def move_selected_light(self, delta: np.ndarray) -> None:
        if 0 <= self.selected_light < len(self._lights):
            light = self._lights[self.selected_light]
            light["position"] = tuple(float(a + b) for a, b in zip(light["position"], delta))

    # stats
    def frame_stats(self):
        return {"gpu_ms": 0.0, "primitives": 0, "facts": []}

    def viewport_stats(self):
        return []

    def look(self, dx, dy):
        self.controls.look(self.camera, dx, dy)

    def fly(self, f, s, u, dt):
        self.controls.fly(self.camera, f, s, u, dt)

    def zoom(self, n):
        self.controls.zoom(self.camera, n)

    def reset_camera(self) -> None:
        self.camera = self.home.copy()

    def draw(self, width: int, height: int, layout) -> None:
        front = self.camera.forward
        self.ctx.screen.use()
        self.ctx.viewport = (0, 0, width, height)
        self.ctx.clear(*(0.5 * self.lighting["ambient"] + 0.4 * front), 1.0)

    def state(self) -> dict[str, Any]:
        return {"camera": camera_state(self.camera), "lights": self._lights, "selected_light": self.selected_light, "lighting": self.lighting}

    def release(self) -> None:
        pass
