"""Where the viewer puts and moves lights: new lights apart from the others, an orbiting light, a light dragged on screen, a headlight.

Pure numpy on :class:`bumptool.render.camera.Camera` and light positions ((3,) world points).
"""

from __future__ import annotations

import math

import numpy as np

from bumptool.render.camera import Camera

RING_SLOTS = 12  # candidate places on each ring round the line of sight
RINGS = (0.45, 0.25, 0.65)  # ring radii, as fractions of the half-height of the view at that depth


def place_apart(camera: Camera, center, radius: float, existing) -> np.ndarray:
    """A place for a new light: half-way from the eye to the scene's centre, on a ring round the
    line of sight (so it is in view and in front of what it lights), at the candidate farthest
    from every ``existing`` light position (the first candidate when there is none)."""
    eye = np.asarray(camera.position, float)
    distance = max(float(np.linalg.norm(np.asarray(center, float) - eye)), radius)
    depth = 0.5 * distance
    base = eye + depth * camera.forward
    half = depth * math.tan(math.radians(camera.fov) / 2.0)
    candidates = [
        base + ring * half * (math.cos(a) * camera.up + math.sin(a) * camera.right)
        for ring in RINGS
        for a in (2.0 * math.pi * k / RING_SLOTS for k in range(RING_SLOTS))
    ]
    points = np.asarray(candidates)
    others = np.asarray(list(existing), float).reshape(-1, 3)
    if len(others) == 0:
        return points[0]
    nearest = np.linalg.norm(points[:, None, :] - others[None, :, :], axis=2).min(axis=1)
    return points[int(np.argmax(nearest))]


def orbit_position(position, center, degrees: float) -> np.ndarray:
    """``position`` turned ``degrees`` round the vertical axis through ``center`` (counter-clockwise seen from above)."""
    p = np.asarray(position, float) - np.asarray(center, float)
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    turned = np.array([c * p[0] + s * p[2], p[1], -s * p[0] + c * p[2]])
    return turned + np.asarray(center, float)


def drag_on_screen(position, camera: Camera, dx: float, dy: float, view_height: float) -> np.ndarray:
    """``position`` moved in the plane facing the camera so that it follows a drag of (dx, dy)
    window pixels (y down) in a view ``view_height`` pixels tall."""
    p = np.asarray(position, float)
    depth = float(np.dot(p - np.asarray(camera.position, float), camera.forward))
    per_pixel = 2.0 * max(depth, 1e-6) * math.tan(math.radians(camera.fov) / 2.0) / max(view_height, 1.0)
    return p + per_pixel * (dx * camera.right - dy * camera.up)


def headlight_position(camera: Camera, radius: float) -> np.ndarray:
    """Just behind the eye (so its gizmo is never drawn), lighting what the camera looks at."""
    return np.asarray(camera.position, float) - 0.02 * radius * camera.forward
