"""`bumptool render`, `bench` and `plugins` through the real CLI in subprocesses, on real EGL (llvmpipe here).

Images are small (256x160) to keep llvmpipe fast; every successful render also reports the GL
error state it left (``gl_error`` in the JSON), which must be GL_NO_ERROR.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool, snapshot
from PIL import Image

W, H = 256, 160
SIZE = f"{W}x{H}"
BUILTINS = ["basic", "blinn_bump", "normal", "parallax", "displacement"]


def installed_techniques() -> list[str]:
    """What `--technique all` draws here, in its order: the built-ins first, then every
    third-party technique installed in this environment (make setup installs the example
    plugin examples/bumptool-relief; a bare `pip install -e .` has none)."""
    from bumptool.render.registry import load_plugins

    registry = load_plugins(entry_points=None)
    names = registry.names()
    assert names[: len(BUILTINS)] == BUILTINS, names
    ORDER.update({name: registry.get(name).order for name in names})
    return names


ORDER: dict[str, int] = {}  # technique -> Technique.order
TECHNIQUES = installed_techniques()
GAP = 4  # pixels between the panels of --technique all (headless.side_by_side)
LABEL_ROWS = 24  # the label band at the top of each panel, left out of panel comparisons


def bumptool(*args: str, cwd: Path, env: dict | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return run_bumptool(args, cwd=cwd, env=env, timeout=timeout)


def ok(result: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert result.returncode == 0, result.stderr
    return result


def load(path: Path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB")).astype(np.float64)


def changed(a: np.ndarray, b: np.ndarray, level: float = 12.0) -> float:
    """Fraction of the objects' pixels (those unlike the background, taken from the bottom-right
    corner, in either image) whose largest channel difference exceeds ``level``."""
    background = a[-1, -1]
    objects = (np.abs(a - background).max(axis=2) > 10) | (np.abs(b - background).max(axis=2) > 10)
    if not objects.any():
        return 0.0
    return float((np.abs(a - b).max(axis=2)[objects] > level).mean())


@pytest.fixture(scope="module")
def env(tmp_path_factory) -> dict:
    """The environment for every run: a private cache (derived normal maps land there)."""
    environment = dict(os.environ)
    environment["BUMPTOOL_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    for name in ("BUMPTOOL_PLUGINS", "BUMPTOOL_BLOCK_PLUGINS", "BUMPTOOL_STRICT_PLUGINS"):
        environment.pop(name, None)
    return environment


@pytest.fixture(scope="module")
def renders(tmp_path_factory, env) -> dict:
    """Each installed technique rendered over the default scene: name → (image, JSON summary)."""
    folder = tmp_path_factory.mktemp("renders")
    out = {}
    for name in TECHNIQUES:
        result = ok(bumptool("render", "--technique", name, "--size", SIZE, "--out", f"{name}.png", "--json", cwd=folder, env=env))
        out[name] = (load(folder / f"{name}.png"), json.loads(result.stdout))
    return out


@pytest.mark.parametrize("name", TECHNIQUES)
def test_every_technique_renders_the_default_scene(renders, name):
    image, summary = renders[name]
    assert image.shape == (H, W, 3)
    assert image.std() > 10.0  # not a uniform picture
    assert summary["technique"] == name and summary["size"] == [W, H] and summary["frames"] == 1
    assert summary["gl_error"] == "GL_NO_ERROR"
    assert [o["name"] for o in summary["objects"]] == ["plane", "sphere", "teapot"]
    assert all(o["error"] is None and o["primitives"] > 0 for o in summary["objects"])
    # the three objects are drawn: each third of the image holds lit, non-background pixels
    background = image[2, W // 2]
    for third in range(3):
        band = image[:, third * W // 3 : (third + 1) * W // 3]
        assert (np.abs(band - background).max(axis=2) > 30).mean() > 0.03


def test_techniques_differ_from_basic(renders):
    basic = renders["basic"][0]
    for name in ("normal", "blinn_bump", "parallax", "displacement"):
        assert changed(renders[name][0], basic) > 0.05, name


def test_technique_all_is_the_single_renders_side_by_side(tmp_path, env, renders):
    result = ok(bumptool("render", "--technique", "all", "--size", SIZE, "--out", "all.png", "--json", cwd=tmp_path, env=env))
    image = load(tmp_path / "all.png")
    n = len(TECHNIQUES)
    assert image.shape == (H, n * W + (n - 1) * GAP, 3)
    summary = json.loads(result.stdout)
    assert summary["technique"] == "all" and summary["image_size"] == [image.shape[1], H]
    assert [t["technique"] for t in summary["techniques"]] == TECHNIQUES
    assert all(t["error"] is None and t["primitives"] > 0 for t in summary["techniques"])
    panels = [image[:, i * (W + GAP) : i * (W + GAP) + W] for i in range(n)]
    for name, panel in zip(TECHNIQUES, panels):
        # same camera and lights as the single renders; the label band differs
        assert np.abs(panel[LABEL_ROWS:] - renders[name][0][LABEL_ROWS:]).mean() < 0.5, name
        assert panel[:LABEL_ROWS, :40].max() > 200  # white label text on the dark band
    # the built-ins differ pairwise; a third-party technique may legitimately look like one of
    # them (the example relief mapping marches the same relief as parallax, adding only
    # self-shadows, which the default scene's high lights barely cast): its panel is checked
    # against its own single render above
    b = len(BUILTINS)
    for i in range(b):
        for j in range(i + 1, b):
            assert changed(panels[i][LABEL_ROWS:], panels[j][LABEL_ROWS:]) > 0.02, (TECHNIQUES[i], TECHNIQUES[j])


def test_camera_changes_the_view(tmp_path, env, renders):
    result = ok(bumptool("render", "--technique", "basic", "--size", SIZE, "--camera", "40,30,8", "--out", "c.png", "--json", cwd=tmp_path, env=env))
    camera = json.loads(result.stdout)["camera"]
    assert (camera["azimuth"], camera["elevation"], camera["distance"]) == (40.0, 30.0, 8.0)
    default_camera = renders["basic"][1]["camera"]
    assert camera["target"] == pytest.approx(default_camera["target"])  # orbits the scene's centre
    assert changed(load(tmp_path / "c.png"), renders["basic"][0]) > 0.3


def test_the_bright_side_follows_the_light(tmp_path, env):
    sides = {}
    for side, x in (("left", "-6"), ("right", "6")):
        ok(bumptool("render", "--technique", "basic", "--size", SIZE, f"--light={x},0,3,1,1,1,1.5", "--out", f"{side}.png", cwd=tmp_path, env=env))
        image = load(tmp_path / f"{side}.png")
        luminance = image @ np.array([0.2126, 0.7152, 0.0722])
        sphere = luminance[H // 4 : 3 * H // 4, 2 * W // 5 : 3 * W // 5]  # the sphere in the middle
        half = sphere.shape[1] // 2
        sides[side] = (sphere[:, :half].mean(), sphere[:, half:].mean())
    (left_l, left_r), (right_l, right_r) = sides["left"], sides["right"]
    assert left_l > left_r + 10 and right_r > right_l + 10


def test_param_changes_the_image(tmp_path, env, renders):
    ok(bumptool("render", "--technique", "blinn_bump", "--size", SIZE, "--param", "scale=400", "--out", "p.png", cwd=tmp_path, env=env))
    assert changed(load(tmp_path / "p.png"), renders["blinn_bump"][0]) > 0.1


def test_unknown_or_bad_param_exits_2_naming_the_key(tmp_path, env):
    for param, words in (("nope=1", ("nope", "strength")), ("strength=99", ("strength", "10.0"))):
        result = bumptool("render", "--technique", "normal", "--size", SIZE, "--param", param, "--out", "x.png", cwd=tmp_path, env=env)
        assert result.returncode == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: --param")
        assert all(word in lines[0] for word in words)
        assert not (tmp_path / "x.png").exists()


def test_height_texture_derives_a_normal_map(tmp_path, env, renders):
    from bumptool.preprocess.pngwrite import write_png

    y, x = np.mgrid[0:128, 0:128] / 128.0
    write_png(tmp_path / "bumps.png", ((0.5 + 0.5 * np.sin(x * 8 * np.pi) * np.sin(y * 8 * np.pi)) * 255).astype(np.uint8))
    write_png(tmp_path / "flat.png", np.full((128, 128), 128, np.uint8))
    cache = Path(env["BUMPTOOL_CACHE"]) / "derived-normals"
    before = set(cache.glob("*.png")) if cache.exists() else set()
    for name in ("bumps", "flat"):
        ok(bumptool("render", "--technique", "normal", "--size", SIZE, "--texture", f"height={name}.png", "--out", f"n-{name}.png", cwd=tmp_path, env=env))
    assert len(set(cache.glob("*.png")) - before) == 2  # one derived map per height map, cached
    bumps, flat = load(tmp_path / "n-bumps.png"), load(tmp_path / "n-flat.png")
    assert changed(bumps, flat, level=8) > 0.1
    # a flat height map derives a flat normal map: normal mapping then shades like basic
    assert changed(flat, renders["basic"][0], level=8) < 0.005


def test_frames_json(tmp_path, env):
    result = ok(bumptool("render", "--technique", "parallax", "--size", SIZE, "--frames", "3", "--json", cwd=tmp_path, env=env))
    summary = json.loads(result.stdout)
    for key in ("technique", "size", "frames", "cpu_ms_median", "gpu_ms_median", "frame_ms_median", "primitives", "gl_renderer"):
        assert key in summary
    assert summary["technique"] == "parallax" and summary["size"] == [W, H] and summary["frames"] == 3
    assert summary["primitives"] == sum(o["primitives"] for o in summary["objects"]) > 0
    assert summary["gl_renderer"].strip()
    assert 0.0 < summary["cpu_ms_median"] <= summary["frame_ms_median"]
    if "llvmpipe" in summary["gl_renderer"]:  # no meaningless GPU figures on a software renderer
        assert summary["gpu_ms_median"] is None and summary["gpu_ms_note"] == "n/a (software renderer)"
    else:
        assert summary["gpu_ms_median"] >= 0.0
    assert summary["out"] is None and not list(tmp_path.iterdir())  # --json alone writes nothing


def test_mesh_file_renders_with_its_material_texture(tmp_path, env):
    from bumptool.preprocess import meshio, primitives

    yy, xx = np.mgrid[0:64, 0:64]
    checker = (((xx // 8) + (yy // 8)) % 2).astype(bool)
    texture = np.zeros((64, 64, 3), np.uint8)
    texture[checker], texture[~checker] = (230, 80, 25), (30, 80, 225)  # orange and blue squares
    mesh = primitives.uv_sphere(rings=16, segments=32)
    material = meshio.Material(name="checker", base_color_texture=meshio.Texture(Image.fromarray(texture)))
    meshio.write_glb(tmp_path / "ball.glb", [mesh.copy(material=material)])
    result = ok(bumptool("render", "ball.glb", "--size", SIZE, "--out", "ball.png", "--json", cwd=tmp_path, env=env))
    summary = json.loads(result.stdout)
    assert [o["name"] for o in summary["objects"]] == ["sphere"] and summary["primitives"] == mesh.face_count
    image = load(tmp_path / "ball.png")
    r, b = image[..., 0], image[..., 2]
    assert ((r > b + 60).mean() > 0.03) and ((b > r + 60).mean() > 0.03)  # both colours of the map show


def test_toml_scene_renders_with_its_camera_lights_and_params(tmp_path, env):
    (tmp_path / "scene.toml").write_text(
        "[camera]\nmode = 'orbit'\nazimuth = 10.0\nelevation = 5.0\ndistance = 4.0\nfov = 40.0\n"
        "[[lights]]\nposition = [0.0, 0.0, 5.0]\nintensity = 1.5\n"
        "[[objects]]\nname = 'ball'\nmesh = 'sphere'\ntexture_set = 'bricks'\ntechnique = 'parallax'\n"
        "params = { height_scale = 0.08 }\n"
    )
    result = ok(bumptool("render", "scene.toml", "--size", SIZE, "--out", "s.png", "--json", cwd=tmp_path, env=env))
    summary = json.loads(result.stdout)
    assert summary["technique"] == "scene" and [o["name"] for o in summary["objects"]] == ["ball"]
    assert summary["objects"][0]["technique"] == "parallax" and summary["objects"][0]["error"] is None
    assert (summary["camera"]["azimuth"], summary["camera"]["distance"], summary["camera"]["fov"]) == (10.0, 4.0, 40.0)
    image = load(tmp_path / "s.png")
    assert (np.abs(image - image[0, 0]).max(axis=2) > 30).mean() > 0.2  # the close-up sphere fills the frame
    # --param overrides the scene's value; a key the scene's techniques lack is an error
    result = bumptool("render", "scene.toml", "--size", SIZE, "--param", "scale=3", "--json", cwd=tmp_path, env=env)
    assert result.returncode == 2 and "parallax: height_scale" in result.stderr


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["missing.toml"], ["missing.toml", "no such file"]),
        (["bad.toml"], ["bad.toml", "TOML"]),
        (["--technique", "nope"], ["nope", "basic"]),
        (["--size", "12x"], ["--size", "12x"]),
        (["--size", "0x10"], ["--size"]),
        (["--camera", "1,2"], ["--camera", "1,2"]),
        (["--camera", "0,95,5"], ["--camera", "elevation"]),
        (["--light", "1,2"], ["--light"]),
        (["--texture", "bump=x.png"], ["--texture", "bump"]),
        (["--texture", "height=missing.png"], ["missing.png"]),
        (["--frames", "0"], ["--frames"]),
    ],
)
def test_bad_inputs_exit_2_with_one_line_and_no_output(tmp_path, env, args, words):
    (tmp_path / "bad.toml").write_text("[[objects]\nmesh = 'sphere'\n")
    size = [] if "--size" in args else ["--size", SIZE]
    before = snapshot(tmp_path)  # no output and no temporary may be left
    result = bumptool("render", *args, *size, "--out", "out.png", cwd=tmp_path, env=env)
    assert_refused(result, *words, unchanged=before, absent=(tmp_path / "out.png",))


def test_output_path_checks(tmp_path, env):
    (tmp_path / "taken.png").write_bytes(b"not overwritten")
    for out, words in (("taken.png", "--force"), ("x.jpg", ".png"), ("nodir/x.png", "folder")):
        result = bumptool("render", "--size", SIZE, "--out", out, cwd=tmp_path, env=env)
        assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
        assert words in result.stderr
    assert (tmp_path / "taken.png").read_bytes() == b"not overwritten"
    ok(bumptool("render", "--technique", "basic", "--size", "32x20", "--out", "taken.png", "--force", cwd=tmp_path, env=env))
    assert load(tmp_path / "taken.png").shape == (20, 32, 3)


def test_no_egl_is_one_line_exit_2(tmp_path, env):
    broken = dict(env, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "no-such-vendor.json"), EGL_PLATFORM="surfaceless")
    result = bumptool("render", "--size", SIZE, "--out", "x.png", cwd=tmp_path, env=broken)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "EGL" in lines[0], result.stderr
    assert not (tmp_path / "x.png").exists()


def test_plugins_json_lists_the_built_ins(tmp_path, env):
    records = json.loads(ok(bumptool("plugins", "--json", cwd=tmp_path, env=env)).stdout)
    by_name = {r["name"]: r for r in records}
    for name in BUILTINS:
        record = by_name[name]
        assert record["techniques"] == [name] and record["status"] == "ok" and record["error"] is None
        assert record["distribution"] == "bumptool" and record["version"]
        assert record["hooks"] == ["register_techniques"]


FIXTURE_PLUGIN = """
from pathlib import Path

from bumptool import hookimpl
from bumptool.render.technique import Technique
from bumptool.resources import shaders_dir

HERE = Path(__file__).parent


@hookimpl
def register_techniques(register):
    register(Technique(
        name="bad_shader", label="Bad shader", description="its fragment stage does not compile",
        shader_dir=HERE, vertex="bad.vert", fragment="bad.frag", order=950,
    ))
"""


def install_fixture_plugins(folder: Path) -> Path:
    """Two third-party plugins as pip installs them (module + dist-info): one whose shader does
    not compile, one that fails to import."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "cli_fixture_plugin.py").write_text(FIXTURE_PLUGIN)
    (folder / "cli_broken_import.py").write_text("import no_such_module_here\n")
    (folder / "bad.vert").write_text('#version 410 core\n#include "lib/vertex.glsl"\nvoid main() { surface_vertex(); }\n')
    (folder / "bad.frag").write_text("#version 410 core\nout vec4 f_color;\nvoid main() { f_color = vec4(1.0) + ; }\n")
    info = folder / "cli_fixture-1.0.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: cli-fixture\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[bumptool]\ncli_fixture = cli_fixture_plugin\ncli_broken = cli_broken_import\n"
    )
    return folder


def test_failed_plugins_are_reported_and_the_rest_still_render(tmp_path, env):
    plugin_env = dict(env, PYTHONPATH=str(install_fixture_plugins(tmp_path / "site")))
    records = {r["name"]: r for r in json.loads(ok(bumptool("plugins", "--json", cwd=tmp_path, env=plugin_env)).stdout)}
    assert records["basic"]["status"] == "ok"
    broken = records["cli_broken"]
    assert broken["status"] == "failed" and "no_such_module_here" in broken["error"]
    assert "cli_broken_import.py:1" in broken["error"]  # file:line
    shader = records["cli_fixture"]
    assert shader["distribution"] == "cli-fixture" and shader["version"] == "1.0"
    assert shader["techniques"] == ["bad_shader"] and shader["status"] == "failed"
    assert "bad.frag" in shader["error"] and shader["errors"][0]["phase"] == "compile"
    # without compiling, only the import failure is known
    quick = {r["name"]: r for r in json.loads(ok(bumptool("plugins", "--json", "--no-compile", cwd=tmp_path, env=plugin_env)).stdout)}
    assert quick["cli_fixture"]["status"] == "ok" and quick["cli_broken"]["status"] == "failed"
    # the table names the failure and where
    table = ok(bumptool("plugins", cwd=tmp_path, env=plugin_env)).stdout
    assert "failed" in table and "bad.frag" in table
    # naming the broken technique is an error; "all" draws a panel saying why, plus a notice
    result = bumptool("render", "--technique", "bad_shader", "--size", SIZE, "--out", "x.png", cwd=tmp_path, env=plugin_env)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1 and "bad.frag" in result.stderr
    result = ok(bumptool("render", "--technique", "all", "--size", "96x60", "--out", "all.png", "--json", cwd=tmp_path, env=plugin_env))
    summary = json.loads(result.stdout)
    # (the plugin that failed to import gets its labelled panel too: issue 10 §6.4)
    # in listing order (Technique.order, then name): bad_shader's order is 950; the import
    # failure has no technique to order and comes last
    ranked = sorted([(ORDER[name], name) for name in TECHNIQUES] + [(950, "bad_shader")])
    assert [t["technique"] for t in summary["techniques"]] == [name for _, name in ranked] + ["cli_broken"]
    by_name = {t["technique"]: t for t in summary["techniques"]}
    assert all(by_name[n]["error"] and by_name[n]["frames"] == 0 for n in ("bad_shader", "cli_broken"))
    assert all(by_name[n]["error"] is None for n in TECHNIQUES)
    n = len(TECHNIQUES) + 2
    assert "bad_shader" in result.stderr and load(tmp_path / "all.png").shape == (60, n * 96 + (n - 1) * GAP, 3)


def test_render_of_a_mesh_prints_the_loaders_notices(tmp_path):
    """What the mesh loader has to say (here: an OBJ whose MTL file is missing) reaches the user
    of render, as it does bake mesh's: one notice line, and the mesh still renders."""
    (tmp_path / "tri.obj").write_text(
        "mtllib gone.mtl\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0.5 1\n"
        "vn 0 0 1\nusemtl skin\nf 1/1/1 2/2/1 3/3/1\n")
    result = ok(bumptool("render", "tri.obj", "--technique", "basic", "--size", "64x64",
                         "--out", "tri.png", cwd=tmp_path))
    lines = [line for line in result.stderr.splitlines() if "gone.mtl" in line]
    assert len(lines) == 1 and lines[0].startswith("notice: ") and "not found" in lines[0], result.stderr
    image = load(tmp_path / "tri.png")
    assert image.shape == (64, 64, 3) and image.std() > 5  # the triangle is drawn


def test_render_and_bench_refuse_to_write_onto_a_file_the_scene_reads(tmp_path):
    """--force replaces an existing output, never one of the scene's own inputs (its maps)."""
    from bumptool.preprocess.pngwrite import write_png

    write_png(tmp_path / "d.png", np.full((8, 8, 3), 90, np.uint8))
    (tmp_path / "s.toml").write_text('[[objects]]\nmesh = "plane"\ntextures = { diffuse = "d.png" }\n')
    before = (tmp_path / "d.png").read_bytes()
    for args in (["render", "s.toml", "--technique", "basic", "--size", "32x32", "--out", "d.png", "--force"],
                 ["bench", "s.toml", "--size", "32x32", "--frames", "1", "--plot", "d.png", "--force"]):
        result = bumptool(*args, cwd=tmp_path)
        assert result.returncode == 2, (args, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and "d.png" in lines[0] and "input" in lines[0], result.stderr
        assert (tmp_path / "d.png").read_bytes() == before
