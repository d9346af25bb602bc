"""Scenes written as files for the relief plugin's tests (a grid plane OBJ, height and diffuse
PNGs, a scene TOML) and image measures, so the tests use nothing but bumptool's public API."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def grid_obj(path: Path, quads: int = 32, size: float = 2.0) -> Path:
    """A square grid plane in the XY plane facing +Z, ``quads`` x ``quads`` quads, u along +X and
    v along +Y (so the tangent is +X), as a Wavefront OBJ."""
    t = np.linspace(0.0, 1.0, quads + 1)
    v, u = np.meshgrid(t, t, indexing="ij")
    lines = [f"v {(a - 0.5) * size:.6f} {(b - 0.5) * size:.6f} 0" for a, b in zip(u.ravel(), v.ravel(), strict=True)]
    lines += [f"vt {a:.6f} {b:.6f}" for a, b in zip(u.ravel(), v.ravel(), strict=True)]
    lines.append("vn 0 0 1")
    row = quads + 1
    for i in range(quads):
        for j in range(quads):
            a, b, c, d = i * row + j + 1, i * row + j + 2, (i + 1) * row + j + 2, (i + 1) * row + j + 1
            lines.append(f"f {a}/{a}/1 {b}/{b}/1 {c}/{c}/1")
            lines.append(f"f {a}/{a}/1 {c}/{c}/1 {d}/{d}/1")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_height(path: Path, height: np.ndarray) -> Path:
    """A height map in [0, 1] (row 0 = the top of the image = v 1) as a 16-bit grey PNG."""
    from PIL import Image

    Image.fromarray(np.round(np.clip(height, 0.0, 1.0) * 65535.0).astype(np.uint16)).save(path)
    return path


def write_checker(path: Path, size: int = 512, checks: int = 8) -> Path:
    from PIL import Image

    y, x = np.mgrid[0:size, 0:size] * checks // size
    grey = np.where((x + y) % 2 == 0, 200, 90).astype(np.uint8)
    Image.fromarray(np.repeat(grey[:, :, None], 3, axis=2)).save(path)
    return path


def texel_uv(size: int) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) at the texel centres of a size x size map, row 0 at the top (v = 1)."""
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    return x, 1.0 - y


def scene_file(folder: Path, height: np.ndarray, *, elevation: float, light=(-3.0, 1.5, 2.5),
               depth: float = 0.08, midlevel: float = 1.0, fov: float = 10.0, ambient: float = 0.1) -> Path:
    """A scene of one grid plane carrying ``height`` and a checker, seen through a long lens from
    ``elevation`` degrees off its normal (the plane fills the frame: no silhouette), one light
    without attenuation, no specular."""
    folder.mkdir(parents=True, exist_ok=True)
    grid_obj(folder / "grid.obj")
    write_height(folder / "height.png", height)
    write_checker(folder / "diffuse.png")
    text = f"""
background = [0.0, 0.0, 0.0]

[camera]
mode = "orbit"
target = [0.0, 0.0, 0.0]
azimuth = 0.0
elevation = {elevation}
distance = 3.2
fov = {fov}

[lighting]
ambient = {ambient}
specular = 0.0

[[lights]]
position = [{light[0]}, {light[1]}, {light[2]}]
intensity = 1.0
attenuation = [1.0, 0.0, 0.0]

[[objects]]
name = "grid"
mesh = "grid.obj"
textures = {{ height = "height.png", diffuse = "diffuse.png" }}
relief_depth = {depth}
relief_midlevel = {midlevel}
"""
    path = folder / "scene.toml"
    path.write_text(text)
    return path


def grey(image: np.ndarray) -> np.ndarray:
    return image.astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    from skimage.metrics import structural_similarity

    return float(structural_similarity(grey(a), grey(b), data_range=255.0))


def save(folder: Path, name: str, image: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(image).save(folder / f"{name}.png")
