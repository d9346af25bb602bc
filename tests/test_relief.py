"""One relief, five techniques: every built-in technique renders the object's relief surface
P + (h - m) D N by default, so their images agree with tessellated displacement (the real
displaced geometry) on a grid plane with an analytic height field, independently of the height
map's resolution and of repetitions; technique parameters override it; scene files and the CLI
set it; the "report" preset keeps the report's literal values.

Images are compared with SSIM (scikit-image, on luminance, data range 255) and written to the
test's temporary folder (printed with -s) so they can be looked at.
"""

from __future__ import annotations

import json
import math
import subprocess

import numpy as np
import pytest
from cli_contract import run_bumptool
from gl_images import coverage, luminance

from bumptool.preprocess.pngwrite import write_png
from bumptool.preprocess.primitives import plane
from bumptool.render.camera import OrbitCamera
from bumptool.render.renderer import Renderer
from bumptool.render.scene import (
    PRESETS,
    Light,
    Lighting,
    Scene,
    SceneObject,
    Transform,
)
from bumptool.render.scene_reader import load_scene

DEPTH = 0.08  # the relief every comparison uses (world units; the plane is 2 x 2)
GRID = plane(size=2.0, subdivisions=32)  # 32 x 32 quads, facing +Y (u = +X, v = -Z)
FACING = Transform(rotation=(90.0, 0.0, 0.0))  # turned to face +Z (u = +X, v = +Y)
SIZE = (224, 224)


def field(size: int, periods: int = 6) -> np.ndarray:
    """h = 0.5 + 0.5 sin(2 pi periods u) sin(2 pi periods v) sampled at texel centres, (size, size) float32."""
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    return (0.5 + 0.5 * np.sin(2 * periods * np.pi * x) * np.sin(2 * periods * np.pi * y)).astype(np.float32)


def checker(size: int, checks: int = 8) -> np.ndarray:
    """A grey checker diffuse map, ``checks`` squares per side, (size, size, 3) uint8."""
    y, x = np.mgrid[0:size, 0:size] * checks // size
    grey = np.where((x + y) % 2 == 0, 200, 90).astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


def grid_scene(height: np.ndarray, diffuse: np.ndarray, repetitions=(1.0, 1.0), **relief) -> Scene:
    obj = SceneObject(
        name="grid", mesh=GRID, transform=FACING, textures={"height": height, "diffuse": diffuse},
        repetitions=repetitions, technique="basic", relief_depth=relief.get("depth", DEPTH),
        relief_midlevel=relief.get("midlevel", 1.0),
    )
    light = Light(position=(-3.0, 1.5, 2.5), intensity=1.0, attenuation=(1.0, 0.0, 0.0))
    return Scene(objects=[obj], lights=[light], lighting=Lighting(ambient=0.1, specular=0.0))


def view(off_normal: float) -> OrbitCamera:
    """A long lens at a fixed target, ``off_normal`` degrees off the plane's normal; the plane
    fills the frame in every view (no silhouette: the relief alone is compared)."""
    return OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=off_normal, distance=3.2, fov=10.0)


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    from skimage.metrics import structural_similarity

    return float(structural_similarity(luminance(a), luminance(b), data_range=255.0))


class Bench:
    """The module's renderer (tests/conftest.py: ``egl_renderer``), writing every image it renders."""

    def __init__(self, renderer: Renderer, folder) -> None:
        self.renderer = renderer
        self.folder = folder

    def render(self, scene: Scene, technique: str, camera, name: str, size=SIZE) -> np.ndarray:
        image, stats = self.renderer.render_image(scene, size, camera, technique=technique)
        for entry in stats.objects:
            assert entry.error is None, entry.error
        write_png(self.folder / f"{name}.png", image)
        return image


@pytest.fixture(scope="module")
def bench(egl_renderer, tmp_path_factory):
    folder = tmp_path_factory.mktemp("relief")
    print(f"\nrelief renders: {folder}")
    return Bench(egl_renderer, folder)


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BUMPTOOL_CACHE", str(tmp_path / "cache"))  # derived normal maps (and the CLI's) go here


@pytest.fixture(scope="module")
def grid():
    return grid_scene(field(512), checker(512))


# ---------------------------------------------------------------- the same surface, by default


@pytest.mark.parametrize("off_normal", [5.0, 60.0])
def test_parallax_matches_displacement(bench, grid, off_normal):
    reference = bench.render(grid, "displacement", view(off_normal), f"displacement-{off_normal:g}")
    parallax = bench.render(grid, "parallax", view(off_normal), f"parallax-{off_normal:g}")
    basic = bench.render(grid, "basic", view(off_normal), f"basic-{off_normal:g}")
    print(f"SSIM vs displacement at {off_normal:g} deg: parallax {ssim(parallax, reference):.4f}, basic {ssim(basic, reference):.4f}")
    assert ssim(parallax, reference) >= 0.95
    assert ssim(basic, reference) < 0.8  # the relief is what makes them agree


@pytest.mark.parametrize("technique", ["normal", "blinn_bump"])
def test_normal_and_blinn_bump_match_displacement_face_on(bench, grid, technique):
    reference = bench.render(grid, "displacement", view(0.0), "displacement-0")
    image = bench.render(grid, technique, view(0.0), f"{technique}-0")
    print(f"SSIM vs displacement face-on: {technique} {ssim(image, reference):.4f}")
    assert ssim(image, reference) >= 0.90
    # a relief twice as deep is visibly a different surface: the comparison can fail
    deeper = grid.copy()
    deeper.objects[0].relief_depth = 2 * DEPTH
    control = ssim(bench.render(deeper, technique, view(0.0), f"{technique}-0-deeper"), reference)
    print(f"  control, {technique} with twice the depth: {control:.4f}")
    assert control < 0.90


def test_normal_mapping_and_blinn_bump_show_the_same_relief_on_a_sphere(bench):
    """The default sphere with its texture set (the set's normal map, baked from its height map,
    versus Blinn's height differences): on a curved surface whose world length per UV unit
    shrinks towards the poles, both follow the same relief."""
    obj = SceneObject(name="s", mesh="sphere", texture_set="cobblestones", repetitions=(4.0, 2.0), relief_depth=0.04)
    scene = Scene(objects=[obj], lights=[Light(position=(-2.0, 2.0, 3.0), intensity=1.2)], lighting=Lighting(specular=0.0))
    camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=10.0, distance=3.2, fov=35.0)
    images = {t: bench.render(scene, t, camera, f"sphere-{t}") for t in ("basic", "normal", "blinn_bump")}
    same, control = ssim(images["normal"], images["blinn_bump"]), ssim(images["normal"], images["basic"])
    print(f"sphere: SSIM normal vs blinn_bump {same:.4f}, normal vs basic {control:.4f}")
    assert same >= 0.97
    assert control < 0.85


@pytest.mark.parametrize("technique", ["blinn_bump", "normal", "parallax", "displacement"])
def test_image_does_not_depend_on_the_height_maps_resolution_or_repetitions(bench, technique):
    diffuse = checker(512)
    camera = view(5.0)
    coarse = bench.render(grid_scene(field(256), diffuse), technique, camera, f"{technique}-h256")
    fine = bench.render(grid_scene(field(1024), diffuse), technique, camera, f"{technique}-h1024")
    print(f"SSIM {technique}: height map 256 vs 1024 {ssim(coarse, fine):.4f}", end="")
    assert ssim(coarse, fine) >= 0.98
    # twice the repetitions of a map holding half as many periods: the same field on the object
    once = bench.render(grid_scene(field(512), diffuse), technique, camera, f"{technique}-rep1")
    twice = bench.render(
        grid_scene(field(512, periods=3), checker(512, checks=4), repetitions=(2.0, 2.0)),
        technique, camera, f"{technique}-rep2",
    )
    print(f", repetitions 1 vs 2 {ssim(once, twice):.4f}")
    assert ssim(once, twice) >= 0.98


# ------------------------------------------------------------------------- midlevel, silhouette


def _rows_covered(image: np.ndarray, scene: Scene) -> np.ndarray:
    return np.flatnonzero(coverage(image, scene.background).any(axis=1))


def _row_of(bench: Bench, scene: Scene, camera, point, size) -> float:
    """The image row (0 = top, pixel centres at .5) a world point projects to."""
    view_m, projection, _ = bench.renderer.camera_matrices(scene, camera, size[0] / size[1])
    clip = projection @ view_m @ np.array([*point, 1.0])
    ndc_y = clip[1] / clip[3]
    return (1.0 - ndc_y) * 0.5 * size[1]


@pytest.mark.parametrize("midlevel", [0.0, 1.0])
def test_midlevel_moves_displacements_silhouette(bench, midlevel):
    """Edge-on (the plane faces +Y, seen from the side through a long lens): with m = 0 the top
    of the silhouette rises by D (the field reaches h = 1); with m = 1 it stays at the mesh and
    the relief goes down by D instead."""
    depth = 0.3
    size = (256, 256)
    scene = grid_scene(field(512), np.full((8, 8, 3), 220, np.uint8), depth=depth, midlevel=midlevel)
    scene.objects[0].transform = Transform()
    scene.lighting = Lighting(ambient=1.0, diffuse=0.0, specular=0.0)
    camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=30.0, fov=5.0)
    image = bench.render(scene, "displacement", camera, f"silhouette-m{midlevel:g}", size=size)
    rows = _rows_covered(image, scene)
    top, bottom = rows.min(), rows.max() + 1
    print(f"midlevel {midlevel:g}: silhouette rows {top}..{bottom}", end="")
    # the highest and lowest points of the surface project between the far and the near edge
    high = (1.0 - midlevel) * depth
    low = -midlevel * depth
    top_far, top_near = (_row_of(bench, scene, camera, (0.0, high, z), size) for z in (-1.0, 1.0))
    low_far, low_near = (_row_of(bench, scene, camera, (0.0, low, z), size) for z in (-1.0, 1.0))
    assert min(top_far, top_near) - 1.5 <= top <= max(top_far, top_near) + 1.5
    assert min(low_far, low_near) - 1.5 <= bottom <= max(low_far, low_near) + 1.5
    mesh_top = min(_row_of(bench, scene, camera, (0.0, 0.0, z), size) for z in (-1.0, 1.0))
    print(f", predicted top {min(top_far, top_near):.1f}..{max(top_far, top_near):.1f}, bottom "
          f"{min(low_far, low_near):.1f}..{max(low_far, low_near):.1f}, mesh at {mesh_top:.1f}")
    if midlevel == 1.0:
        assert top >= mesh_top - 1.0  # inside the undisplaced silhouette
    else:
        assert mesh_top - top > 25.0  # D = 0.3 is ~29 px through this lens: clearly above the mesh


def test_parallax_with_raised_relief_starts_at_the_top_plane(bench):
    """m = 0: the relief is raised by D and parallax marches from the top plane, so it still
    matches displacement (away from the silhouette, with the plane filling the frame)."""
    scene = grid_scene(field(512), checker(512), midlevel=0.0)
    camera = view(60.0)
    reference = bench.render(scene, "displacement", camera, "raised-displacement-60")
    parallax = bench.render(scene, "parallax", camera, "raised-parallax-60")
    carved = bench.render(grid_scene(field(512), checker(512)), "parallax", camera, "carved-parallax-60")
    print(f"SSIM raised relief (m = 0) at 60 deg: parallax {ssim(parallax, reference):.4f}, carved-in parallax {ssim(carved, reference):.4f}")
    assert ssim(parallax, reference) >= 0.95
    assert ssim(carved, reference) < ssim(parallax, reference) - 0.05


# -------------------------------------------------------------------------------- overrides


def test_an_explicit_parameter_overrides_the_relief(bench, grid):
    camera = view(60.0)
    follow = bench.render(grid, "displacement", camera, "follow-0.08")
    shallow = grid.copy()
    shallow.objects[0].relief_depth = 0.02
    assert ssim(bench.render(shallow, "displacement", camera, "follow-0.02"), follow) < 0.9
    shallow.objects[0].params["height_scale"] = DEPTH  # set: wins over the object's 0.02
    overridden = bench.render(shallow, "displacement", camera, "override-0.08")
    assert np.abs(overridden.astype(int) - follow.astype(int)).max() <= 1


def _cli(*args: str) -> subprocess.CompletedProcess:
    return run_bumptool(args, timeout=300)


def test_relief_and_overrides_show_in_render_json(tmp_path):
    run = _cli("render", "--technique", "displacement", "--relief", "0.06,0.5", "--param", "height_scale=0.02",
               "--size", "64x48", "--json")
    assert run.returncode == 0, run.stderr
    objects = json.loads(run.stdout)["objects"]
    assert [o["relief"] for o in objects] == [
        {"depth": 0.06, "midlevel": 0.5, "overrides": {"height_scale": 0.02}}
    ] * 3
    run = _cli("render", "--technique", "normal", "--relief", "0.07", "--size", "64x48", "--json")
    assert run.returncode == 0, run.stderr
    # midlevel not given: the scene's (1); normal has no override set
    assert {json.dumps(o["relief"], sort_keys=True) for o in json.loads(run.stdout)["objects"]} == {
        json.dumps({"depth": 0.07, "midlevel": 1.0, "overrides": {}}, sort_keys=True)
    }


@pytest.mark.parametrize(
    "value, problem",
    [("-0.1", "the relief depth must be a number >= 0"), ("0.1,1.5", "the midlevel must lie in [0, 1]"),
     ("abc", "expected DEPTH or DEPTH,MIDLEVEL")],
)
def test_bad_relief_option_is_one_line_and_exit_2(value, problem):
    run = _cli("render", "--relief", value, "--json")
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "--relief" in lines[0] and problem in lines[0], run.stderr


def test_override_parameters_are_unset_by_default_and_reach_the_shader_as_minus_one():
    from bumptool.render.registry import default_registry
    from bumptool.render.technique import Param, TechniqueError

    registry = default_registry()
    builtins = {"basic": [], "blinn_bump": ["scale"], "normal": ["strength"],
                "parallax": ["height_scale", "strength"], "displacement": ["height_scale", "midlevel"]}
    overrides = {name: sorted(p.name for p in registry.get(name).params if p.is_override) for name in builtins}
    assert overrides == builtins
    depth = registry.get("parallax").param("height_scale")
    assert depth.coerce(None) is None and depth.coerce("follow") is None and depth.coerce("0.1") == 0.1
    assert depth.uniform_value(None) == -1.0 and depth.uniform_value(0.1) == 0.1
    with pytest.raises(TechniqueError, match="above the maximum"):
        depth.coerce(0.9)
    with pytest.raises(TechniqueError, match="only a float may default to None"):
        Param("layers", "int", None).validate()
    with pytest.raises(TechniqueError, match="is not a number"):
        Param("plain", "float", 1.0).coerce(None)  # only an override accepts "unset"


# ------------------------------------------------------------------------------ scene files


def test_scene_file_relief_per_object_and_scene_default(tmp_path):
    path = tmp_path / "relief.toml"
    path.write_text(
        "relief_depth = 0.03\nrelief_midlevel = 0.5\n"
        "[[objects]]\nname = \"a\"\nmesh = \"plane\"\n"
        "[[objects]]\nname = \"b\"\nmesh = \"sphere\"\nrelief_depth = 0.1\nrelief_midlevel = 0.0\n"
    )
    scene = load_scene(path)
    assert [(o.relief_depth, o.relief_midlevel) for o in scene.objects] == [(0.03, 0.5), (0.1, 0.0)]


@pytest.mark.parametrize(
    "text, key",
    [("relief_midlevel = 2.0\n", "relief_midlevel"), ("relief_depth = -1\n", "relief_depth"),
     ("preset = \"nope\"\n", "preset")],
)
def test_scene_file_bad_relief_names_file_and_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text + "[[objects]]\nmesh = \"plane\"\n")
    run = _cli("render", str(path), "--json")
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path.name) in lines[0] and key in lines[0], run.stderr


# ---------------------------------------------------------------------------------- preset

# The report's numbers (../shared/seed/bump_mapping_report.txt): Blinn's scale "a value of 100
# gave the best results", the offset "1/texture size" (bumptool's 0 = one texel), the
# tessellation budget "not ... less than 5k triangles and no more of 500k triangles".
REPORT_NUMBERS = {"scale": 100.0, "offset": 0.0, "min_triangles": 5000, "max_triangles": 500_000}


def test_report_preset_holds_the_reports_numbers():
    preset = PRESETS["report"]
    for name, value in REPORT_NUMBERS.items():
        assert preset[name] == value


def test_report_preset_sets_exactly_its_parameters_in_json(tmp_path):
    run = _cli("render", "--technique", "all", "--preset", "report", "--size", "48x32", "--json")
    assert run.returncode == 0, run.stderr
    overrides = {t["technique"]: t["objects"][0]["relief"]["overrides"] for t in json.loads(run.stdout)["techniques"]}
    builtins = {
        "basic": {},
        "blinn_bump": {"scale": 100.0},
        "normal": {"strength": 1.0},
        "parallax": {"height_scale": 0.04, "strength": 1.0},
        "displacement": {"height_scale": 0.04, "midlevel": 0.0},
    }
    assert {name: overrides[name] for name in builtins} == builtins
    # an installed third-party technique (make setup installs the example relief mapping) takes
    # the preset's values of the relief overrides it declares, by name, and nothing else
    from bumptool.render.registry import load_plugins

    registry = load_plugins()
    for name in set(overrides) - set(builtins):
        declared = {p.name for p in registry.get(name).params if p.is_override}
        assert overrides[name] == {k: v for k, v in PRESETS["report"].items() if k in declared}, name
    # a scene's own params win over the preset, --param over both
    path = tmp_path / "preset.toml"
    path.write_text("preset = \"report\"\n[[objects]]\nmesh = \"plane\"\ntechnique = \"blinn_bump\"\nparams = { scale = 7 }\n")
    scene = load_scene(path)
    assert scene.objects[0].params["scale"] == 7.0 and scene.objects[0].params["max_layers"] == 32


def test_report_preset_is_the_old_relief_semantics(bench, grid):
    """The preset's displacement raises the relief out by h x 0.04 (m = 0) and its parallax
    carves it in by 0.04: the same images as following a relief of 0.04 with m = 0 / m = 1."""
    from bumptool.render.scene import apply_preset

    camera = view(60.0)
    for technique, midlevel in (("displacement", 0.0), ("parallax", 1.0)):
        preset = grid.copy()
        apply_preset(preset, "report")
        preset.objects[0].params.pop("strength", None)  # parallax: compare the march alone
        follow = grid_scene(field(512), checker(512), depth=0.04, midlevel=midlevel)
        follow.objects[0].params.update(lod_mode="distance", cull_patches=False)  # the preset's LOD
        a = bench.render(preset, technique, camera, f"preset-{technique}")
        b = bench.render(follow, technique, camera, f"follow-0.04-{technique}")
        assert np.abs(a.astype(int) - b.astype(int)).max() <= 1


# ------------------------------------------------------------------ linear lighting, terminator


def srgb_encode(linear: float) -> float:
    """The sRGB transfer function (IEC 61966-2-1), linear [0, 1] -> encoded [0, 1]."""
    return 12.92 * linear if linear <= 0.0031308 else 1.055 * linear ** (1.0 / 2.4) - 0.055


def srgb_decode(encoded: float) -> float:
    return encoded / 12.92 if encoded <= 0.04045 else ((encoded + 0.055) / 1.055) ** 2.4


def _lit_wall(bench, name: str, diffuse, light: Light, technique: str = "basic", normal=None, exposure: float = 1.0):
    textures = {"diffuse": diffuse}
    if normal is not None:
        textures["normal"] = normal
    obj = SceneObject(name="wall", mesh="plane", transform=FACING, textures=textures, technique=technique)
    scene = Scene(objects=[obj], lights=[light],
                  lighting=Lighting(ambient=0.0, specular=0.0, diffuse=1.0, exposure=exposure))
    camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=3.0, fov=30.0)
    image = bench.render(scene, technique, camera, name, size=(64, 64))
    return image[28:36, 28:36].reshape(-1, 3).astype(float).mean(axis=0)


@pytest.mark.parametrize("intensity, exposure", [(1.0, 1.0), (0.5, 1.0), (1.0, 0.5), (0.25, 1.0)])
def test_mid_grey_lit_at_normal_incidence_gives_the_encoded_value(bench, intensity, exposure):
    """A mid-grey diffuse (sRGB 128) facing a distant light along its normal, no ambient or
    specular: linear lighting gives linear(128/255) x intensity x exposure, below the tone map's
    knee, encoded back to sRGB. Intensity 1 gives 128 again; 0.5 gives 92 (without linear
    lighting it would be 64)."""
    light = Light(position=(0.0, 0.0, 100.0), intensity=intensity, attenuation=(1.0, 0.0, 0.0))
    value = _lit_wall(bench, f"grey-{intensity:g}-{exposure:g}", np.full((4, 4, 3), 128, np.uint8), light, exposure=exposure)
    expected = 255.0 * srgb_encode(srgb_decode(128 / 255) * intensity * exposure)
    assert np.all(np.abs(value - expected) <= 1.0), (value, expected)
    if intensity == 1.0 and exposure == 1.0:
        assert np.all(np.abs(value - 128.0) <= 1.0)


def tone_map(x: float, knee: float = 0.6) -> float:
    """lib/output.glsl's tone map: identity up to the knee, then 1 - (1 - knee) e^(-(x - knee) / (1 - knee))."""
    return x if x <= knee else knee + (1.0 - knee) * (1.0 - math.exp(-(x - knee) / (1.0 - knee)))


def test_many_lights_roll_off_instead_of_clipping(bench):
    """2, 4 and 8 lights of intensity 1 on mid-grey: linear sums of 0.43, 0.86 and 1.73 pass the
    tone map (identity below 0.6, a shoulder towards 1 above) and the sRGB encoding, so 8 lights
    stay below white and are still brighter than 4."""
    grey_map = np.full((4, 4, 3), 128, np.uint8)
    values = []
    for count in (2, 4, 8):
        obj = SceneObject(name="wall", mesh="plane", transform=FACING, textures={"diffuse": grey_map})
        lights = [Light(position=(0.0, 0.0, 100.0), intensity=1.0, attenuation=(1.0, 0.0, 0.0)) for _ in range(count)]
        scene = Scene(objects=[obj], lights=lights, lighting=Lighting(ambient=0.0, specular=0.0))
        camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=3.0, fov=30.0)
        image = bench.render(scene, "basic", camera, f"grey-{count}-lights", size=(64, 64))
        value = float(image[28:36, 28:36].mean())
        expected = 255.0 * srgb_encode(tone_map(srgb_decode(128 / 255) * count))
        assert abs(value - expected) <= 1.0, (count, value, expected)
        values.append(value)
    assert values[0] < values[1] < values[2] < 254.0


def test_terminator_fades_a_bumped_normal_out_smoothly(bench, tmp_path):
    """A normal map tilted 30 degrees towards a light that sinks to the plane's horizon: the
    perturbed N.L stays 0.5 at the horizon, so without the self-shadow factor the wall would
    cut from half-lit to black; with it, brightness falls smoothly and monotonically to 0."""
    tilt = np.radians(30.0)
    n = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    normal = np.tile(np.round((n * 0.5 + 0.5) * 255).astype(np.uint8), (4, 4, 1))
    white = np.full((4, 4, 3), 255, np.uint8)
    levels = []
    for elevation in (20.0, 10.0, 5.0, 2.0, 0.5):
        e = np.radians(elevation)
        light = Light(position=(100.0 * np.cos(e), 0.0, 100.0 * np.sin(e)), intensity=1.0, attenuation=(1.0, 0.0, 0.0))
        levels.append(float(_lit_wall(bench, f"terminator-{elevation:g}", white, light, "normal", normal).mean()))
    print("terminator: encoded level at 20, 10, 5, 2, 0.5 degrees:", [round(v, 1) for v in levels])
    assert all(a > b for a, b in zip(levels, levels[1:]))
    assert levels[-1] < 0.15 * levels[0]  # near the horizon: nearly dark, as basic is
    assert levels[0] > 150.0  # well above the horizon the tilted normal is lit as it is


# ------------------------------------------------------------------------------------ viewer


def _view(tmp_path, env, scene_text: str, events, frames: int, *args: str) -> dict:
    """``bumptool view`` on a scene under Xvfb with scripted events; returns the dumped state."""
    scene = tmp_path / "scene.toml"
    scene.write_text(scene_text)
    script = tmp_path / "events.jsonl"
    script.write_text("".join(json.dumps(e) + "\n" for e in events))
    state = tmp_path / "state.json"
    state.unlink(missing_ok=True)  # a second view in the same test: the viewer never overwrites
    run = run_bumptool(
        ["view", str(scene), "--size", "900x600", "--fps-cap", "0",
         "--exit-after", str(frames), "--input-script", str(script), "--dump-state", str(state), *args],
        env=env, timeout=300, cwd=tmp_path, flavour="view",
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(state.read_text())


def _gui_click(frame: int, widget: str, fx: float = 0.5) -> list[dict]:
    return [
        {"frame": frame, "type": "key_down", "key": "SPACE"},
        {"frame": frame + 1, "type": "mouse_move", "widget": widget, "fx": fx, "fy": 0.5},
        {"frame": frame + 2, "type": "mouse_button", "button": "left", "action": "press"},
        {"frame": frame + 3, "type": "mouse_button", "button": "left", "action": "release"},
        {"frame": frame + 4, "type": "key_up", "key": "SPACE"},
    ]


DISPLACED = '[[objects]]\nmesh = "plane"\ntexture_set = "bricks"\ntechnique = "displacement"\nparams = { height_scale = 0.02 }\n'


@pytest.mark.window
def test_viewer_dumps_the_relief_and_the_override(tmp_path, xvfb_env):
    state = _view(tmp_path, xvfb_env, DISPLACED, [], 4, "--relief", "0.07,0.5")
    (obj,) = state["objects"]
    assert obj["relief"] == {"depth": 0.07, "midlevel": 0.5, "overrides": {"height_scale": 0.02}}
    assert obj["params"]["height_scale"] == 0.02 and obj["params"]["midlevel"] is None  # null: follows
    # --preset report under the scene's own params: its midlevel 0 is set, the scene's 0.02 stays
    (obj,) = _view(tmp_path, xvfb_env, DISPLACED, [], 4, "--preset", "report")["objects"]
    assert obj["relief"]["overrides"] == {"height_scale": 0.02, "midlevel": 0.0}
    assert obj["params"]["max_triangles"] == 500_000 and obj["params"]["min_triangles"] == 5000
    for widget in ("relief depth", "relief midlevel", "height_scale", "follow:height_scale"):
        assert f"Object appearance/{widget}" in state["widgets"]


@pytest.mark.window
def test_viewer_sliders_set_the_relief_and_follow_undoes_an_override(tmp_path, xvfb_env):
    events = (_gui_click(4, "Object appearance/follow:height_scale")
              + _gui_click(10, "Object appearance/relief depth", fx=0.8)
              + _gui_click(16, "Object appearance/relief midlevel", fx=0.0))
    state = _view(tmp_path, xvfb_env, DISPLACED, events, 22, "--relief", "0.07,0.5")
    assert state["script_misses"] == []
    relief = state["objects"][0]["relief"]
    assert relief["overrides"] == {}  # back to following the object
    assert abs(relief["depth"] - 0.8 * 0.25) < 0.02  # the slider spans 0 .. 0.25
    assert relief["midlevel"] == 0.0
    assert "Object appearance/height_scale" in state["widgets"]  # now the "follows" checkbox


@pytest.mark.parametrize("technique", ["normal", "parallax"])
def test_report_preset_shows_a_texture_sets_normal_map_as_baked(bench, technique):
    """A texture set's normal map is baked from its height map, so by default it follows the
    relief; under the report preset (strength 1) it is shown as baked, as before the shared
    relief: the same image as the same map given as an image of its own (used as it is)."""
    from PIL import Image

    from bumptool.preprocess.textures import texture_set
    from bumptool.render.scene import apply_preset

    files = texture_set("bricks")
    obj = SceneObject(name="p", mesh="plane", transform=FACING, texture_set="bricks", repetitions=(2.0, 2.0))
    camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=35.0, distance=3.0, fov=35.0)
    lights = [Light(position=(-2.0, 1.0, 2.0), intensity=1.2)]
    preset = Scene(objects=[obj.copy(params={})], lights=lights)
    apply_preset(preset, "report")
    given = Scene(objects=[obj.copy(textures={"normal": np.asarray(Image.open(files.normal).convert("RGB"))},
                                    params={"height_scale": 0.04})], lights=lights)
    follow = Scene(objects=[obj.copy(relief_depth=0.12)], lights=lights)
    a = bench.render(preset, technique, camera, f"set-preset-{technique}", size=(160, 160))
    b = bench.render(given, technique, camera, f"set-given-{technique}", size=(160, 160))
    c = bench.render(follow, technique, camera, f"set-follow-{technique}", size=(160, 160))
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 2
    assert np.abs(c.astype(int) - b.astype(int)).mean() > 2.0  # following a deeper relief differs
