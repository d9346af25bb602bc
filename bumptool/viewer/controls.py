"""Move-mode controls over the renderer's cameras: fly (mouse look, W/A/S/D/Q/E, scroll zoom), turntable orbit, light nudging.

Pure numpy on :class:`bumptool.render.camera.Camera` (yaw 0 looks along -Z, positive yaw turns
right, positive pitch looks up; degrees). No window or GL: the viewer feeds key states, mouse
deltas and time steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bumptool.render.camera import UP, Camera, OrbitCamera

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


@dataclass
class OrbitControls:
    """How far input moves a turntable :class:`OrbitCamera`: ``sensitivity`` degrees per dragged
    pixel, ``dolly_step`` the distance factor per scroll notch (scroll up: closer)."""

    sensitivity: float = 0.3
    dolly_step: float = 0.9

    def rotate(self, orbit: OrbitCamera, dx: float, dy: float) -> None:
        """Drag right turns the scene right (the camera goes left round it); drag down looks from higher up."""
        orbit.rotate(-dx * self.sensitivity, dy * self.sensitivity)

    def pan(self, orbit: OrbitCamera, dx: float, dy: float, viewport_height: float) -> None:
        """Move the target with the drag so that the point at the target's depth follows the pointer."""
        camera = orbit.camera()
        per_pixel = 2.0 * orbit.distance * math.tan(math.radians(orbit.fov) / 2.0) / max(viewport_height, 1.0)
        shift = (-dx * camera.right + dy * camera.up) * per_pixel
        orbit.target = tuple(float(c) for c in np.asarray(orbit.target, float) + shift)

    def dolly(self, orbit: OrbitCamera, notches: float) -> None:
        orbit.zoom(self.dolly_step ** notches)


def orbit_from_camera(camera: Camera, distance: float) -> OrbitCamera:
    """The orbit camera with the same pose as ``camera``, around the point ``distance`` ahead of it."""
    target = np.asarray(camera.position, float) + max(distance, 1e-3) * camera.forward
    return OrbitCamera(
        target=tuple(float(c) for c in target), azimuth=-camera.yaw, elevation=-camera.pitch,
        distance=max(distance, 1e-3), fov=camera.fov, near=camera.near, far=camera.far,
    )


def orbit_around(camera: Camera, point) -> OrbitCamera:
    """An orbit camera round ``point`` from where ``camera`` stands (it turns to face the point)."""
    eye = np.asarray(camera.position, float)
    offset = eye - np.asarray(point, float)
    distance = float(np.linalg.norm(offset))
    if distance < 1e-9:
        return orbit_from_camera(camera, 1.0)
    offset /= distance
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, offset[1]))))
    azimuth = math.degrees(math.atan2(offset[0], offset[2]))
    return OrbitCamera(
        target=tuple(float(c) for c in point), azimuth=azimuth, elevation=max(-89.0, min(89.0, elevation)),
        distance=distance, fov=camera.fov, near=camera.near, far=camera.far,
    )
