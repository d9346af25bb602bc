"""Hostile inputs through the real CLI (a subprocess each): scene files that reach outside their
folder, singular transforms, deep TOML, an unknown bench baseline, and a texture whose header
claims far more pixels than the budget. Each must be one line on stderr naming the file and the
problem, exit code 2, no traceback, no output file, inputs untouched, and bounded memory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool, snapshot

from bumptool.preprocess.pngwrite import write_png

sys.path.insert(0, str(Path(__file__).parent))
from test_image_errors import bomb_full_png  # noqa: E402 - one generator of real PNG bombs


@pytest.fixture(scope="module")
def env(tmp_path_factory) -> dict:
    environment = dict(os.environ, COLUMNS="200", PYTHONWARNINGS="default")
    environment["BUMPTOOL_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    for name in ("BUMPTOOL_MAX_PIXELS", "BUMPTOOL_PLUGINS", "BUMPTOOL_BLOCK_PLUGINS"):
        environment.pop(name, None)
    return environment


def bumptool(args: list[str], cwd: Path, env: dict) -> subprocess.CompletedProcess:
    return run_bumptool(args, cwd=cwd, env=env, timeout=180)


@pytest.fixture
def hostile_scene(tmp_path) -> Path:
    """tmp_path/secret.png outside, and scene/evil.toml whose object renders it as its diffuse."""
    write_png(tmp_path / "secret.png", np.full((16, 16, 3), (250, 10, 10), np.uint8))
    (tmp_path / "scene").mkdir()
    (tmp_path / "scene" / "evil.toml").write_text(
        '[[objects]]\nmesh = "plane"\ntextures = { diffuse = "../secret.png" }\n')
    return tmp_path / "scene" / "evil.toml"


@pytest.mark.parametrize("command", [
    ["render", "scene/evil.toml", "--size", "32x32", "--out", "out.png"],
    ["bench", "scene/evil.toml", "--size", "32x32", "--frames", "1"],
    ["view", "scene/evil.toml", "--exit-after", "1"],
])
def test_scene_reaching_outside_its_folder_is_refused_by_default(tmp_path, env, hostile_scene, command):
    before = snapshot(tmp_path)
    result = bumptool(command, tmp_path, env)
    assert_refused(result, "scene/evil.toml", "objects[0].textures.diffuse", "lies outside the scene's folder",
                   "--no-confine", stdout="", unchanged=before, absent=(tmp_path / "out.png",))


def test_no_confine_renders_a_trusted_scene_with_outside_files(tmp_path, env, hostile_scene):
    result = bumptool(["render", "scene/evil.toml", "--size", "32x32", "--out", "out.png", "--no-confine",
                       "--camera", "0,89,2"], tmp_path, env)
    assert result.returncode == 0, result.stderr
    from PIL import Image

    image = np.asarray(Image.open(tmp_path / "out.png").convert("RGB")).astype(int)
    centre = image[12:20, 12:20]
    assert (centre[..., 0] > 2 * centre[..., 1]).all()  # the outside texture (red) is what is shown


@pytest.mark.parametrize(("toml", "needle"), [
    ('[[objects]]\nmesh = "plane"\nscale = [0, 0, 0]\n', "objects[0].scale"),
    ("x = " + "[" * 50_000 + "]" * 50_000 + "\n", "nested too deeply"),
])
def test_singular_scale_and_deep_toml_are_one_line(tmp_path, env, toml, needle):
    (tmp_path / "s.toml").write_text(toml)
    for command in (["render", "s.toml", "--size", "32x32", "--out", "o.png"], ["bench", "s.toml", "--frames", "1"]):
        assert_refused(bumptool(command, tmp_path, env), "s.toml", needle, absent=(tmp_path / "o.png",))


def test_unknown_bench_baseline_is_refused_before_rendering(tmp_path, env):
    result = bumptool(["bench", "--baseline", "nosuch", "--size", "32x32", "--frames", "1"], tmp_path, env)
    assert_refused(result, "--baseline 'nosuch' is not a registered technique", "basic", stdout="")


# The child reports its own high-water mark (VmHWM, per address space, fresh at exec).
_PEAK = """
import atexit, sys
def _peak():
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                sys.stdout.write("VmHWM " + line.split()[1])
atexit.register(_peak)
sys.argv = ["bumptool", *sys.argv[1:]]
from bumptool.cli import main
main()
"""


def test_render_texture_over_the_budget_is_refused_from_its_header(tmp_path, env):
    """The issue's case: a 170 KB height PNG declaring 13000^2, accepted by render --texture,
    cost 5.2 GB. It is a complete, valid PNG; the header alone refuses it now."""
    (tmp_path / "huge.png").write_bytes(bomb_full_png(13000, 13000))
    assert (tmp_path / "huge.png").stat().st_size < 200_000
    result = subprocess.run([sys.executable, "-c", _PEAK, "render", "--technique", "normal", "--size", "32x32",
                             "--texture", "height=huge.png", "--out", "o.png"],
                            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=180)
    assert_refused(result, "huge.png", "13000x13000 = 169000000 pixels, over the limit of 67108864 pixels")
    peak_mib = int(result.stdout.split("VmHWM ")[1]) / 1024
    print(f"\npeak RSS refusing a 13000x13000 texture: {peak_mib:.0f} MiB")
    assert peak_mib < 300  # the pixels alone would be 161 MiB as bytes, 645 MiB as float32
    assert not (tmp_path / "o.png").exists()
    assert not any(Path(env["BUMPTOOL_CACHE"]).rglob("*.png"))


@pytest.mark.parametrize("route", ["scene-diffuse", "scene-height", "texture-diffuse", "texture-normal"])
def test_every_texture_route_applies_the_budget(tmp_path, env, route):
    (tmp_path / "big.png").write_bytes(bomb_full_png(9000, 9000))  # 81 M pixels: just over 8192^2
    where, role = route.split("-")
    if where == "scene":
        (tmp_path / "s.toml").write_text(
            f'[[objects]]\nmesh = "plane"\ntechnique = "normal"\ntextures = {{ {role} = "big.png" }}\n')
        command = ["render", "s.toml", "--size", "32x32", "--out", "o.png"]
    else:
        command = ["render", "--technique", "normal", "--size", "32x32", "--texture", f"{role}=big.png",
                   "--out", "o.png"]
    assert_refused(bumptool(command, tmp_path, env), "big.png", "9000x9000 = 81000000 pixels, over the limit",
                   absent=(tmp_path / "o.png",))
