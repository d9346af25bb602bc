"""The wheel: build it offline, install it into a throwaway venv, bake from there.

The throwaway venv gets no third-party packages of its own: a .pth line points its
site-packages at the project venv's, so nothing is downloaded. A .pth *line* only appends that
folder to sys.path (the .pth files inside it, such as the editable-install finder, are not run),
so ``bumptool`` itself can only come from the wheel.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from gltf_check import assert_valid

ROOT = Path(__file__).resolve().parent.parent
SHADER_SUFFIXES = {".glsl", ".vert", ".frag", ".tesc", ".tese"}

PROBE = r"""
import importlib.metadata as md, importlib.util, json, site, sys
import bumptool, bumptool.plugins, bumptool.resources as r
eps = md.entry_points(group="bumptool")
print(json.dumps({
    "bumptool": bumptool.__file__,
    "plugins": bumptool.plugins.__file__,
    "shaders": str(r.shaders_dir()),
    "assets": str(r.assets_dir()),
    "site": site.getsitepackages(),
    "top_level": {n: importlib.util.find_spec(n) is not None for n in ("plugins", "shaders", "assets")},
    "entry_points": {ep.name: ep.value for ep in eps},
    "entry_point_files": {ep.name: ep.load().__file__ for ep in eps},
}))
"""


def run(cmd, cwd, env=None, timeout=600):
    result = subprocess.run(
        [str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )
    assert result.returncode == 0, f"{cmd} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}"
    return result


def source_copy(dest: Path) -> Path:
    """The working tree's tracked and untracked-but-not-ignored files, copied (builds stay out of it)."""
    listing = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
        capture_output=True, text=True,
    )
    if listing.returncode != 0:  # not a git checkout (an unpacked sdist): copy the tree
        skip = shutil.ignore_patterns(".git", ".venv", "node_modules", "build", "dist", "*.egg-info",
                                      "__pycache__", ".pytest_cache")
        shutil.copytree(ROOT, dest, ignore=skip)
        return dest
    for name in filter(None, listing.stdout.split("\0")):
        src = ROOT / name
        if src.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)
    return dest


def build_wheel(src: Path, dist: Path) -> Path:
    if importlib.util.find_spec("build") is not None:
        cmd = [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", dist, src]
    else:
        cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", dist, src]
    run(cmd, src)
    (wheel,) = dist.glob("bumptool-*.whl")
    return wheel


def repo_files(folder: str, suffixes: set[str]) -> set[str]:
    base = ROOT / folder
    return {
        str(p.relative_to(base)) for p in base.rglob("*")
        if p.is_file() and p.suffix in suffixes and "__pycache__" not in p.parts
    }


@pytest.mark.slow
def test_wheel_installs_and_bakes_from_a_throwaway_venv(tmp_path):
    wheel = build_wheel(source_copy(tmp_path / "src"), tmp_path / "dist")

    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path)
    python = venv / "bin" / "python"
    run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
         "--disable-pip-version-check", "-q", wheel], tmp_path)
    site = Path(run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                    tmp_path).stdout.strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "_project_dependencies.pth").write_text("\n".join(sorted(deps)) + "\n")

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    work = tmp_path / "work"  # not the repository: nothing may come from the source tree
    work.mkdir()

    probe = json.loads(run([python, "-c", PROBE], work, env).stdout)
    installed = site / "bumptool"
    for key in ("bumptool", "plugins", "shaders", "assets"):
        assert Path(probe[key]).resolve().is_relative_to(installed.resolve()), (key, probe[key])
    assert probe["top_level"] == {"plugins": False, "shaders": False, "assets": False}
    for name in ("plugins", "shaders", "assets"):
        assert not (site / name).exists() and not (site / f"{name}.py").exists()
    # every shader file of the repository is in the wheel, at the same relative place
    shaders = Path(probe["shaders"])
    assert repo_files("shaders", SHADER_SUFFIXES) <= {
        str(p.relative_to(shaders)) for p in shaders.rglob("*") if p.is_file()
    }
    assert repo_files("shaders", SHADER_SUFFIXES), "the repository has shader files to check"
    assert {f"{p}" for p in repo_files("plugins", {".py"} | SHADER_SUFFIXES)} <= {
        str(p.relative_to(installed / "plugins")) for p in (installed / "plugins").rglob("*") if p.is_file()
    }
    assert (Path(probe["assets"]) / "teapot" / "teapot_newell_32patches_306cp.txt").is_file()
    # the built-in techniques are entry points of the installed distribution, loaded from the wheel
    assert {"basic", "blinn_bump", "normal", "parallax", "displacement"} <= set(probe["entry_points"])
    for name, file in probe["entry_point_files"].items():
        assert Path(file).resolve().is_relative_to(installed.resolve()), (name, file)

    bumptool = venv / "bin" / "bumptool"
    assert run([bumptool, "--version"], work, env).stdout.strip().startswith("bumptool ")

    # bake normal
    ramp = (np.add.outer(np.arange(64), np.arange(64)) * 2).astype(np.uint8)
    Image.fromarray(ramp, "L").save(work / "height.png")
    run([bumptool, "bake", "normal", "height.png", "-o", "normal.png"], work, env)
    normal = np.asarray(Image.open(work / "normal.png"))
    assert normal.shape == (64, 64, 3) and normal[..., 2].min() > 128  # z up, a real normal map

    # bake mesh, unwrapping in the xatlas worker process (which must also run from the wheel)
    import trimesh

    trimesh.creation.icosphere(2).export(work / "ball.ply")
    report = json.loads(run([bumptool, "bake", "mesh", "ball.ply", "-o", "ball.glb", "--json"],
                            work, env).stdout)
    assert report["unwrapped"] is True and report["uv_charts"] > 0 and report["faces"] == 320
    assert_valid(work / "ball.glb")
