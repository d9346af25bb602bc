"""Move-mode controls: a LearnOpenGL-style fly camera (mouse look, WASDQE, scroll zoom) and light nudging.

Pure numpy, no window or GL: the viewer feeds it key states, mouse deltas and time steps.
Angles are in degrees; world up is +Y; yaw 0 looks along -Z, yaw 90 along +X.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WORLD_UP = np.array([0.0, 1.0, 0.0])
PITCH_LIMIT = 89.0
FOV_RANGE = (10.0, 90.0)


@dataclass
class FlyCamera:
    """Position, yaw, pitch (degrees) and vertical field of view (degrees) of the viewer's camera.

    ``speed`` is in scene units per second; ``sensitivity`` in degrees per mouse pixel;
    ``zoom_step`` in degrees of field of view per scroll notch.
    """

    position: np.ndarray
    yaw: float = 0.0
    pitch: float = 0.0
    fov: float = 45.0
    speed: float = 2.0
    sensitivity: float = 0.15
    zoom_step: float = 2.0

    def __post_init__(self) -> None:
        self.position = np.asarray(self.position, dtype=np.float64).reshape(3).copy()

    @classmethod
    def look_at(cls, eye, target, fov: float = 45.0, **kwargs) -> "FlyCamera":
        """A camera at ``eye`` looking at ``target``."""
        eye = np.asarray(eye, dtype=np.float64)
        direction = np.asarray(target, dtype=np.float64) - eye
        length = float(np.linalg.norm(direction))
        if length < 1e-12:
            direction, length = np.array([0.0, 0.0, -1.0]), 1.0
        direction = direction / length
        pitch = math.degrees(math.asin(max(-1.0, min(1.0, direction[1]))))
        yaw = math.degrees(math.atan2(direction[0], -direction[2]))
        return cls(eye, yaw=yaw, pitch=max(-PITCH_LIMIT, min(PITCH_LIMIT, pitch)), fov=fov, **kwargs)

    def copy(self) -> "FlyCamera":
        return FlyCamera(
            self.position.copy(), self.yaw, self.pitch, self.fov, self.speed, self.sensitivity,
            self.zoom_step,
        )

    def front(self) -> np.ndarray:
        """(3,) unit view direction."""
        yaw, pitch = math.radians(self.yaw), math.radians(self.pitch)
        return np.array(
            [math.sin(yaw) * math.cos(pitch), math.sin(pitch), -math.cos(yaw) * math.cos(pitch)]
        )

    def right(self) -> np.ndarray:
        """(3,) unit vector to the camera's right, horizontal."""
        yaw = math.radians(self.yaw)
        return np.array([math.cos(yaw), 0.0, math.sin(yaw)])

    def target(self, distance: float = 1.0) -> np.ndarray:
        """The point ``distance`` units ahead of the camera."""
        return self.position + distance * self.front()

    def look(self, dx: float, dy: float) -> None:
        """Turn by a mouse delta in pixels (y grows downwards, as glfw reports it)."""
        self.yaw = (self.yaw + dx * self.sensitivity) % 360.0
        self.pitch = max(-PITCH_LIMIT, min(PITCH_LIMIT, self.pitch - dy * self.sensitivity))

    def move(self, forward: float, strafe: float, up: float, dt: float) -> None:
        """Move along the view direction, the right vector and world up (each -1, 0 or 1) for ``dt`` s."""
        step = self.speed * dt
        self.position = (
            self.position
            + forward * step * self.front()
            + strafe * step * self.right()
            + up * step * WORLD_UP
        )

    def zoom(self, notches: float) -> None:
        """Scroll up (positive) narrows the field of view, as in LearnOpenGL."""
        self.fov = max(FOV_RANGE[0], min(FOV_RANGE[1], self.fov - notches * self.zoom_step))

    def as_dict(self) -> dict:
        return {
            "position": [round(float(v), 6) for v in self.position],
            "yaw": round(self.yaw, 6),
            "pitch": round(self.pitch, 6),
            "fov": round(self.fov, 6),
            "target": [round(float(v), 6) for v in self.target()],
        }


def light_step(camera: FlyCamera, right: float, forward: float, up: float, distance: float) -> np.ndarray:
    """(3,) displacement of a light for the arrow keys (camera-relative, horizontal) and PageUp/Down (world Y)."""
    front = camera.front()
    flat = np.array([front[0], 0.0, front[2]])
    norm = float(np.linalg.norm(flat))
    flat = flat / norm if norm > 1e-9 else np.array([0.0, 0.0, -1.0])
    return distance * (right * camera.right() + forward * flat + up * WORLD_UP)
