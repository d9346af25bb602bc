"""The built-in techniques (those bumptool's own plugins register) on a real EGL context (Mesa
llvmpipe here), through the renderer.

What is measured, per test: every technique covers every default object without holes; the
bright side follows the light; bump, normal and parallax react to relief and reduce to basic on
a flat height map; parallax moves the texture with the view angle by the amount its geometry
predicts while normal mapping moves nothing; a baked normal map reproduces Blinn bump mapping;
displacement changes the silhouette, keeps its triangle budget near and far and stays
watertight. No test may leave a GL error behind (tests/conftest.py checks). The images go to a
pytest tmp folder (printed with ``-s``) so they can be looked at.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from gl_images import builtin_techniques, coverage, luminance, render_saved

from bumptool.preprocess import normalmap
from bumptool.preprocess.pngwrite import write_png
from bumptool.preprocess.primitives import plane
from bumptool.render.camera import OrbitCamera
from bumptool.render.renderer import Renderer
from bumptool.render.scene import (
    Light,
    Lighting,
    Scene,
    SceneObject,
    Transform,
    default_lights,
    default_scene,
)

TECHNIQUES = builtin_techniques()
BUMPED = ("blinn_bump", "normal", "parallax")
SIZE = (256, 160)
# colour = the diffuse map, exactly (sRGB decoded, lit by 1, encoded again; no tone map)
UNLIT = Lighting(ambient=1.0, diffuse=0.0, specular=0.0, tone_map=False)
FACING = Transform(rotation=(90.0, 0.0, 0.0))  # the plane turned to face +Z (u = +X, v = +Y)
FRONT = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=4.2, fov=35.0)
BLINN_SCALE = 100.0  # the report's blinn_bump `scale` (an override: unset, blinn_bump follows the object's relief)
REPORT_BLINN = {"scale": BLINN_SCALE}  # blinn_bump as the report defines it, for comparisons with maps baked at 100


class GL:
    """The module's renderer (tests/conftest.py: ``egl_renderer``) and a folder for the images."""

    def __init__(self, renderer: Renderer, folder: Path) -> None:
        self.renderer = renderer
        self.ctx = renderer.ctx
        self.folder = folder

    def render(self, scene: Scene, technique: str | None = None, *, name: str, size=SIZE, camera=None, **options):
        return render_saved(self.renderer, scene, self.folder, name, size, camera, technique=technique, **options)


@pytest.fixture(scope="module")
def gl(egl_renderer, tmp_path_factory):
    bench = GL(egl_renderer, tmp_path_factory.mktemp("renders"))
    print(f"\nrenders: {bench.folder}")
    return bench


# ------------------------------------------------------------------------------- helpers


def holes(mask: np.ndarray) -> int:
    """Background pixels enclosed by the object (a teapot's handle has some; a sphere none)."""
    from scipy import ndimage

    return int((ndimage.binary_fill_holes(mask) & ~mask).sum())


def mean_difference(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """(mean, 99th percentile) of the per-pixel largest channel difference inside ``mask``."""
    d = np.abs(a.astype(np.float64) - b.astype(np.float64)).max(axis=2)[mask]
    return float(d.mean()), float(np.percentile(d, 99))


def save_height(path: Path, height: np.ndarray) -> Path:
    """A 16-bit grey PNG of an (H, W) height in [0, 1]."""
    return write_png(path, np.round(np.clip(height, 0.0, 1.0) * 65535.0).astype(np.uint16))


def bake(height_png: Path, strength: float) -> Path:
    """``bumptool bake normal --strength S`` on a height PNG (the library behind the command)."""
    out = height_png.with_name(f"{height_png.stem}-normal-{strength:g}.png")
    normalmap.bake_normal_file(height_png, out, strength=strength, force=True)
    return out


def egg_crate(size: int = 128) -> np.ndarray:
    """Smooth relief, tileable: 0.5 + 0.1 sin(4 pi x) sin(4 pi y); per-texel slopes up to ~0.01,
    so Blinn's (the report's) scale of 100 tilts normals by up to ~45 degrees."""
    y, x = np.mgrid[0:size, 0:size] / size
    return (0.5 + 0.1 * np.sin(4.0 * np.pi * x) * np.sin(4.0 * np.pi * y)).astype(np.float32)


@pytest.fixture(scope="module")
def maps(tmp_path_factory) -> dict[str, Path]:
    """Height maps as PNGs and their normal maps baked with ``bake normal`` (strength 100, so
    they correspond to blinn_bump's scale of 100, see test_baked_normal_map_looks_like_blinn_bump)."""
    folder = tmp_path_factory.mktemp("maps")
    out: dict[str, Path] = {}
    for name, height in (
        ("relief", egg_crate()),
        ("flat", np.full((64, 64), 0.5, np.float32)),
        ("top", np.ones((64, 64), np.float32)),
    ):
        out[name] = save_height(folder / f"{name}.png", height)
        out[f"{name}_normal"] = bake(out[name], BLINN_SCALE)
    return out


# ----------------------------------------------------------------- every object, every technique

def _alone(obj: SceneObject) -> SceneObject:
    """The default-scene object alone at the origin, keeping its orientation and maps."""
    return obj.copy(transform=Transform(rotation=obj.transform.rotation, scale=obj.transform.scale))


@pytest.mark.parametrize("technique", TECHNIQUES)
def test_every_technique_renders_every_default_object(gl, technique):
    """Each default object (its texture set and repetitions), alone and framed, 256x160.

    The silhouette (unlit, white diffuse) must match basic's for the techniques that do not move
    geometry; displacement's must lie inside basic's (the default relief is carved in) and have no more holes; the lit image must have no black pixels (NaNs
    come out black) inside it."""
    for obj in default_scene().objects:
        obj = _alone(obj)
        lit_scene = Scene(objects=[obj], lights=default_lights())
        flat_white = Scene(objects=[obj.copy(textures={"diffuse": np.full((4, 4, 3), 255, np.uint8)})],
                           lights=[], lighting=UNLIT)
        image, stats = gl.render(lit_scene, technique, name=f"default-{obj.name}-{technique}")
        assert [entry.technique for entry in stats.objects] == [technique]
        silhouette, reference = (
            coverage(gl.render(flat_white, name, name=f"silhouette-{obj.name}-{name}")[0], flat_white.background, 100.0)
            for name in (technique, "basic")
        )
        if technique == "displacement":  # raised out (midlevel 0), the outline must contain basic's
            raised_white = Scene(objects=[o.copy(relief_midlevel=0.0) for o in flat_white.objects], lights=[], lighting=UNLIT)
            raised = coverage(gl.render(raised_white, technique, name=f"silhouette-{obj.name}-raised")[0], raised_white.background, 100.0)
            lost = int((reference & ~raised).sum())
            assert lost < 0.005 * reference.sum(), f"{obj.name}: {lost} of basic's pixels lost by the raised relief"
            assert holes(raised) <= holes(reference) + 0.002 * raised.sum()
        faces = gl.renderer.assets.mesh(obj).face_count
        if technique == "displacement":
            assert 5_000 <= stats.primitives <= 500_000
        else:
            assert stats.primitives == faces
        iou = (silhouette & reference).sum() / (silhouette | reference).sum()
        inside = silhouette.sum()
        black = int((image.max(axis=2)[silhouette] <= 2).sum())
        lit = float(luminance(image)[silhouette].mean())
        print(f"{technique:>12} {obj.name:>6}: {inside / silhouette.size:5.1%} of the image, IoU with basic "
              f"{iou:.4f}, holes {holes(silhouette)} (basic {holes(reference)}), black {black}, "
              f"mean luminance {lit:.0f}, primitives {stats.primitives}")
        assert inside > 0.05 * silhouette.size
        if technique == "displacement":  # the relief is carved in by default (midlevel 1): it only shrinks
            gained = int((silhouette & ~reference).sum())
            assert iou > 0.8
            assert gained < 0.005 * reference.sum(), f"{obj.name}: {gained} pixels outside basic's (moved outwards?)"
        else:
            assert iou > 0.999
        if technique != "displacement":  # carved in, displacement's openings (the handle) widen
            assert holes(silhouette) <= holes(reference) + 0.002 * inside
        assert black <= 0.002 * inside
        assert lit > 25.0


# ----------------------------------------------------------------------------- lighting


@pytest.mark.parametrize("technique", TECHNIQUES)
def test_lighting_follows_the_light(gl, technique):
    """One light at x = -4, then x = +4 (y = 1, z = 3) in front of the cobblestone sphere: the
    luminance-weighted centroid of the sphere's pixels moves right by a good part of its width."""
    obj = _alone(default_scene().object("sphere"))
    white = Scene(objects=[obj.copy(textures={"diffuse": np.full((4, 4, 3), 255, np.uint8)})],
                  lights=[], lighting=UNLIT)
    mask = coverage(gl.render(white, technique, name=f"light-mask-{technique}")[0], white.background, threshold=100.0)
    columns = np.nonzero(mask.any(axis=0))[0]
    width = columns.max() - columns.min() + 1
    xs = np.arange(mask.shape[1])[None, :]
    centroids = []
    for side, x in (("left", -4.0), ("right", 4.0)):
        scene = Scene(objects=[obj], lights=[Light(position=(x, 1.0, 3.0), intensity=1.5)])
        image, _ = gl.render(scene, technique, name=f"light-{side}-{technique}")
        weight = luminance(image) * mask
        centroids.append((weight * xs).sum() / weight.sum())
    left, right = centroids
    print(f"{technique}: bright centroid x {left:.1f} -> {right:.1f} px (sphere {width} px wide)")
    assert right - left > 0.15 * width


def gaussian_bump(size: int = 128) -> np.ndarray:
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    return (0.2 + 0.6 * np.exp(-((x - 0.5) ** 2 + (y - 0.5) ** 2) / (2.0 * 0.12**2))).astype(np.float32)


@pytest.mark.parametrize("technique", ("blinn_bump", "normal", "parallax", "displacement"))
def test_a_bump_is_lit_on_the_side_facing_the_light(gl, technique, tmp_path):
    """A raised Gaussian bump in the middle of the facing plane, lit only diffusely from +X
    (right) and then from +Y (top): the side of the bump towards the light is the brighter
    (catches a flipped V, a wrong bitangent sign or lighting in the wrong space). Also on a
    plane with mirrored UVs (u runs along -X, tangent.w = -1), which must light the same."""
    height_png = save_height(tmp_path / "bump.png", gaussian_bump())
    textures = {"diffuse": np.full((4, 4, 3), 200, np.uint8), "height": height_png,
                "normal": bake(height_png, BLINN_SCALE)}
    flat = plane()
    mirrored = flat.copy(uvs=np.stack([1.0 - flat.uvs[:, 0], flat.uvs[:, 1]], axis=1), tangents=None)
    params = {"height_scale": 0.3}
    for mesh_name, mesh in (("plane", flat), ("mirrored", mirrored)):
        obj = SceneObject("bump", mesh, transform=FACING, textures=textures,
                          params=params if technique in ("parallax", "displacement") else dict(REPORT_BLINN))
        handedness = gl.renderer.assets.mesh(obj).tangents[:, 3]
        assert np.all(handedness == (-1.0 if mesh_name == "mirrored" else 1.0))
        for light_name, position in (("right", (3.0, 0.0, 1.0)), ("top", (0.0, 3.0, 1.0))):
            scene = Scene(objects=[obj], lights=[Light(position=position, intensity=1.5)],
                          lighting=Lighting(ambient=0.0, specular=0.0))
            for name in ("basic", technique):
                image, _ = gl.render(scene, name, name=f"bump-{mesh_name}-{light_name}-{name}",
                                     size=(160, 160), camera=FRONT)
                g = luminance(image)
                c, d = 80, 16  # the bump's centre is the image centre; its flanks d px away
                across = g[c, c + d] - g[c, c - d]  # right minus left
                along = g[c - d, c] - g[c + d, c]  # top minus bottom
                if name == "basic":
                    base = across, along
            toward, sideways = (across, along) if light_name == "right" else (along, across)
            base_toward, base_sideways = base if light_name == "right" else base[::-1]
            print(f"{technique} {mesh_name} light {light_name}: flank towards light - away {toward:+.0f} "
                  f"(basic {base_toward:+.0f}), across {sideways:+.0f}")
            assert toward - base_toward > 40.0
            assert abs(sideways - base_sideways) < 6.0


# ---------------------------------------------------------------------- relief against flat


@pytest.mark.parametrize("mesh", ("plane", "sphere"))
@pytest.mark.parametrize("technique", BUMPED)
def test_relief_changes_the_image_and_flat_height_matches_basic(gl, maps, technique, mesh):
    """Bricks diffuse with the egg-crate relief (its baked normal map) versus a flat map.

    Flat means h = 0.5 for blinn_bump and normal (any constant has zero slope). For parallax a
    flat map equals basic only at h = 1: the top of the relief is the surface itself, while a
    flat 0.5 is a plane height_scale / 2 below it, i.e. a uniform texture shift (measured in
    test_parallax_shifts_the_texture_with_view_angle_normal_mapping_does_not). The tolerance
    covers 8-bit normal maps: the flat normal encodes as (128, 128, 255), which decodes to
    (1/255, 1/255, 1), a 0.3 degree tilt."""
    from bumptool.preprocess.textures import texture_set

    diffuse = texture_set("bricks").diffuse
    if mesh == "plane":
        obj = SceneObject("p", "plane", transform=FACING)
    else:
        obj = SceneObject("s", "sphere", repetitions=(2.0, 1.0))
    lights = [Light(position=(1.5, 1.5, 2.5), intensity=0.8)]
    flat = "top" if technique == "parallax" else "flat"
    images = {}
    for relief in ("relief", flat):
        textures = {"diffuse": diffuse, "height": maps[relief], "normal": maps[f"{relief}_normal"]}
        # blinn_bump with the report's scale, matching the maps baked at 100 the others use
        scene = Scene(objects=[obj.copy(textures=textures, params=dict(REPORT_BLINN))], lights=lights, camera=FRONT)
        for name in ("basic", technique):
            images[relief, name], _ = gl.render(scene, name, name=f"relief-{mesh}-{relief}-{name}")
    mask = coverage(images[flat, "basic"], scene.background)
    changed = mean_difference(images["relief", technique], images["relief", "basic"], mask)
    same = mean_difference(images[flat, technique], images[flat, "basic"], mask)
    levels = np.abs(images[flat, technique].astype(int) - images[flat, "basic"].astype(int))[mask]  # per channel
    print(f"{technique} on the {mesh}: relief vs basic mean {changed[0]:.2f}, flat ({flat}) vs basic "
          f"mean {same[0]:.2f} p99 {same[1]:.1f} (0-255 levels)")
    clipped = float((images["relief", technique].max(axis=2)[mask] >= 250).mean())
    assert clipped < 0.05  # a clipped image would hide differences
    assert changed[0] > 8.0
    assert same[0] < 1.5 and same[1] <= 4.0
    assert levels.mean() < 1.0
    if mesh == "plane":  # no silhouette: every channel of every pixel within 3 levels
        assert levels.max() <= 3


# ---------------------------------------------------------------------------- parallax


def uv_ramp(size: int = 256) -> np.ndarray:
    """A diffuse map that reads back its own UV: red = u, green = v (texel i holds i, so the
    filtered value at u is 256 u - 0.5), blue 255 / 150 in 16 stripes along u (to look at)."""
    i = np.arange(size)
    image = np.empty((size, size, 3), np.uint8)
    image[..., 0] = i[None, :]
    image[..., 1] = (size - 1 - i)[:, None]  # row 0 is the top of the image: v = 1
    image[..., 2] = np.where((i * 16 // size) % 2 == 0, 255, 150)[None, :]
    return image


def test_parallax_shifts_the_texture_with_view_angle_normal_mapping_does_not(gl, tmp_path):
    """The facing plane, unlit, with a UV-ramp diffuse, and a step height map: the left half
    (u < 0.5) at the surface (h = 1), the right half one height_scale (0.1) deep (h = 0).
    Viewed face-on and from azimuth 25 and 55 degrees (camera to the right, +X).

    From the ramp, each pixel's UV is read back; basic gives the surface UV, so the difference
    is the UV shift a technique applies. For the deep half POM must show the texture where the
    view ray meets the depth: shift_u = -(v_x / v_z) * height_scale / (world length per u),
    with v the unit vector to the eye in tangent space (T = +X, B = +Y, N = +Z) and 2 world
    units per u. The surface half does not move; normal mapping moves nothing."""
    height_scale = 0.1
    step = np.ones((32, 256), np.float32)
    step[:, 128:] = 0.0
    flat_normal = np.broadcast_to(np.array([128, 128, 255], np.uint8), (4, 4, 3))  # unlit: unused
    textures = {"diffuse": uv_ramp(), "height": step, "normal": np.ascontiguousarray(flat_normal)}
    inside = None
    shifts = {}
    for azimuth in (0.0, 25.0, 55.0):  # face-on, every technique draws the texture (nearly) in place
        camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=azimuth, elevation=0.0, distance=4.0, fov=35.0)
        scene = Scene(objects=[SceneObject("p", "plane", transform=FACING, textures=textures,
                                           params={"height_scale": height_scale})],
                      lights=[], camera=camera, lighting=UNLIT)
        read = {}
        for name in ("basic", "normal", "parallax"):
            image, _ = gl.render(scene, name, name=f"parallax-shift-{azimuth:.0f}-{name}", size=(320, 200))
            read[name] = (image[..., :2].astype(np.float64) + 0.5) / 256.0  # (u, v) per pixel
            if name == "basic":
                from scipy import ndimage

                inside = ndimage.binary_erosion(image[..., 2] > 100, iterations=3)
        u, v = read["basic"][..., 0], read["basic"][..., 1]
        deep = inside & (u > 0.62) & (u < 0.9)
        surface = inside & (u > 0.1) & (u < 0.38)
        # The expected shift at each deep pixel, from its surface point and the eye.
        point = np.stack([(u - 0.5) * 2.0, (v - 0.5) * 2.0, np.zeros_like(u)], axis=-1)
        to_eye = camera.position - point
        to_eye /= np.linalg.norm(to_eye, axis=-1, keepdims=True)
        expected = -(to_eye[..., 0] / np.maximum(to_eye[..., 2], 0.05)) * height_scale / 2.0
        measured = {name: read[name][..., 0] - u for name in ("normal", "parallax")}
        shifts[azimuth] = float(np.median(measured["parallax"][deep]))
        want = float(np.median(expected[deep]))
        print(f"azimuth {azimuth:.0f}: parallax u shift deep {shifts[azimuth]:+.4f} (expected {want:+.4f}), "
              f"surface {np.median(measured['parallax'][surface]):+.4f}; normal mapping deep "
              f"{np.median(measured['normal'][deep]):+.4f}, surface {np.median(measured['normal'][surface]):+.4f}")
        assert deep.sum() > 2000 and surface.sum() > 2000
        assert abs(shifts[azimuth] - want) < 0.1 * abs(want) + 0.002
        assert np.percentile(np.abs(measured["parallax"][deep] - expected[deep]), 90) < 0.006
        assert abs(np.median(measured["parallax"][surface])) < 0.002
        for region in (deep, surface):
            assert np.percentile(np.abs(measured["normal"][region]), 99) < 0.003
    assert shifts[55.0] < 2.0 * shifts[25.0] < 0.0  # grows with obliquity (tan 55 / tan 25 = 3.1)


# --------------------------------------------------------------------- normal map vs Blinn


@pytest.mark.parametrize("mesh", ("plane", "sphere"))
def test_baked_normal_map_looks_like_blinn_bump(gl, maps, mesh):
    """blinn_bump (default offset = one texel, the report's scale s = 100) on the egg-crate height map versus
    normal mapping (strength 1) with the map ``bake normal --strength 100`` made from it.

    The correspondence: blinn_bump takes b = s * (h(+1 texel) - h(-1 texel)) / 2 along u and v
    and shades with normalize(T + b_u N) x (B + b_v N) = normalize(-b_u, -b_v, 1) in the TBN
    frame; bake normal stores normalize(-S (h[x+1] - h[x-1]) / 2, -S dh/dy, 1) (y up = +v) and
    the normal technique decodes it and scales x, y by its strength. So S x strength = s.
    A map baked with half the strength is the control: it must differ clearly more."""
    obj = SceneObject("p", "plane", transform=FACING) if mesh == "plane" else \
        SceneObject("s", "sphere", repetitions=(2.0, 1.0))
    lights = [Light(position=(1.5, 1.5, 2.5), intensity=0.8)]
    diffuse = np.full((4, 4, 3), 190, np.uint8)
    half = bake(maps["relief"], BLINN_SCALE / 2.0)
    images = {}
    for label, technique, normal in (("basic", "basic", None), ("blinn", "blinn_bump", None),
                                     ("normal", "normal", maps["relief_normal"]), ("half", "normal", half)):
        textures = {"diffuse": diffuse, "height": maps["relief"]}
        if normal is not None:
            textures["normal"] = normal
        scene = Scene(objects=[obj.copy(textures=textures, params=dict(REPORT_BLINN))], lights=lights, camera=FRONT)
        images[label], _ = gl.render(scene, technique, name=f"blinn-vs-normal-{mesh}-{label}")
    mask = coverage(images["basic"], scene.background)
    relief = mean_difference(images["blinn"], images["basic"], mask)
    match = mean_difference(images["normal"], images["blinn"], mask)
    control = mean_difference(images["half"], images["blinn"], mask)
    print(f"{mesh}: blinn vs basic mean {relief[0]:.2f}; normal (S=100) vs blinn mean {match[0]:.2f} "
          f"p99 {match[1]:.1f}; normal (S=50) vs blinn mean {control[0]:.2f}")
    clipped = float((images["blinn"].max(axis=2)[mask] >= 250).mean())
    print(f"{mesh}: {clipped:.1%} of blinn_bump's pixels clipped at white")
    assert clipped < 0.05  # a clipped image would hide differences
    assert relief[0] > 15.0
    assert match[0] < 1.0 and match[1] <= 4.0
    assert control[0] > 5.0 * match[0] + 2.0


# ------------------------------------------------------------------------------ displacement


def test_displacement_changes_the_silhouette(gl, maps):
    """The unit sphere 4.2 units away, with the egg-crate height (h in [0.4, 0.6], 4 x 2
    repetitions), height_scale 0.15 and midlevel 0 (raised out): every point moves outwards by 0.06 to 0.09, so the
    outline grows by the difference in projected radius, r / sqrt(d^2 - r^2), of spheres of radius
    1.06 and 1.09 against 1: a ring 6.4 to 9.6 px wide around basic's 99 px disc, uneven because
    of the bumps; nothing of basic's disc is lost."""
    from scipy import ndimage

    obj = SceneObject("s", "sphere", textures={"diffuse": np.full((4, 4, 3), 255, np.uint8),
                                               "height": maps["relief"]},
                      repetitions=(4.0, 2.0), params={"height_scale": 0.15}, relief_midlevel=0.0)
    scene = Scene(objects=[obj], lights=[], lighting=UNLIT, camera=FRONT)
    masks = {}
    for name in ("basic", "displacement"):
        image, _ = gl.render(scene, name, name=f"silhouette-{name}", size=(256, 256))
        masks[name] = image.min(axis=2) > 128
    base, moved = masks["basic"], masks["displacement"]
    grown, lost = moved & ~base, base & ~moved
    radius_px = math.sqrt(base.sum() / math.pi)

    def projected(r: float) -> float:
        return r / math.sqrt(FRONT.distance**2 - r * r)

    thinnest, widest = (radius_px * (projected(r) / projected(1.0) - 1.0) for r in (1.06, 1.09))
    distance = ndimage.distance_transform_edt(~base)  # px from basic's disc
    # The ring's width by angle around the centre (5 degree sectors).
    ys, xs = np.nonzero(grown)
    cy, cx = ndimage.center_of_mass(base)
    sector = np.floor((np.arctan2(ys - cy, xs - cx) + np.pi) / (2 * np.pi) * 72).astype(int) % 72
    width = np.bincount(sector, minlength=72) / (2 * np.pi * radius_px / 72)
    print(f"basic radius {radius_px:.1f} px; grown {grown.sum()} px ({grown.sum() / base.sum():.1%}), lost "
          f"{lost.sum()}, farthest {distance[grown].max():.1f} px; ring width by sector {width.min():.2f}-"
          f"{width.max():.2f} px (predicted {thinnest:.2f}-{widest:.2f})")
    assert lost.sum() == 0
    assert distance[grown].max() <= widest + 1.5
    assert width.min() >= thinnest - 1.0 and width.max() <= widest + 1.0
    assert width.max() - width.min() > 1.0  # the bumps show in the outline


@pytest.mark.parametrize("mesh", ("plane", "sphere", "teapot"))
def test_displacement_primitive_count_stays_in_budget_near_and_far(gl, mesh):
    """The report's distance LOD (lod_mode "distance", every patch drawn): primitives generated
    (GL query) with the camera 1.5 units from the object's centre (all or most edges nearer than
    lod_near = 2: the maximum level) and 60 units away (beyond lod_far = 20: the minimum level);
    both within [5 000, 500 000], near > far. Far, every level is the minimum, so the count is
    faces x T(level_min) exactly (plugins.displacement); with every edge forced near (lod_near
    999), faces x T(level_max) exactly, and the stats report the level range. The count does not
    depend on the image size (the distance LOD): the images are tiny."""
    from bumptool.plugins.displacement import level_range, tess_triangles

    obj = _alone(default_scene().object(mesh))
    obj.params.update(lod_mode="distance", cull_patches=False)
    faces = gl.renderer.assets.mesh(obj).face_count
    lo, hi = level_range(faces, 5_000, 500_000)
    counts = {}
    for label, distance in (("near", 1.5), ("far", 60.0)):
        scene = Scene(objects=[obj], lights=default_lights(),
                      camera=OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=20.0, elevation=20.0, distance=distance))
        _, stats = gl.render(scene, "displacement", name=f"budget-{mesh}-{label}", size=(64, 48))
        counts[label] = stats.primitives
    forced = obj.copy(params={**obj.params, "lod_near": 999.0, "lod_far": 1000.0})
    _, stats = gl.render(Scene(objects=[forced], lights=default_lights(), camera=OrbitCamera(distance=6.0)),
                         "displacement", name=f"budget-{mesh}-forced-near", size=(64, 48))
    counts["forced near"] = stats.primitives
    assert stats.objects[0].info["tess levels"] == f"{lo}-{hi}"
    print(f"{mesh}: {faces} faces, levels {lo}-{hi}; primitives near {counts['near']}, far {counts['far']}, "
          f"forced near {counts['forced near']} "
          f"(faces x T(lo) = {faces * tess_triangles(lo)}, x T(hi) = {faces * tess_triangles(hi)})")
    for count in counts.values():
        assert 5_000 <= count <= 500_000
    assert counts["far"] == faces * tess_triangles(lo)
    assert counts["near"] > counts["far"]
    assert counts["near"] <= faces * tess_triangles(hi)
    assert counts["forced near"] == faces * tess_triangles(hi)


MARKER = (1.0, 0.0, 1.0)


def marker_mask(image: np.ndarray) -> np.ndarray:
    return (image[..., 0] > 200) & (image[..., 1] < 60) & (image[..., 2] > 200)


def marker_pixels(image: np.ndarray) -> int:
    return int(marker_mask(image).sum())


def test_default_objects_face_outwards(gl):
    """basic with back faces in magenta, each default object alone, from four sides at the
    default elevation (the one-sided plane from its front only): the surface facing the camera
    is front-facing (outward winding), so (almost) no marker shows. The teapot is open (lid gap,
    spout tip), hence 1 %, not 0."""
    for obj in default_scene().objects:
        obj = _alone(obj)
        for azimuth in (0.0,) if obj.name == "plane" else (0.0, 90.0, 180.0, -90.0):  # one-sided
            camera = OrbitCamera(target=(0.0, 0.3, 0.0), azimuth=azimuth, elevation=15.0, distance=4.5, fov=35.0)
            scene = Scene(objects=[obj], lights=default_lights(), camera=camera)
            image, _ = gl.render(scene, "basic", name=f"outwards-{obj.name}-{azimuth:.0f}", backface_marker=MARKER)
            covered = int(coverage(image, scene.background).sum())
            print(f"{obj.name} from azimuth {azimuth:.0f}: {marker_pixels(image)} back-face pixels of {covered}")
            assert covered > 1000
            assert marker_pixels(image) <= 0.01 * covered, f"{obj.name} from azimuth {azimuth}: inside out?"


def _linear_depth(depth: np.ndarray, projection: np.ndarray) -> np.ndarray:
    """Window depth [0, 1] -> distance along the view axis (perspective projection)."""
    ndc = depth.astype(np.float64) * 2.0 - 1.0
    return projection[2, 3] / (ndc + projection[2, 2])


def test_displaced_sphere_is_watertight(gl):
    """The closed sphere displaced outwards by non-tiling smooth noise (height_scale 0.2, midlevel 0) with repetitions
    (2.5, 1.5), so the two sides of the u seam and every pole fan sample different texels, drawn
    with back faces in magenta. From outside, a crack shows the inside of the far side: magenta
    at a depth well behind the surface around it. Views: the seam, both poles, mid-LOD (edge
    levels differ along the surface), near and far.

    Not cracks, and so not counted: magenta within 3 px of the outline (where front and back
    faces meet, the rasteriser's tie-break may give a pixel to the back face, even undisplaced)
    and isolated magenta pixels at the surface's own depth (a sliver of the relief seen edge-on
    whose snapped winding flips); those must stay rare (<= 0.03 % of the sphere's pixels).
    Control: the displaced plane seen from below is magenta, so the marker works."""
    from scipy import ndimage

    rng = np.random.default_rng(7)
    noise = ndimage.gaussian_filter(rng.random((64, 64)), 2.0, mode="nearest")
    noise = ((noise - noise.min()) / np.ptp(noise)).astype(np.float32)
    white = np.full((4, 4, 3), 230, np.uint8)
    sphere = SceneObject("s", "sphere", textures={"diffuse": white, "height": noise},
                         repetitions=(2.5, 1.5), params={"height_scale": 0.2}, relief_midlevel=0.0)
    size = (256, 256)
    ctx = gl.ctx
    colour, depth = ctx.renderbuffer(size, 4), ctx.depth_texture(size)
    fbo = ctx.framebuffer(colour, depth)
    views = [("seam", 180.0, 0.0, 4.0), ("north", 30.0, 85.0, 4.0), ("south", 200.0, -85.0, 4.0),
             ("seam-near", 170.0, 10.0, 2.6), ("front-far", 0.0, 20.0, 12.0)]
    try:
        for label, azimuth, elevation, distance in views:
            camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=azimuth, elevation=elevation, distance=distance)
            headlight = Light(position=tuple(camera.position), intensity=1.2)  # no dark side: coverage is exact
            scene = Scene(objects=[sphere], lights=[headlight], camera=camera)
            stats = gl.renderer.draw(scene, framebuffer=fbo, technique="displacement", backface_marker=MARKER)
            image = gl.renderer.read(fbo)
            write_png(gl.folder / f"cracks-{label}.png", image)
            _, projection, _ = gl.renderer.camera_matrices(scene, None, size[0] / size[1])
            z = _linear_depth(np.flipud(np.frombuffer(depth.read(), np.float32).reshape(size[1], size[0])),
                              projection.astype(np.float64))
            covered = coverage(image, scene.background)
            inside = ndimage.binary_erosion(covered, iterations=3)
            marked = marker_mask(image)
            surface = np.where(marked | ~covered, np.nan, z)
            cracks = folds = 0
            for y, x in zip(*np.nonzero(marked & inside)):
                around = np.nanmedian(surface[max(0, y - 3): y + 4, max(0, x - 3): x + 4])
                if z[y, x] > around + 0.3:  # behind the relief (0.2 deep at most): the far side
                    cracks += 1
                else:
                    folds += 1
            print(f"{label}: {int(marked.sum())} magenta pixels ({int((marked & ~inside).sum())} at the outline), "
                  f"{cracks} cracks, {folds} folds, of {int(covered.sum())}; {stats.primitives} primitives")
            assert covered.sum() > 2000
            assert cracks == 0
            assert folds <= 0.0003 * covered.sum()
    finally:
        # Unbind it first: moderngl re-binds the framebuffer that was current when it makes a new
        # one, and binding a deleted name is GL_INVALID_OPERATION.
        gl.renderer.offscreen(size).use()
        fbo.release()
        colour.release()
        depth.release()
    below = Scene(objects=[SceneObject("p", "plane", textures={"diffuse": white, "height": noise},
                                       params={"height_scale": 0.2}, relief_midlevel=0.0)],
                  lights=default_lights(), camera=OrbitCamera(azimuth=0.0, elevation=-40.0, distance=4.0))
    image, _ = gl.render(below, "displacement", name="cracks-control-plane-below", size=size,
                         backface_marker=MARKER)
    covered = coverage(image, below.background).sum()
    assert covered > 2000 and marker_pixels(image) > 0.95 * covered
