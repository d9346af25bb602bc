"""Cameras as plain numpy: an orbit camera and a free-look camera sharing one view matrix.

Conventions: right-handed world, Y up. ``yaw`` 0 looks along -Z, positive yaw turns right
(towards +X); ``pitch`` positive looks up. Angles in degrees. Matrices are (4, 4) float32,
row-major numpy arrays for column vectors (``clip = P @ V @ world``); upload them transposed
(``matrix.T.tobytes()``) or through :func:`gl_bytes`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

UP = np.array([0.0, 1.0, 0.0])
FRAMING_FOV = 35.0  # degrees: the field of view of the camera that frames a scene (frame_bounds)


def gl_bytes(matrix: np.ndarray) -> bytes:
    """Column-major float32 bytes of a matrix, as GL uniforms expect."""
    return np.ascontiguousarray(np.asarray(matrix, dtype=np.float32).T).tobytes()


def forward_from_angles(yaw: float, pitch: float) -> np.ndarray:
    """Unit view direction for yaw and pitch (degrees)."""
    y, p = math.radians(yaw), math.radians(pitch)
    return np.array([math.sin(y) * math.cos(p), math.sin(p), -math.cos(y) * math.cos(p)])


def angles_from_forward(forward) -> tuple[float, float]:
    """(yaw, pitch) in degrees of a view direction (inverse of :func:`forward_from_angles`)."""
    f = np.asarray(forward, dtype=float)
    f = f / max(np.linalg.norm(f), 1e-12)
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, f[1]))))
    yaw = math.degrees(math.atan2(f[0], -f[2]))
    return yaw, pitch


def view_matrix(position, forward, up=UP) -> np.ndarray:
    """World → camera (look along ``forward`` from ``position``), (4, 4) float32."""
    eye = np.asarray(position, dtype=float)
    f = np.asarray(forward, dtype=float)
    f = f / max(np.linalg.norm(f), 1e-12)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:  # looking straight up or down: pick any side vector
        s = np.cross(f, np.array([0.0, 0.0, -1.0 if f[1] > 0 else 1.0]))
    s = s / np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.identity(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m.astype(np.float32)


def look_at(eye, target, up=UP) -> np.ndarray:
    return view_matrix(eye, np.asarray(target, float) - np.asarray(eye, float), up)


def perspective(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """OpenGL perspective projection (depth −1..1), fov_y in degrees."""
    f = 1.0 / math.tan(math.radians(fov_y) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / max(aspect, 1e-9)
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m.astype(np.float32)


@dataclass
class Camera:
    """A free-look camera: position, yaw, pitch (degrees), vertical field of view and clip planes.

    ``near``/``far`` of None are chosen by the renderer from the scene's bounds.
    """

    position: tuple[float, float, float] = (0.0, 0.0, 5.0)
    yaw: float = 0.0
    pitch: float = 0.0
    fov: float = 45.0
    near: float | None = None
    far: float | None = None

    @property
    def forward(self) -> np.ndarray:
        return forward_from_angles(self.yaw, self.pitch)

    @property
    def right(self) -> np.ndarray:
        s = np.cross(self.forward, UP)
        n = np.linalg.norm(s)
        return s / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])

    @property
    def up(self) -> np.ndarray:
        return np.cross(self.right, self.forward)

    def view_matrix(self) -> np.ndarray:
        return view_matrix(self.position, self.forward)

    def projection_matrix(self, aspect: float, near: float = 0.05, far: float = 200.0) -> np.ndarray:
        return perspective(self.fov, aspect, self.near or near, self.far or far)

    def move(self, forward: float = 0.0, right: float = 0.0, up: float = 0.0) -> Camera:
        """Fly: move along the view direction, its right vector and world up (in place)."""
        p = np.asarray(self.position, float) + forward * self.forward + right * self.right + up * UP
        self.position = tuple(float(c) for c in p)
        return self

    def turn(self, dyaw: float, dpitch: float) -> Camera:
        """Mouse look (in place); pitch is kept within ±89°."""
        self.yaw = (self.yaw + dyaw + 180.0) % 360.0 - 180.0
        self.pitch = max(-89.0, min(89.0, self.pitch + dpitch))
        return self

    def copy(self, **changes) -> Camera:
        return replace(self, **changes)

    @classmethod
    def looking_at(cls, position, target, **kwargs) -> Camera:
        yaw, pitch = angles_from_forward(np.asarray(target, float) - np.asarray(position, float))
        return cls(position=tuple(float(c) for c in position), yaw=yaw, pitch=pitch, **kwargs)

    def to_dict(self) -> dict:
        return {"mode": "free", "position": list(self.position), "yaw": self.yaw, "pitch": self.pitch, "fov": self.fov}


@dataclass
class OrbitCamera:
    """Azimuth and elevation (degrees) and distance around a target.

    Azimuth 0 puts the camera on the target's +Z side; positive azimuth moves it towards +X;
    positive elevation raises it. :meth:`camera` gives the equivalent free-look :class:`Camera`.
    """

    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    azimuth: float = 0.0
    elevation: float = 20.0
    distance: float = 6.0
    fov: float = 45.0
    near: float | None = None
    far: float | None = None

    @property
    def position(self) -> np.ndarray:
        a, e = math.radians(self.azimuth), math.radians(self.elevation)
        offset = np.array([math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e)])
        return np.asarray(self.target, float) + self.distance * offset

    def camera(self) -> Camera:
        return Camera(
            position=tuple(float(c) for c in self.position),
            yaw=-self.azimuth,
            pitch=-self.elevation,
            fov=self.fov,
            near=self.near,
            far=self.far,
        )

    def view_matrix(self) -> np.ndarray:
        return self.camera().view_matrix()

    def rotate(self, dazimuth: float, delevation: float) -> OrbitCamera:
        self.azimuth = (self.azimuth + dazimuth + 180.0) % 360.0 - 180.0
        self.elevation = max(-89.0, min(89.0, self.elevation + delevation))
        return self

    def zoom(self, factor: float) -> OrbitCamera:
        self.distance = max(1e-3, self.distance * factor)
        return self

    def copy(self, **changes) -> OrbitCamera:
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return {
            "mode": "orbit",
            "target": list(self.target),
            "azimuth": self.azimuth,
            "elevation": self.elevation,
            "distance": self.distance,
            "fov": self.fov,
        }


def as_camera(camera: Camera | OrbitCamera) -> Camera:
    """A free-look Camera for either kind."""
    return camera.camera() if isinstance(camera, OrbitCamera) else camera


def frame_bounds(
    lo: np.ndarray,
    hi: np.ndarray,
    aspect: float,
    azimuth: float = 0.0,
    elevation: float = 15.0,
    fov: float = FRAMING_FOV,
    margin: float = 1.08,
) -> OrbitCamera:
    """An orbit camera around the bounds' centre, just far enough that all eight corners of
    the box are in view (with ``margin``)."""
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


__all__ = [
    "FRAMING_FOV",
    "Camera",
    "OrbitCamera",
    "angles_from_forward",
    "as_camera",
    "forward_from_angles",
    "frame_bounds",
    "gl_bytes",
    "look_at",
    "perspective",
    "view_matrix",
]
