"""Move-mode controls over the renderer's free-look camera: mouse look, W/A/S/D/Q/E flight, scroll zoom, light nudging.

Pure numpy on :class:`bumptool.render.camera.Camera` (yaw 0 looks along -Z, positive yaw turns
right, positive pitch looks up; degrees). No window or GL: the viewer feeds key states, mouse
deltas and time steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bumptool.render.camera import UP, Camera

FOV_RANGE = (10.0, 90.0)


@dataclass
class FlyControls:
    """How far input moves the camera: ``speed`` scene units per second, ``sensitivity`` degrees
    per mouse pixel, ``zoom_step`` degrees of field of view per scroll notch."""

    speed: float = 2.0
    sensitivity: float = 0.15
    zoom_step: float = 2.0

    def look(self, camera: Camera, dx: float, dy: float) -> None:
        """Turn by a mouse delta in window pixels (y grows downwards, as glfw reports it)."""
        camera.turn(dx * self.sensitivity, -dy * self.sensitivity)

    def fly(self, camera: Camera, forward: float, strafe: float, up: float, dt: float) -> None:
        """Move along the view direction, the right vector and world up (each -1, 0 or 1) for ``dt`` s."""
        step = self.speed * dt
        camera.move(forward * step, strafe * step, up * step)

    def zoom(self, camera: Camera, notches: float) -> None:
        """Scroll up (positive) narrows the field of view, as in LearnOpenGL."""
        camera.fov = float(max(FOV_RANGE[0], min(FOV_RANGE[1], camera.fov - notches * self.zoom_step)))


def light_step(camera: Camera, right: float, forward: float, up: float, distance: float) -> np.ndarray:
    """(3,) displacement of a light: arrow keys camera-relative and horizontal, PAGE_UP/DOWN along world Y."""
    front = np.asarray(camera.forward, dtype=float)
    flat = np.array([front[0], 0.0, front[2]])
    norm = float(np.linalg.norm(flat))
    flat = flat / norm if norm > 1e-9 else np.array([0.0, 0.0, -1.0])
    side = np.cross(flat, UP)
    return distance * (right * side + forward * flat + up * UP)


def camera_state(camera: Camera) -> dict:
    """JSON-ready position, yaw, pitch, fov and the point one unit ahead."""
    position = np.asarray(camera.position, dtype=float)
    return {
        "position": [round(float(v), 6) for v in position],
        "yaw": round(float(camera.yaw), 6),
        "pitch": round(float(camera.pitch), 6),
        "fov": round(float(camera.fov), 6),
        "target": [round(float(v), 6) for v in position + camera.forward],
    }
