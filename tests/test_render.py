"""Renderer mechanics on a real EGL context (llvmpipe here): gizmos, additive coloured lights,
the debug views, the technique override and an unknown technique, stats and viewports, a bad
texture. What each technique draws is tests/test_techniques.py. No test may leave a GL error
behind (tests/conftest.py checks every test that uses ``egl_renderer``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gl_images import coverage, luminance

from bumptool.errors import InputError
from bumptool.preprocess import primitives
from bumptool.render.camera import OrbitCamera
from bumptool.render.scene import Light, Scene, SceneObject, Transform, default_scene

W, H = 256, 192
BACKGROUND = (0.0, 0.0, 0.0)
NO_FALLOFF = (1.0, 0.0, 0.0)


@pytest.fixture
def renderer(egl_renderer):
    return egl_renderer  # tests/conftest.py: one EGL context for the module, derived maps cached aside


# ------------------------------------------------------------------------------- helpers


def grid(size: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) texel centres in [0, 1), row 0 = top of the image (v = 1)."""
    t = (np.arange(size) + 0.5) / size
    return np.meshgrid(t, t[::-1])


def bumps(size: int = 256, periods: int = 4) -> np.ndarray:
    """A smooth tileable relief: h in [0, 1]."""
    u, v = grid(size)
    return (0.5 + 0.25 * (np.sin(2 * np.pi * periods * u) + np.sin(2 * np.pi * periods * v))).astype(np.float32)


def grey(size: int = 8, level: int = 180) -> np.ndarray:
    return np.full((size, size, 3), level, np.uint8)


def wall(mesh=None, **kwargs) -> SceneObject:
    """A plane standing up to face +Z (the default camera), 2 x 2 units, centred at the origin."""
    fields = dict(
        name="wall",
        mesh=mesh if mesh is not None else primitives.plane(),
        transform=Transform(rotation=(90.0, 0.0, 0.0)),
        textures={"diffuse": grey()},
        technique="basic",
    )
    fields.update(kwargs)
    return SceneObject(**fields)


def scene_of(*objects: SceneObject, lights=None, ambient: float = 0.05) -> Scene:
    scene = Scene(objects=list(objects), lights=lights or [Light((0.0, 0.0, 3.0), attenuation=NO_FALLOFF)])
    scene.background = BACKGROUND
    scene.lighting.ambient = ambient
    return scene


def mask_of(image: np.ndarray, colour=BACKGROUND, tolerance: int = 3) -> np.ndarray:
    """Pixels that are NOT ``colour``."""
    return coverage(image, colour, tolerance)


def render(renderer, scene, camera=None, size=(W, H), **options):
    image, stats = renderer.render_image(scene, size, camera, **options)
    for entry in stats.objects:
        assert entry.error is None, entry.error
    return image, stats


def front_camera(distance: float = 2.6, **kwargs) -> OrbitCamera:
    return OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=distance, **kwargs)


# -------------------------------------------------------------------------- gizmos, lights


def test_default_scene_and_gizmos(renderer):
    scene = default_scene()
    camera = OrbitCamera(target=(0.0, 1.0, 0.0), azimuth=0.0, elevation=10.0, distance=11.0, fov=45.0)
    with_gizmos, _ = render(renderer, scene, camera, gizmos=True, technique="basic")
    without, _ = render(renderer, scene, camera, technique="basic")
    changed = np.abs(with_gizmos.astype(int) - without.astype(int)).max(axis=2) > 30
    assert changed.sum() > 4  # two small spheres in the lights' colours
    # Both lights are near white: the gizmo pixels are bright.
    assert luminance(with_gizmos)[changed].mean() > 200



def test_lights_are_additive_and_coloured(renderer):
    red = Light((0.0, 0.0, 2.0), colour=(1.0, 0.0, 0.0), attenuation=NO_FALLOFF)
    blue = Light((0.0, 0.0, 2.0), colour=(0.0, 0.0, 1.0), attenuation=NO_FALLOFF)
    target = wall(textures={"diffuse": grey(level=255)})
    one, _ = render(renderer, scene_of(target, lights=[red], ambient=0.0), front_camera())
    two, _ = render(renderer, scene_of(target, lights=[red, blue], ambient=0.0), front_camera())
    centre = (slice(H // 2 - 5, H // 2 + 5), slice(W // 2 - 5, W // 2 + 5))
    r1 = one[centre].reshape(-1, 3).mean(axis=0)
    r2 = two[centre].reshape(-1, 3).mean(axis=0)
    assert r1[0] > 150 and r1[2] < 5  # red only
    assert abs(r2[0] - r1[0]) < 2 and r2[2] > 150  # blue added, red unchanged



# ------------------------------------------------------------------------------ debug views


def test_debug_views_show_the_frame(renderer):
    scene = scene_of(wall())
    camera = front_camera()
    centre = (slice(H // 2 - 4, H // 2 + 4), slice(W // 2 - 4, W // 2 + 4))

    def colour(view, mesh=None):
        s = scene_of(wall(mesh=mesh))
        image, _ = render(renderer, s, camera, debug_view=view)
        return image[centre].reshape(-1, 3).mean(axis=0) / 255.0

    # The wall: plane rotated +90 deg about X: normal +Y -> +Z, tangent +X, bitangent (-Z) -> +Y.
    assert np.allclose(colour("normal"), (0.5, 0.5, 1.0), atol=0.02)
    assert np.allclose(colour("tangent"), (1.0, 0.5, 0.5), atol=0.02)
    assert np.allclose(colour("bitangent"), (0.5, 1.0, 0.5), atol=0.02)
    assert colour("handedness")[1] > 0.7  # green: w = +1
    plain = primitives.plane()
    mirrored = plain.copy(uvs=np.stack([1.0 - plain.uvs[:, 0], plain.uvs[:, 1]], axis=1))
    assert colour("handedness", mirrored)[0] > 0.8  # red: w = -1
    assert np.allclose(colour("tangent", mirrored), (0.0, 0.5, 0.5), atol=0.02)  # along -X
    assert np.allclose(colour("bitangent", mirrored), (0.5, 1.0, 0.5), atol=0.02)  # still +v
    checker, _ = render(renderer, scene, camera, debug_view="uv_checker")
    assert len(np.unique(checker[mask_of(checker)].reshape(-1, 3) // 16, axis=0)) > 8
    # Views a technique does not declare fall back to the lit image.
    lit, _ = render(renderer, scene, camera)
    layers, _ = render(renderer, scene, camera, debug_view="pom_layers")
    assert np.array_equal(lit, layers)
    heat, _ = render(renderer, scene_of(wall(textures={"diffuse": grey(), "height": bumps()}, technique="parallax")),
                     OrbitCamera(elevation=60.0, distance=2.6), debug_view="pom_layers")
    assert np.ptp(heat[mask_of(heat)].reshape(-1, 3), axis=0).max() > 60  # a varying heat map


# ------------------------------------------------------------- technique choice, stats, errors


def test_technique_override_and_unknown_technique(renderer):
    scene = scene_of(wall(technique="no_such_technique"))
    image, stats = renderer.render_image(scene, (64, 48), front_camera())
    assert "unknown technique 'no_such_technique'" in stats.objects[0].error
    assert not mask_of(image).any()  # skipped, nothing drawn
    image, stats = renderer.render_image(scene, (64, 48), front_camera(), technique="basic")
    assert stats.objects[0].error is None and mask_of(image).mean() > 0.3


def test_stats_and_viewports(renderer):
    scene = default_scene()
    fbo = renderer.offscreen((200, 100))
    left = renderer.draw(scene, framebuffer=fbo, viewport=(0, 0, 100, 100), technique="basic")
    right = renderer.draw(scene, framebuffer=fbo, viewport=(100, 0, 100, 100), technique="normal", clear=True)
    image = renderer.read(fbo)
    assert left.viewport == (0, 0, 100, 100) and right.viewport == (100, 0, 100, 100)
    assert [o.name for o in left.objects] == ["plane", "sphere", "teapot"]
    assert left.primitives == sum(o.primitives for o in left.objects) > 0
    assert left.cpu_ms > 0 and left.gpu_ms is not None and left.gpu_ms >= 0
    assert mask_of(image[:, :100], scene.background, 6).any() and mask_of(image[:, 100:], scene.background, 6).any()
    assert not np.array_equal(image[:, :100], image[:, 100:])
    empty = renderer.draw(scene, framebuffer=fbo, viewport=(0, 0, 0, 0))  # a minimised window
    assert empty.objects == [] and empty.primitives == 0
    assert math.isfinite(left.cpu_ms)


def test_a_bad_texture_skips_its_object_only(renderer, tmp_path):
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    scene = scene_of(wall(textures={"diffuse": broken}), wall(name="good", transform=Transform(position=(0.0, 0.0, -1.0),
                                                                                          rotation=(90.0, 0.0, 0.0))))
    image, stats = renderer.render_image(scene, (64, 48), front_camera())
    bad, good = stats.objects
    assert "broken.png" in bad.error and good.error is None and good.primitives == 2
    assert mask_of(image).mean() > 0.1
    with pytest.raises(InputError, match="broken.png"):
        renderer.prepare(scene)  # up-front loading (render, bench) reports it as a user error
