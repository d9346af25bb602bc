"""Screen-space adaptive tessellation (the displacement plugin's default LOD), on a real EGL context.

What is measured: the primitives generated (GL query) follow the viewport and target_edge_px and
stay within the per-object goal at 64 x 64; the image stays close (SSIM) to the dense distance
LOD's; culling drops off-screen and hidden back-facing patches without changing a pixel; a closed
mesh seen from inside keeps its back faces; the level range is the budget's clamp. Crack-freedom
is test_techniques.test_displaced_sphere_is_watertight (it renders the default, screen, mode).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gl_images import render_saved

from bumptool.render.camera import OrbitCamera
from bumptool.render.renderer import Renderer
from bumptool.render.scene import Scene, Transform, default_lights, default_scene

DENSE = {"lod_mode": "distance", "cull_patches": False}  # the report's LOD, every patch drawn


class GL:
    """The module's renderer (tests/conftest.py: ``egl_renderer``), anisotropic filtering off,
    and a folder for the images."""

    def __init__(self, renderer: Renderer, folder: Path) -> None:
        renderer.anisotropy = 0.0  # for the textures it creates from now on: this module's all
        self.renderer = renderer
        self.folder = folder

    def render(self, scene: Scene, size, name: str, params: dict | None = None):
        for obj in scene.objects:
            obj.params.clear()
            obj.params.update(params or {})
        return render_saved(self.renderer, scene, self.folder, name, size, technique="displacement")


@pytest.fixture(scope="module")
def gl(egl_renderer, tmp_path_factory):
    bench = GL(egl_renderer, tmp_path_factory.mktemp("tessellation"))
    print(f"\nimages in {bench.folder}")
    return bench


def alone(name: str, distance: float = 3.0, azimuth: float = 20.0, elevation: float = 25.0) -> Scene:
    obj = default_scene().object(name)
    obj = obj.copy(transform=Transform(rotation=obj.transform.rotation, scale=obj.transform.scale))
    camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=azimuth, elevation=elevation, distance=distance)
    return Scene(objects=[obj], lights=default_lights(), camera=camera)


def test_primitives_follow_the_viewport_and_stay_within_the_goal_at_64(gl):
    """The default scene: primitives grow with the viewport (320 x 180 -> 640 x 360, the same
    framing), at 64 x 64 each object stays at or under 20 000 (issue 11), and the distance LOD
    generates many more."""
    scene = default_scene()
    counts, dense = {}, {}
    for size in ((64, 64), (320, 180), (640, 360)):
        _, stats = gl.render(scene, size, f"viewport-{size[0]}")
        counts[size[0]] = [o.primitives for o in stats.objects]
        _, stats = gl.render(scene, size, f"viewport-{size[0]}-dense", DENSE)
        dense[size[0]] = stats.primitives
    print(f"screen LOD per object {counts}; distance LOD totals {dense}")
    assert max(counts[64]) <= 20_000
    assert sum(counts[320]) < sum(counts[640]) < 0.5 * dense[640]
    assert sum(counts[64]) < 0.2 * dense[64]


def test_primitives_follow_target_edge_px(gl):
    """The plane alone, near, 256 x 256, where levels lie inside the budget's range: halving the
    target edge length doubles every level, so the triangles (~ level^2) grow about 4x; the count
    falls monotonically as the target grows."""
    scene = alone("plane", distance=2.5)
    counts = {}
    for target in (2.0, 4.0, 8.0):
        _, stats = gl.render(scene, (256, 256), f"target-{target:g}", {"target_edge_px": target})
        counts[target] = stats.primitives
    print(f"plane primitives by target_edge_px: {counts}")
    assert counts[2.0] > counts[4.0] > counts[8.0]
    assert 2.8 <= counts[2.0] / counts[4.0] <= 4.5


def test_image_matches_dense_tessellation(gl):
    """Each default mesh alone, filling a 256 x 256 view, displaced by smooth noise raised out
    (depth 0.1, midlevel 0.5: silhouettes and shading both move; smooth enough that the dense
    tessellation resolves it on the teapot's handle and spout, whose UV charts are small): the
    screen LOD (default 3 px edges) against the dense distance LOD (the level range's top
    everywhere this near): SSIM >= 0.98 with at most 60 % of the primitives (the teapot's budget
    tops out at level 3). (The default scene at 1280 x 720, with the texture sets' fine grooves:
    benchmarks/bench_tess.py.)"""
    from scipy import ndimage
    from skimage.metrics import structural_similarity

    rng = np.random.default_rng(3)
    noise = ndimage.gaussian_filter(rng.random((64, 64)), 4.0, mode="wrap")
    noise = ((noise - noise.min()) / np.ptp(noise)).astype(np.float32)
    for name in ("plane", "sphere", "teapot"):
        scene = alone(name, distance=3.2)
        obj = scene.objects[0]
        scene.objects[0] = obj.copy(textures={"diffuse": np.full((4, 4, 3), 200, np.uint8), "height": noise},
                                    texture_set=None, relief_depth=0.1, relief_midlevel=0.5)
        adaptive, a = gl.render(scene, (256, 256), f"ssim-{name}-screen")
        dense, d = gl.render(scene, (256, 256), f"ssim-{name}-dense", DENSE)
        score = structural_similarity(adaptive, dense, channel_axis=2)
        print(f"{name}: SSIM {score:.4f}; primitives {a.primitives} vs dense {d.primitives}")
        assert score >= 0.98
        assert a.primitives < 0.6 * d.primitives


def test_off_screen_object_generates_no_primitives(gl):
    """The camera turned away from the sphere (target 10 units beside it): with culling no
    patch is tessellated; without, every patch is."""
    scene = alone("sphere")
    scene.camera = OrbitCamera(target=(0.0, 10.0, 0.0), azimuth=0.0, elevation=0.0, distance=3.0)
    _, culled = gl.render(scene, (128, 128), "offscreen")
    _, drawn = gl.render(scene, (128, 128), "offscreen-nocull", {"cull_patches": False})
    faces = gl.renderer.assets.mesh(scene.objects[0]).face_count
    print(f"off screen: {culled.primitives} primitives culled, {drawn.primitives} not ({faces} faces)")
    assert culled.primitives == 0
    assert drawn.primitives >= faces


@pytest.mark.parametrize("name", ("plane", "sphere", "teapot"))
def test_culling_changes_no_pixel(gl, name):
    """Each object alone, partly out of the frame (camera near, aimed at its edge): culling
    drops the off-screen patches, and on the closed sphere the back-facing ones (about half), yet
    the image is the same."""
    scene = alone(name, distance=2.2)
    scene.camera = OrbitCamera(target=(0.8, 0.3, 0.0), azimuth=30.0, elevation=20.0, distance=2.2)
    culled, a = gl.render(scene, (192, 192), f"cull-{name}")
    full, b = gl.render(scene, (192, 192), f"cull-{name}-off", {"cull_patches": False})
    differ = int((np.abs(culled.astype(int) - full.astype(int)).max(axis=2) > 2).sum())
    print(f"{name}: {a.primitives} primitives culled vs {b.primitives}; {differ} pixels differ")
    assert a.primitives < b.primitives
    if name == "sphere":
        assert a.primitives < 0.6 * b.primitives
    assert differ <= 0.0002 * culled.shape[0] * culled.shape[1]


def test_closed_mesh_seen_from_inside_keeps_its_back_faces(gl):
    """The eye inside the sphere: everything it sees is back-facing, so nothing may be culled as
    facing away (the host clears u_back_faces_hidden near the object): the same image as without
    culling."""
    scene = alone("sphere")
    scene.camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=0.3)
    culled, a = gl.render(scene, (96, 96), "inside")
    full, b = gl.render(scene, (96, 96), "inside-nocull", {"cull_patches": False})
    differ = int((np.abs(culled.astype(int) - full.astype(int)).max(axis=2) > 2).sum())
    print(f"inside: {a.primitives} primitives culled vs {b.primitives}; {differ} pixels differ")
    assert a.primitives > 0 and differ == 0


def test_levels_are_clamped_to_the_budget(gl):
    """Far away the screen LOD asks for less than level 1 everywhere: the budget's level_min
    holds, so the count is faces x T(level_min), as in the distance LOD (culling off)."""
    from bumptool.plugins.displacement import level_range, tess_triangles

    scene = alone("plane", distance=80.0)
    _, stats = gl.render(scene, (64, 64), "clamp-far", {"cull_patches": False})
    faces = gl.renderer.assets.mesh(scene.objects[0]).face_count
    lo, _ = level_range(faces, 5000, 500_000)
    print(f"plane far: {stats.primitives} primitives, faces x T({lo}) = {faces * tess_triangles(lo)}")
    assert stats.primitives == faces * tess_triangles(lo)
