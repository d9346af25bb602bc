"""The plugin author's tools: ``plugins --check``, ``--plugin PATH``, ``bumptool.testing`` and the
``new-technique`` scaffold, through the real CLI and real EGL contexts (llvmpipe here)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from cli_contract import run_bumptool

from bumptool import hookimpl
from bumptool.resources import shaders_dir

DATA = Path(__file__).parent / "data" / "plugins"
HOSTILE = DATA / "hostile"
TOON = DATA / "bumptool_fixture_toon"


def cli(*args: str, cwd: Path | None = None, pythonpath: Path | None = None, timeout: float = 180, **env_changes: str):
    env = dict(os.environ)
    for name in ("BUMPTOOL_PLUGINS", "BUMPTOOL_BLOCK_PLUGINS", "BUMPTOOL_STRICT_PLUGINS", "BUMPTOOL_PLUGIN_PATH"):
        env.pop(name, None)
    env["PYTHONPATH"] = str(pythonpath) if pythonpath else ""
    env.update(env_changes)
    return run_bumptool(args, cwd=cwd, env=env, timeout=timeout)


def error_line(result) -> str:
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr
    (line,) = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    return line


# -------------------------------------------------------------------------- plugins --check


def test_check_renders_each_technique_and_warns_about_an_inactive_parameter_uniform():
    result = cli("plugins", "--check", "--json", "typo", "basic", pythonpath=HOSTILE, BUMPTOOL_PLUGINS="bumptool,hostile_typo")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    checks = {c["name"]: c for c in data["techniques"]}
    assert list(checks) == ["typo", "basic"] and data["ok"] is True
    assert checks["basic"]["warnings"] == [] and checks["basic"]["primitives"] > 0
    assert 0.05 < checks["basic"]["lit_fraction"] < 1.0
    (warning,) = checks["typo"]["warnings"]
    assert "'glosiness'" in warning and "u_glosiness is not active" in warning
    plugins = {p["name"]: p for p in data["plugins"]}
    assert plugins["hostile_typo"]["warnings"] == [warning]  # also on the plugin's record
    plain = cli("plugins", "--check", "--json", "plain", pythonpath=HOSTILE, BUMPTOOL_PLUGINS="hostile_typo")
    assert plain.returncode == 0, plain.stderr
    (check,) = json.loads(plain.stdout)["techniques"]
    assert check["ok"] and check["warnings"] == [
        "plain.frag never calls surface_output(): the debug views and the back-face marker do nothing "
        "(end main() with f_color = surface_output(...))"
    ]


def test_check_fails_with_exit_2_on_compile_and_load_failures():
    result = cli("plugins", "--check", "--json", pythonpath=DATA, BUMPTOOL_PLUGINS="basic,fixture_badshader,fixture_broken")
    line = error_line(result)
    assert "2 of 3 failed" in line and "fixture_badshader" in line and "fixture_broken" in line
    checks = {c["name"]: c for c in json.loads(result.stdout)["techniques"]}
    assert checks["basic"]["ok"] is True
    assert checks["fixture_badshader"]["phase"] == "compile" and "bad.frag:9" in checks["fixture_badshader"]["error"]
    assert checks["fixture_broken"]["phase"] == "load" and checks["fixture_broken"]["plugin"] == "fixture_broken"


def test_check_names_an_unknown_technique():
    assert "unknown technique 'nosuch'" in error_line(cli("plugins", "--check", "nosuch"))
    assert "NAMEs are for --check" in cli("plugins", "basic").stderr


# -------------------------------------------------------------------------- --plugin PATH


def test_plugin_path_loads_a_package_folder_or_a_module_file(tmp_path):
    result = cli("render", "--plugin", str(TOON), "--technique", "toon", "--size", "64x48", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["technique"] == "toon"
    module = tmp_path / "flat_probe.py"
    module.write_text(
        "from bumptool import Technique, hookimpl\n"
        f"SHADERS = {str(shaders_dir() / 'techniques' / 'basic')!r}\n"
        "@hookimpl\n"
        "def register_techniques(register):\n"
        "    register(Technique(name='flat_probe', label='Flat probe', description='', shader_dir=SHADERS,\n"
        "                       fragment='basic.frag'))\n"
    )
    listed = cli("plugins", "--json", "--no-compile", BUMPTOOL_PLUGIN_PATH=str(module))
    assert listed.returncode == 0, listed.stderr
    record = {p["name"]: p for p in json.loads(listed.stdout)}["flat_probe"]
    assert record["status"] == "ok" and record["techniques"] == ["flat_probe"] and record["module"] == str(module)


def test_plugin_path_errors_are_one_line(tmp_path):
    assert "no such plugin file or folder" in error_line(cli("plugins", "--plugin", str(tmp_path / "nope.py")))
    (tmp_path / "notes.txt").write_text("x")
    assert "must be a .py module file or a package folder" in error_line(cli("render", "--json", "--plugin", str(tmp_path / "notes.txt")))
    (tmp_path / "empty").mkdir()
    assert "needs an __init__.py" in error_line(cli("bench", "--plugin", str(tmp_path / "empty")))
    assert "no such plugin file or folder" in error_line(cli("view", "--plugin", str(tmp_path / "nope"), "--exit-after", "1"))


# -------------------------------------------------------------------------- bumptool.testing


def test_render_technique_returns_the_image_and_applies_params():
    from bumptool.testing import render_technique

    flat = render_technique("normal", params={"strength": 0.0}, size=(96, 64))
    bumpy = render_technique("normal", params={"strength": 4.0}, size=(96, 64))
    assert flat.shape == (64, 96, 3) and flat.dtype == np.uint8
    assert np.abs(flat.astype(int) - bumpy.astype(int)).max() > 20
    from bumptool.errors import BumptoolError

    with pytest.raises(BumptoolError, match="above the maximum"):
        render_technique("normal", params={"strength": 99.0}, size=(32, 32))
    with pytest.raises(BumptoolError, match="unknown technique 'nosuch'"):
        render_technique("nosuch")


def test_render_technique_twice_on_one_context_leaves_no_gl_error():
    """Each call makes and releases its own renderer; the released one must not stay the bound
    framebuffer (moderngl rebinds it when the next renderer makes its framebuffer)."""
    from bumptool.testing import headless_context, render_technique

    ctx = headless_context()
    ctx.error  # noqa: B018 - reading clears a stale error
    first = render_technique("basic", size=(48, 32), ctx=ctx)
    second = render_technique("basic", size=(48, 32), ctx=ctx)
    assert ctx.error == "GL_NO_ERROR"
    assert np.array_equal(first, second)


def test_use_plugin_registers_a_plugin_for_one_block_only():
    from bumptool import Technique
    from bumptool.render.registry import default_registry
    from bumptool.testing import render_technique, use_plugin

    plugin = types.SimpleNamespace()

    @hookimpl
    def register_techniques(register):
        register(Technique(name="one_test", label="One test", description="", shader_dir=shaders_dir() / "techniques" / "basic",
                           fragment="basic.frag"))

    plugin.register_techniques = register_techniques
    before = default_registry()
    with use_plugin(plugin, "one_test_plugin") as registry:
        assert "one_test" in default_registry() and default_registry() is registry
        assert registry.plugin_for("one_test").name == "one_test_plugin"
        image = render_technique("one_test", size=(48, 32))
        assert image.shape == (32, 48, 3)
    assert default_registry() is before and "one_test" not in before


# -------------------------------------------------------------------------- new-technique


@pytest.mark.parametrize("template", ["basic", "normal", "parallax"])
def test_scaffold_writes_a_distribution_that_loads_and_renders(tmp_path, template):
    name = f"my_{template}"
    made = cli("new-technique", name, "--dir", str(tmp_path / "dist"), "--from", template)
    assert made.returncode == 0, made.stderr
    root = tmp_path / "dist"
    package = root / "src" / f"bumptool_{name}"
    # only a fragment stage: the copy, like its template, uses the host's standard vertex stage
    assert sorted(p.name for p in (package / "shaders").iterdir()) == [f"{name}.frag"]
    assert "vertex=" not in (package / "__init__.py").read_text().replace("# no vertex=", "")
    pyproject = (root / "pyproject.toml").read_text()
    assert f'{name} = "bumptool_{name}"' in pyproject and '"shaders/*"' in pyproject
    assert "from bumptool import Param, Technique, hookimpl" in (package / "__init__.py").read_text()
    ours = cli("render", "--plugin", str(package), "--technique", name, "--size", "64x48", "--out", str(tmp_path / "ours.png"))
    base = cli("render", "--technique", template, "--size", "64x48", "--out", str(tmp_path / "base.png"))
    assert ours.returncode == 0 and base.returncode == 0, ours.stderr + base.stderr
    from PIL import Image

    with Image.open(tmp_path / "ours.png") as a, Image.open(tmp_path / "base.png") as b:
        assert np.array_equal(np.asarray(a), np.asarray(b))  # a faithful copy until edited


def test_scaffolds_own_test_passes_unchanged(tmp_path):
    made = cli("new-technique", "bumpy", "--from", "normal", cwd=tmp_path)
    assert made.returncode == 0, made.stderr
    root = tmp_path / "bumptool-bumpy"
    env = dict(os.environ, BUMPTOOL_PLUGIN_PATH=str(root / "src" / "bumptool_bumpy"))
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(root / "tests")],
                            cwd=root, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "2 passed" in result.stdout  # renders, and its strength parameter changes the picture


def test_scaffold_refuses_bad_names_and_existing_folders_leaving_nothing(tmp_path):
    assert "must match" in error_line(cli("new-technique", "Bad-Name", cwd=tmp_path))
    assert "reserved" in error_line(cli("new-technique", "all", cwd=tmp_path))
    assert "already exists (plugin 'normal')" in error_line(cli("new-technique", "normal", cwd=tmp_path))
    wrong = cli("new-technique", "x", "--from", "toon", cwd=tmp_path)
    assert wrong.returncode == 2 and "'toon'" in wrong.stderr and "parallax" in wrong.stderr  # Typer's usage error
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "keep.txt").write_text("mine")
    assert "exists and is not an empty folder" in error_line(cli("new-technique", "fresh", "--dir", "taken", cwd=tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]
    assert [p.name for p in (tmp_path / "taken").iterdir()] == ["keep.txt"]


def test_testing_fixtures_register_a_plugin_for_one_test(tmp_path):
    """``pytest_plugins = ["bumptool.testing"]`` gives a plugin's own suite the fixtures."""
    (tmp_path / "conftest.py").write_text('pytest_plugins = ["bumptool.testing"]\n')
    (tmp_path / "test_fixture_use.py").write_text(
        "from bumptool.testing import render_technique\n"
        f"TOON = {str(TOON)!r}\n"
        "def test_with_toon(bumptool_plugin, bumptool_context):\n"
        "    registry = bumptool_plugin(TOON)\n"
        "    assert registry.plugin_for('toon').module == TOON\n"
        "    assert render_technique('toon', size=(32, 24), ctx=bumptool_context).shape == (24, 32, 3)\n"
        "def test_toon_is_gone_again():\n"
        "    from bumptool.render.registry import default_registry\n"
        "    assert 'toon' not in default_registry()\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("BUMPTOOL_PLUGIN")}
    env["PYTHONPATH"] = ""
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
                            cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0 and "2 passed" in result.stdout, result.stdout + result.stderr


@pytest.mark.slow
def test_a_wheel_built_from_the_scaffold_carries_its_shaders_and_renders(tmp_path):
    assert cli("new-technique", "wheeled", "--from", "parallax", cwd=tmp_path).returncode == 0
    root = tmp_path / "bumptool-wheeled"
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                            str(tmp_path / "dist"), str(root)], capture_output=True, text=True, timeout=300)
    assert built.returncode == 0, built.stderr
    (wheel,) = (tmp_path / "dist").glob("bumptool_wheeled-0.1.0-*.whl")
    import zipfile

    names = zipfile.ZipFile(wheel).namelist()
    assert "bumptool_wheeled/shaders/wheeled.frag" in names
    site = tmp_path / "site"
    installed = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q", "--target",
                                str(site), str(wheel)], capture_output=True, text=True, timeout=300)
    assert installed.returncode == 0, installed.stderr
    rendered = cli("render", "--technique", "wheeled", "--size", "64x48", "--json", cwd=tmp_path, pythonpath=site)
    assert rendered.returncode == 0, rendered.stderr
    assert json.loads(rendered.stdout)["primitives"] > 0
    listed = {p["name"]: p for p in json.loads(cli("plugins", "--json", "--no-compile", pythonpath=site).stdout)}
    assert listed["wheeled"]["distribution"] == "bumptool-wheeled" and listed["wheeled"]["version"] == "0.1.0"


@pytest.mark.window
def test_view_loads_a_plugin_given_with_plugin(tmp_path, xvfb_env):
    state = tmp_path / "state.json"
    env = {k: v for k, v in xvfb_env.items() if not k.startswith("BUMPTOOL_PLUGIN")}
    env["PYTHONPATH"] = ""
    result = run_bumptool(
        ["view", "--plugin", str(TOON), "--technique", "toon", "--size", "320x200", "--exit-after", "2",
         "--dump-state", str(state)],
        env=env, timeout=180, cwd=tmp_path, flavour="view",
    )
    assert result.returncode == 0, result.stderr
    objects = json.loads(state.read_text())["objects"]
    assert objects and all(o["technique"] == "toon" and o["params"]["bands"] == 3 for o in objects)
