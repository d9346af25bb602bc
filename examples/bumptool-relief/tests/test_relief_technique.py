"""Tests for the relief technique (pytest, headless OpenGL through EGL; Mesa llvmpipe will do).

Ground truth is the real displaced geometry (bumptool's tessellated ``displacement``) for the
relief itself, and a ray march in numpy over the same analytic height field for the shadows.
Every image is written to the test's temporary folder (shown with ``pytest -s``) to be looked at.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from relief_scenes import save, scene_file, ssim, texel_uv

from bumptool.testing import render_technique

SIZE = (224, 224)
DEPTH = 0.08


def sines(size: int = 512, periods: int = 6) -> np.ndarray:
    """h = 0.5 + 0.5 sin(2 pi periods u) sin(2 pi periods v)."""
    u, v = texel_uv(size)
    return 0.5 + 0.5 * np.sin(2 * periods * np.pi * u) * np.sin(2 * periods * np.pi * v)


def test_relief_renders_the_default_scene(bumptool_context):  # the fixture fails the test on a GL error
    image = render_technique("relief", size=(96, 64), ctx=bumptool_context)
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8
    background = image[0, 0].astype(int)
    drawn = np.any(np.abs(image.astype(int) - background) > 8, axis=2)
    assert drawn.mean() > 0.05  # the plane, sphere and teapot were drawn


@pytest.mark.parametrize("off_normal", [5.0, 60.0])
def test_relief_matches_displacement_like_parallax(tmp_path, bumptool_context, off_normal):
    """The same relief (D = 0.08, m = 1) on a 2 x 2 grid plane of 32 x 32 quads: relief mapping
    agrees with the displaced geometry at least as well as parallax occlusion mapping does.
    Shadows are off here (displacement casts none); this light casts none on this field anyway."""
    scene = scene_file(tmp_path / "scene", sines(), elevation=off_normal, depth=DEPTH)
    images = {
        name: render_technique(name, scene=scene, params=params, size=SIZE, ctx=bumptool_context)
        for name, params in [("displacement", None), ("parallax", None), ("basic", None),
                             ("relief", {"self_shadow": False})]
    }
    for name, image in images.items():
        save(tmp_path, f"{name}-{off_normal:g}", image)
    scores = {name: ssim(image, images["displacement"]) for name, image in images.items()}
    print(f"SSIM vs displacement at {off_normal:g} deg: " + ", ".join(f"{k} {v:.4f}" for k, v in scores.items()))
    assert scores["relief"] >= 0.95
    assert scores["relief"] >= scores["parallax"] - 0.005
    assert scores["basic"] < 0.8  # the relief is what makes them agree
    # a relief of twice the depth is visibly another surface: the comparison can fail
    deeper = render_technique("relief", scene=scene, params={"self_shadow": False, "height_scale": 2 * DEPTH},
                              size=SIZE, ctx=bumptool_context)
    assert ssim(deeper, images["displacement"]) < scores["relief"] - 0.03


# ----------------------------------------------------------------------------------- shadows

BUMP_DEPTH = 0.1
SIGMA = 0.08  # world units; the plane is 2 x 2, so sigma / 2 in UV


def bump(size: int = 512) -> np.ndarray:
    """One Gaussian bump of height 1 at the plane's centre, 0 around it."""
    u, v = texel_uv(size)
    r2 = ((u - 0.5) ** 2 + (v - 0.5) ** 2) * 4.0  # world units squared
    return np.exp(-r2 / (2 * SIGMA**2))


def bump_height_world(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The relief's surface height (world, along +Z) at world (x, y): (h - m) D with m = 1."""
    return (np.exp(-(x**2 + y**2) / (2 * SIGMA**2)) - 1.0) * BUMP_DEPTH


def pixel_world(size: tuple[int, int], fov: float, distance: float = 3.2) -> tuple[np.ndarray, np.ndarray]:
    """World (x, y) on the plane z = 0 at each pixel centre of a face-on view (row 0 at the top)."""
    w, h = size
    half = math.tan(math.radians(fov) / 2) * distance
    y, x = np.mgrid[0:h, 0:w] + 0.5
    return (x / w * 2 - 1) * half * w / h, (1 - y / h * 2) * half


def bump_normal_world(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The relief surface's unit normal at world (x, y), (..., 3)."""
    z = bump_height_world(x, y) + BUMP_DEPTH  # the Gaussian part
    dzdx, dzdy = -x / SIGMA**2 * z, -y / SIGMA**2 * z
    n = np.stack([-dzdx, -dzdy, np.ones_like(x)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def shadowed_truth(x: np.ndarray, y: np.ndarray, light: np.ndarray) -> np.ndarray:
    """True where the ray from the relief surface toward the (distant) light meets the relief."""
    z = bump_height_world(x, y)
    direction = light / np.linalg.norm(light)
    blocked = np.zeros(x.shape, bool)
    reach = -z.min() / direction[2]  # m = 1: the mesh plane z = 0 is the relief's top
    for t in np.linspace(reach / 400, reach, 400):
        px, py, pz = x + direction[0] * t, y + direction[1] * t, z + direction[2] * t
        blocked |= bump_height_world(px, py) > pz + 1e-4
    return blocked


def linear(image: np.ndarray) -> np.ndarray:
    """sRGB-encoded uint8 to linear light, averaged over the channels."""
    c = image.astype(np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).mean(axis=2)


def shadow_scene(tmp_path, name: str, light) -> object:
    return scene_file(tmp_path / name, bump(), elevation=0.0, light=light, depth=BUMP_DEPTH, fov=12.0, ambient=0.1)


def lit_share(tmp_path, scene, name, ctx, **params) -> np.ndarray:
    """The linear light with self-shadowing (``params``) over the light without it."""
    on = render_technique("relief", scene=scene, params={"self_shadow": True, **params}, size=SIZE, ctx=ctx)
    off = render_technique("relief", scene=scene, params={"self_shadow": False}, size=SIZE, ctx=ctx)
    save(tmp_path, f"{name}-shadow-on", on)
    save(tmp_path, f"{name}-shadow-off", off)
    return linear(on) / np.maximum(linear(off), 1e-4)


def test_self_shadowing_darkens_the_lee_side_of_a_bump_for_a_grazing_light(tmp_path, bumptool_context):
    """A light 15 degrees above the horizon, from -X: the bump's shadow falls on +X. The shadow
    rendered with hard shadows (light_size 0) covers the pixels a numpy ray march over the same
    analytic surface says it should, among the pixels whose surface faces the light (N.L > 0.1;
    where it faces away both renders are dark anyway)."""
    elevation = math.radians(15.0)
    light = 100.0 * np.array([-math.cos(elevation), 0.0, math.sin(elevation)])
    scene = shadow_scene(tmp_path, "grazing", light)
    share = lit_share(tmp_path, scene, "grazing", bumptool_context, light_size=0.0)
    x, y = pixel_world(SIZE, 12.0)
    truth = shadowed_truth(x, y, light)
    facing = bump_normal_world(x, y) @ (light / np.linalg.norm(light)) > 0.1
    # shadowed: only the ambient term is left (0.1 against 0.1 + N.L >= 0.2 lit)
    rendered = share < 0.6
    iou = float((truth & rendered & facing).sum() / max(((truth | rendered) & facing).sum(), 1))
    lee, windward = facing & (x > 0.02), facing & (x < -0.02)
    print(f"grazing light: shadowed share of the lee side {rendered[lee].mean():.3f} "
          f"(truth {truth[lee].mean():.3f}), windward {rendered[windward].mean():.4f}; IoU {iou:.3f}")
    assert truth[lee].mean() > 0.1  # the configuration does cast a shadow
    assert iou >= 0.85
    assert rendered[windward].mean() < 0.005  # nothing on the side facing the light
    # a light of some size gives a penumbra: partly lit pixels, where hard shadows have few
    soft = lit_share(tmp_path, scene, "grazing-soft", bumptool_context, light_size=8.0)
    partial_hard = float(((share > 0.3) & (share < 0.8) & facing).mean())
    partial_soft = float(((soft > 0.3) & (soft < 0.8) & facing).mean())
    print(f"penumbra share: light_size 0: {partial_hard:.4f}, 8 deg: {partial_soft:.4f}")
    assert partial_soft > 2 * partial_hard + 0.005


def test_self_shadowing_leaves_an_overhead_light_alone(tmp_path, bumptool_context):
    light = np.array([0.0, 0.0, 100.0])
    scene = shadow_scene(tmp_path, "overhead", light)
    share = lit_share(tmp_path, scene, "overhead", bumptool_context)
    x, y = pixel_world(SIZE, 12.0)
    assert not shadowed_truth(x, y, light).any()
    print(f"overhead light: least lit share {share.min():.3f}, pixels darkened by > 2%: {(share < 0.98).mean():.4f}")
    assert (share < 0.98).mean() < 0.002


# --------------------------------------------------------------------------------- flat map


def test_a_flat_height_map_renders_like_basic(tmp_path, bumptool_context):
    """A white (h = 1) map with midlevel 1: the relief's surface is the mesh itself."""
    flat = np.ones((64, 64))
    for off_normal in (0.0, 60.0):
        scene = scene_file(tmp_path / f"flat-{off_normal:g}", flat, elevation=off_normal)
        relief = render_technique("relief", scene=scene, size=SIZE, ctx=bumptool_context)
        basic = render_technique("basic", scene=scene, size=SIZE, ctx=bumptool_context)
        save(tmp_path, f"flat-relief-{off_normal:g}", relief)
        save(tmp_path, f"flat-basic-{off_normal:g}", basic)
        difference = np.abs(relief.astype(int) - basic.astype(int))
        print(f"flat map at {off_normal:g} deg: max difference {difference.max()}, SSIM {ssim(relief, basic):.4f}")
        assert difference.max() <= 2 and ssim(relief, basic) >= 0.995


# ------------------------------------------------------------------------------ installed


def _installed() -> bool:
    from importlib.metadata import entry_points

    return any(ep.name == "relief" and ep.value == "bumptool_relief" for ep in entry_points(group="bumptool"))


@pytest.mark.skipif(not _installed(), reason="bumptool-relief is not installed (pip install -e examples/bumptool-relief)")
def test_installed_it_is_listed_and_drawn_by_technique_all(tmp_path):
    """As installed by pip: `bumptool plugins --json` lists it with its distribution, and
    `render --technique all` draws a relief panel without error."""
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if not k.startswith("BUMPTOOL_PLUGIN")}
    env["BUMPTOOL_CACHE"] = str(tmp_path / "cache")

    def bumptool(*args):
        result = subprocess.run([sys.executable, "-m", "bumptool", *args], cwd=tmp_path, env=env,
                                capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr
        return json.loads(result.stdout)

    record = {r["name"]: r for r in bumptool("plugins", "--json")}["relief"]
    assert record["distribution"] == "bumptool-relief" and record["version"] == "0.1.0"
    assert record["techniques"] == ["relief"] and record["status"] == "ok" and not record["warnings"]
    summary = bumptool("render", "--technique", "all", "--size", "96x60", "--out", "all.png", "--json")
    panels = {t["technique"]: t for t in summary["techniques"]}
    assert panels["relief"]["error"] is None and panels["relief"]["primitives"] > 0
    names = list(panels)  # listing order: relief (order 1000) after the built-ins (10..50)
    assert names.index("relief") > max(names.index(b) for b in ("basic", "normal", "parallax", "displacement"))
