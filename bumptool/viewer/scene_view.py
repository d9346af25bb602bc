"""The viewer's side of the scene: its camera, light selection and drawing (placeholder until the renderer lands)."""

from __future__ import annotations

from typing import Any

import numpy as np

from bumptool.viewer.controls import FlyCamera


class SceneView:
    """Placeholder: clears each viewport to a colour that follows the camera (phase 1 only)."""

    light_speed = 2.0

    def __init__(self, ctx, options, gl_version: tuple[int, int]):
        self.ctx = ctx
        self.gl_version = gl_version
        self.home = FlyCamera.look_at((0.0, 2.0, 8.0), (0.0, 0.0, 0.0))
        self.camera = self.home.copy()
        self.lights: list[dict[str, Any]] = [
            {"position": [3.0, 4.0, 3.0], "color": [1.0, 1.0, 1.0], "intensity": 1.0},
        ]
        self.selected_light = 0
        self.stats: list[dict[str, Any]] = []

    def reset_camera(self) -> None:
        self.camera = self.home.copy()

    def move_selected_light(self, delta: np.ndarray) -> None:
        if 0 <= self.selected_light < len(self.lights):
            light = self.lights[self.selected_light]
            light["position"] = [float(a + b) for a, b in zip(light["position"], delta)]

    def draw(self, width: int, height: int, layout) -> None:
        front = self.camera.front()
        self.ctx.screen.use()
        self.ctx.viewport = (0, 0, width, height)
        self.ctx.clear(*(0.5 + 0.4 * front), 1.0)

    def state(self) -> dict[str, Any]:
        return {"camera": self.camera.as_dict(), "lights": self.lights, "selected_light": self.selected_light}

    def release(self) -> None:
        pass
