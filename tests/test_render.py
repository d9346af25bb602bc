"""The renderer on a real EGL context (llvmpipe here): every technique, the lighting, the bump
techniques against basic, parallax against normal mapping, displacement's silhouette, budget
and watertightness. Every test leaves no GL error behind (the autouse fixture checks)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bumptool.errors import InputError
from bumptool.preprocess import primitives
from bumptool.render.camera import OrbitCamera
from bumptool.render.scene import Light, Scene, SceneObject, Transform, default_scene

W, H = 256, 192
BUILTINS = ["basic", "blinn_bump", "normal", "parallax", "displacement"]
BACKGROUND = (0.0, 0.0, 0.0)
MAGENTA = (1.0, 0.0, 1.0)
NO_FALLOFF = (1.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def renderer(egl_renderer):
    return egl_renderer  # tests/conftest.py: one EGL context for the module, derived maps cached aside


@pytest.fixture(autouse=True)
def no_gl_error_left(request):
    yield
    if "renderer" in request.fixturenames:
        ctx = request.getfixturevalue("renderer").ctx
        assert ctx.error == "GL_NO_ERROR"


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


def luminance(image: np.ndarray) -> np.ndarray:
    return image.astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])


def mask_of(image: np.ndarray, colour=BACKGROUND, tolerance: int = 3) -> np.ndarray:
    """Pixels that are NOT ``colour``."""
    target = np.array(colour) * 255.0
    return np.abs(image.astype(np.float64) - target).max(axis=2) > tolerance


def colour_mask(image: np.ndarray, colour, tolerance: int = 3) -> np.ndarray:
    return ~mask_of(image, colour, tolerance)


def render(renderer, scene, camera=None, size=(W, H), **options):
    image, stats = renderer.render_image(scene, size, camera, **options)
    for entry in stats.objects:
        assert entry.error is None, entry.error
    return image, stats


def front_camera(distance: float = 2.6, **kwargs) -> OrbitCamera:
    return OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=distance, **kwargs)


# ------------------------------------------------------------------------ every technique


@pytest.mark.parametrize("technique", BUILTINS)
def test_every_technique_renders_every_default_object(renderer, technique):
    scene = default_scene()
    for obj in scene.objects:
        alone = scene.copy()
        for other in alone.objects:
            other.visible = other.name == obj.name
        image, stats = render(renderer, alone, size=(160, 120), technique=technique)
        (entry,) = stats.objects
        assert entry.technique == technique and entry.primitives > 0
        covered = mask_of(image, alone.background, tolerance=6).mean()
        assert covered > 0.03, f"{technique} drew {covered:.1%} of the frame for {obj.name}"
        lum = luminance(image)[mask_of(image, alone.background, tolerance=6)]
        assert lum.mean() > 25, f"{technique} on {obj.name} is black"


def test_default_scene_and_gizmos(renderer):
    scene = default_scene()
    camera = OrbitCamera(target=(0.0, 1.0, 0.0), azimuth=0.0, elevation=10.0, distance=11.0, fov=45.0)
    with_gizmos, _ = render(renderer, scene, camera, gizmos=True, technique="basic")
    without, _ = render(renderer, scene, camera, technique="basic")
    changed = np.abs(with_gizmos.astype(int) - without.astype(int)).max(axis=2) > 30
    assert changed.sum() > 4  # two small spheres in the lights' colours
    # Both lights are near white: the gizmo pixels are bright.
    assert luminance(with_gizmos)[changed].mean() > 200


# ------------------------------------------------------------------------------ lighting


@pytest.mark.parametrize("technique", BUILTINS)
def test_bright_region_follows_the_light(renderer, technique):
    relief = {"diffuse": grey(), "height": bumps()}
    centroids = []
    for x in (-1.2, 1.2):
        scene = scene_of(wall(textures=relief, technique=technique), lights=[Light((x, 0.0, 0.6), attenuation=(1.0, 0.0, 1.0))])
        scene.lighting.specular = 0.0
        image, _ = render(renderer, scene, front_camera())
        lum = luminance(image)
        xs = np.arange(W)[None, :]
        centroids.append(float((lum * xs).sum() / lum.sum()))
    left, right = centroids
    assert right - left > 20, (technique, centroids)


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


# ---------------------------------------------------------------- bump techniques vs basic


@pytest.mark.parametrize("technique", ["blinn_bump", "normal", "parallax"])
def test_bump_differs_from_basic_on_relief_and_equals_it_on_flat(renderer, technique):
    light = [Light((0.8, 0.6, 1.5), attenuation=NO_FALLOFF)]
    camera = OrbitCamera(azimuth=15.0, elevation=20.0, distance=2.8)
    results = {}
    for name, height in (("relief", bumps()), ("flat", np.ones((64, 64), np.float32))):
        textures = {"diffuse": grey(), "height": height}  # the normal map is derived from the height
        base, _ = render(renderer, scene_of(wall(textures=textures), lights=light), camera)
        bumped, _ = render(renderer, scene_of(wall(textures=textures, technique=technique), lights=light), camera)
        inside = mask_of(base)
        results[name] = np.abs(base.astype(int) - bumped.astype(int))[inside]
    assert results["relief"].mean() > 6.0, results["relief"].mean()
    # (An 8-bit flat normal map decodes to a 0.3 deg tilt: 128/255 * 2 - 1 = 0.004.)
    assert results["flat"].mean() < 1.0 and results["flat"].max() <= 3, (
        results["flat"].mean(), results["flat"].max())


def _feature_centroid(image: np.ndarray) -> np.ndarray:
    dark = luminance(image) < 60
    dark &= mask_of(image)  # not the background
    ys, xs = np.nonzero(dark)
    assert len(xs) > 10
    return np.array([xs.mean(), ys.mean()])


def _project(renderer, scene, camera, point, size=(W, H)) -> np.ndarray:
    view, projection, _ = renderer.camera_matrices(scene, camera, size[0] / size[1])
    clip = projection.astype(float) @ view.astype(float) @ np.array([*point, 1.0])
    ndc = clip[:3] / clip[3]
    return np.array([(ndc[0] + 1) / 2 * size[0] - 0.5, (1 - ndc[1]) / 2 * size[1] - 0.5])


def _spot_texture(size: int = 256) -> np.ndarray:
    u, v = grid(size)
    spot = (u - 0.5) ** 2 + (v - 0.5) ** 2 < 0.06**2
    image = np.full((size, size, 3), 230, np.uint8)
    image[spot] = 10
    return image


def test_parallax_shifts_features_with_the_view_and_normal_mapping_does_not(renderer):
    """A dark spot on a flat sunken surface (h = 0 everywhere: depth = height_scale): seen
    obliquely, parallax draws it where the sunken point projects; normal mapping and basic
    draw it on the mesh surface; face-on all agree."""
    depth = 0.15
    textures = {"diffuse": _spot_texture(), "height": np.zeros((32, 32), np.float32)}
    positions = {}
    for label, elevation in (("face_on", 0.0), ("oblique", 45.0)):
        camera = OrbitCamera(azimuth=0.0, elevation=elevation, distance=3.0, fov=40.0)
        for technique in ("basic", "normal", "parallax"):
            obj = wall(textures=textures, technique=technique, params={"height_scale": depth, "max_layers": 64})
            scene = scene_of(obj, ambient=1.0)
            scene.lighting.specular = 0.0
            image, _ = render(renderer, scene, camera)
            positions[label, technique] = _feature_centroid(image)
    face_on = [positions["face_on", t] for t in ("basic", "normal", "parallax")]
    assert max(np.abs(p - face_on[0]).max() for p in face_on) < 0.75
    shift_normal = np.abs(positions["oblique", "normal"] - positions["oblique", "basic"]).max()
    shift_parallax = positions["oblique", "parallax"] - positions["oblique", "basic"]
    assert shift_normal < 0.5
    assert np.abs(shift_parallax).max() > 5
    # height_scale is a depth in world units: the spot lands where the sunken point projects.
    scene = scene_of(wall(textures=textures))
    camera = OrbitCamera(azimuth=0.0, elevation=45.0, distance=3.0, fov=40.0)
    expected = _project(renderer, scene, camera, (0.0, 0.0, -depth))
    assert np.abs(positions["oblique", "parallax"] - expected).max() < 1.5, (positions["oblique", "parallax"], expected)


def test_displacement_height_scale_is_the_same_world_depth(renderer):
    """h = 1 everywhere and midlevel 0 (raised out): displacement lifts the plane by height_scale
    along its normal, so the spot is drawn where the lifted point projects (parallax sinks it by
    the same amount)."""
    lift = 0.15
    textures = {"diffuse": _spot_texture(), "height": np.ones((32, 32), np.float32)}
    camera = OrbitCamera(azimuth=0.0, elevation=45.0, distance=3.0, fov=40.0)
    scene = scene_of(wall(textures=textures, technique="displacement", params={"height_scale": lift},
                          relief_midlevel=0.0), ambient=1.0)
    scene.lighting.specular = 0.0
    image, _ = render(renderer, scene, camera)
    expected = _project(renderer, scene, camera, (0.0, 0.0, lift))
    assert np.abs(_feature_centroid(image) - expected).max() < 1.5


def test_normal_map_baked_by_bake_normal_matches_blinn_bump(renderer, tmp_path):
    import subprocess
    import sys

    from bumptool.preprocess.pngwrite import write_png

    strength = 6.0
    height = tmp_path / "height.png"
    write_png(height, (bumps(256, periods=3) * 65535).astype(np.uint16))
    normal = tmp_path / "normal.png"
    result = subprocess.run(
        [sys.executable, "-m", "bumptool", "bake", "normal", str(height), "-o", str(normal), "--strength", str(strength)],
        capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr
    light = [Light((0.7, 0.8, 1.6), attenuation=NO_FALLOFF)]
    camera = OrbitCamera(azimuth=20.0, elevation=15.0, distance=2.8)
    textures = {"diffuse": grey(), "height": height, "normal": normal}
    images = {}
    for technique, params in (("basic", {}), ("normal", {"strength": 1.0}), ("blinn_bump", {"scale": strength, "offset": 0.0})):
        scene = scene_of(wall(textures=textures, technique=technique, params=params), lights=light)
        images[technique], _ = render(renderer, scene, camera)
    inside = mask_of(images["basic"])

    def difference(a, b):
        return np.abs(images[a].astype(int) - images[b].astype(int))[inside].mean()

    assert difference("normal", "blinn_bump") < 1.5
    assert difference("normal", "basic") > 8 * difference("normal", "blinn_bump")


def test_mirrored_uvs_light_correctly(renderer):
    """h rises along +v; mirroring u (tangent w = -1) must not flip the bitangent, so in both
    meshes the slope faces the same way and a light on that side is the brighter one. The
    relief is 0.6 deep over the 2-unit wall (a slope of 0.3, what normal_strength 40 gives a
    128-texel map) so that every technique's tilt is clear."""
    from bumptool.render.assets import prepare_mesh

    u, v = grid(128)
    ramp = np.clip(v * 1.0, 0, 1).astype(np.float32)
    plain = primitives.plane()
    mirrored = plain.copy(uvs=np.stack([1.0 - plain.uvs[:, 0], plain.uvs[:, 1]], axis=1))
    assert prepare_mesh(mirrored)[0].tangents[:, 3].max() < 0  # really mirrored
    # The wall faces +Z; +v runs along +Y on it. A rising v slope tilts normals towards -Y.
    for technique in ("normal", "blinn_bump", "parallax"):
        ratios = []
        for mesh in (plain, mirrored):
            brightness = []
            for y in (-1.5, 1.5):
                scene = scene_of(
                    wall(mesh=mesh, textures={"diffuse": grey(), "height": ramp}, technique=technique,
                         normal_strength=40.0, relief_depth=0.6),
                    lights=[Light((0.0, y, 0.4), attenuation=NO_FALLOFF)], ambient=0.0)
                scene.lighting.specular = 0.0
                image, _ = render(renderer, scene, front_camera())
                centre = luminance(image)[H // 2 - 30 : H // 2 + 30, W // 2 - 30 : W // 2 + 30]
                brightness.append(centre.mean())
            ratios.append(brightness[0] / max(brightness[1], 1e-6))
        assert ratios[0] > 1.3 and ratios[1] > 1.3, (technique, ratios)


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


# ------------------------------------------------------------------------------ displacement


def test_displacement_changes_the_silhouette(renderer):
    sphere = SceneObject("sphere", primitives.uv_sphere(), textures={"diffuse": grey(), "height": bumps(256, 6)},
                         repetitions=(2.0, 1.0), params={"height_scale": 0.12}, relief_midlevel=0.0)  # raised out
    camera = front_camera(distance=3.4)
    outlines = {}
    for technique in ("basic", "displacement"):
        obj = sphere.copy(technique=technique)
        image, _ = render(renderer, scene_of(obj), camera)
        outlines[technique] = mask_of(image)
    grown = outlines["displacement"] & ~outlines["basic"]
    assert grown.sum() > 300
    assert (outlines["basic"] & ~outlines["displacement"]).sum() < grown.sum() / 10  # it grows outward


@pytest.mark.parametrize("mesh_name", ["plane", "sphere", "teapot"])
def test_displacement_triangle_budget_near_and_far(renderer, mesh_name):
    from bumptool.plugins.displacement import level_range, tess_triangles

    scene = default_scene()
    scene.objects = [o for o in scene.objects if o.name == mesh_name]
    obj = scene.objects[0]
    obj.transform = Transform()
    obj.technique = "displacement"
    obj.params.update(lod_mode="distance", cull_patches=False)  # the report's LOD: the budget exactly
    faces = renderer.assets.mesh(obj).face_count
    counts = {}
    for label, distance in (("near", 1.2 if mesh_name != "plane" else 1.0), ("far", 40.0)):
        camera = OrbitCamera(target=(0.0, 0.3, 0.0), elevation=30.0, distance=distance)
        _, stats = render(renderer, scene, camera, size=(96, 72))
        counts[label] = stats.primitives
        assert 5_000 <= stats.primitives <= 500_000, (label, stats.primitives)
    lo, hi = level_range(faces, 5_000, 500_000)
    assert counts["far"] == faces * tess_triangles(lo)  # every edge beyond lod_far: the minimum
    assert counts["near"] > counts["far"] or lo == hi
    # Forcing every edge "near" gives exactly the maximum level everywhere.
    obj.params.update(lod_near=999.0, lod_far=1000.0)
    _, stats = render(renderer, scene, OrbitCamera(distance=6.0), size=(96, 72))
    assert stats.primitives == faces * tess_triangles(hi)
    assert stats.objects[0].info["tess levels"] == f"{lo}-{hi}"


def test_closed_displaced_sphere_has_no_cracks(renderer):
    """Back faces in magenta: a crack shows the sphere's far side, deeper than the surface around
    it. (A tiny folded triangle of the displaced relief is back-facing too, but at the surface's
    own depth: those are counted separately and must stay rare.)"""
    from scipy import ndimage

    ctx = renderer.ctx
    colour, depth = ctx.renderbuffer((W, H), 4), ctx.depth_texture((W, H))
    fbo = ctx.framebuffer(colour, depth)
    sphere = SceneObject("sphere", primitives.uv_sphere(), textures={"diffuse": grey(), "height": bumps(256, 6)},
                         repetitions=(4.0, 2.0), technique="displacement", params={"height_scale": 0.1})
    scene = scene_of(sphere)
    cracks = folds = 0
    try:
        for azimuth, elevation in ((0.0, 0.0), (90.0, 60.0), (200.0, -70.0), (30.0, 89.0)):
            renderer.draw(scene, OrbitCamera(azimuth=azimuth, elevation=elevation, distance=3.0), framebuffer=fbo,
                          backface_marker=MAGENTA)
            image = renderer.read(fbo)
            z = np.flipud(np.frombuffer(depth.read(), np.float32).reshape(H, W))
            inside = ndimage.binary_erosion(mask_of(image), iterations=3)  # the silhouette may show real back faces
            assert inside.sum() > 10_000
            marked = colour_mask(image, MAGENTA) & inside
            front = np.where(marked | ~inside, np.nan, z)
            for y, x in zip(*np.nonzero(marked)):
                around = front[max(0, y - 3) : y + 4, max(0, x - 3) : x + 4]
                if np.nanmedian(around) + 0.002 < z[y, x]:
                    cracks += 1
                else:
                    folds += 1
    finally:
        fbo.release()
        colour.release()
        depth.release()
    assert cracks == 0
    assert folds <= 5
    # The marker itself works: from inside the sphere every face is a back face.
    inner, _ = render(renderer, scene, OrbitCamera(distance=0.05), backface_marker=MAGENTA)
    assert colour_mask(inner, MAGENTA).mean() > 0.9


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
