"""The plugin system: real entry points (fixture dist-infos on PYTHONPATH), per-plugin isolation,
validation, env switches, and shader failures that leave the other techniques working."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bumptool.render.technique import Param, Technique, TechniqueError
from bumptool.resources import shaders_dir

FIXTURES = Path(__file__).parent / "data" / "plugins"
BUILTINS = ["basic", "blinn_bump", "normal", "parallax", "displacement"]

LIST_PLUGINS = """
import json
from bumptool.render.registry import load_plugins
print(json.dumps(load_plugins().to_list()))
"""


def run_python(code: str, *, fixtures: bool = True, **env_changes: str) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    for name in ("BUMPTOOL_PLUGINS", "BUMPTOOL_BLOCK_PLUGINS", "BUMPTOOL_STRICT_PLUGINS"):
        env.pop(name, None)
    if fixtures:
        env["PYTHONPATH"] = str(FIXTURES) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(env_changes)
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)


def plugin_list(**env_changes: str) -> dict[str, dict]:
    result = run_python(LIST_PLUGINS, **env_changes)
    assert result.returncode == 0, result.stderr
    return {p["name"]: p for p in json.loads(result.stdout)}


@pytest.fixture(scope="module")
def with_fixtures() -> dict[str, dict]:
    return plugin_list()


def test_builtins_load_as_ordinary_entry_points():
    plugins = plugin_list(PYTHONPATH="")
    for name in BUILTINS:
        record = plugins[name]
        assert record["status"] == "ok", record
        assert record["techniques"] == [name]
        assert record["distribution"] == "bumptool"
        assert record["module"] == f"bumptool.plugins.{name}"
        assert record["hooks"] == ["register_techniques"]


def test_good_third_party_plugin(with_fixtures):
    toon = with_fixtures["toon"]
    assert (toon["status"], toon["techniques"], toon["distribution"], toon["version"]) == (
        "ok", ["toon"], "bumptool-toon", "2.1"
    )


def test_broken_import_is_recorded_with_file_and_line(with_fixtures):
    record = with_fixtures["fixture_broken"]
    assert record["status"] == "failed" and record["techniques"] == []
    (error,) = record["errors"]
    assert error["phase"] == "import"
    assert "bumptool_no_such_module" in error["message"]
    assert error["location"].endswith("bumptool_fixture_broken.py:3")
    assert record["distribution"] == "bumptool-fixtures" and record["version"] == "1.0"


def test_raising_hook_is_recorded_and_others_still_load(with_fixtures):
    record = with_fixtures["fixture_raises"]
    assert record["status"] == "failed"
    (error,) = record["errors"]
    assert error["phase"] == "register" and "fixture hook exploded" in error["message"]
    assert error["location"].endswith("bumptool_fixture_raises.py:8")
    # Every built-in and the good plugin are unaffected by the three broken ones.
    assert all(with_fixtures[name]["status"] == "ok" for name in BUILTINS + ["toon"])


def test_invalid_registration_is_rejected_but_the_valid_one_kept(with_fixtures):
    record = with_fixtures["fixture_badparams"]
    assert record["status"] == "failed"
    assert record["techniques"] == ["fixture_valid"]
    (error,) = record["errors"]
    assert error["phase"] == "validate"
    assert "type 'vector'" in error["message"] and error["technique"] == "fixture_badparams"
    assert error["location"].endswith("bumptool_fixture_badparams.py:12")  # the register() call


def test_duplicate_technique_name_is_rejected(with_fixtures):
    record = with_fixtures["fixture_duplicate"]
    assert record["status"] == "failed" and record["techniques"] == []
    assert "already registered by plugin 'basic' (bumptool" in record["errors"][0]["message"]
    assert with_fixtures["basic"]["status"] == "ok"


def test_allowlist_and_blocklist():
    allowed = plugin_list(BUMPTOOL_PLUGINS="basic, toon")
    assert {n for n, p in allowed.items() if p["status"] != "disabled"} == {"basic", "toon"}
    assert allowed["normal"]["status"] == "disabled" and allowed["normal"]["techniques"] == []
    by_distribution = plugin_list(BUMPTOOL_PLUGINS="bumptool-toon")
    assert {n for n, p in by_distribution.items() if p["status"] != "disabled"} == {"toon"}
    none = plugin_list(BUMPTOOL_PLUGINS="")
    assert all(p["status"] == "disabled" for p in none.values())
    blocked = plugin_list(BUMPTOOL_BLOCK_PLUGINS="parallax,bumptool-fixtures")
    assert blocked["parallax"]["status"] == "disabled"
    assert blocked["fixture_broken"]["status"] == "disabled"
    assert blocked["displacement"]["status"] == "ok" and blocked["toon"]["status"] == "ok"


def test_strict_mode_reraises_the_plugin_error():
    result = run_python(LIST_PLUGINS, BUMPTOOL_STRICT_PLUGINS="1", BUMPTOOL_PLUGINS="basic,fixture_broken")
    assert result.returncode != 0
    assert "ModuleNotFoundError" in result.stderr and "bumptool_no_such_module" in result.stderr
    invalid = run_python(LIST_PLUGINS, BUMPTOOL_STRICT_PLUGINS="1", BUMPTOOL_PLUGINS="fixture_badparams")
    assert invalid.returncode != 0 and "TechniqueError" in invalid.stderr and "type 'vector'" in invalid.stderr
    quiet = run_python(LIST_PLUGINS, BUMPTOOL_STRICT_PLUGINS="0")
    assert quiet.returncode == 0


BAD_SHADER_RENDER = """
import json
from bumptool.preprocess.primitives import uv_sphere
from bumptool.render import headless
from bumptool.render.registry import load_plugins
from bumptool.render.renderer import Renderer
from bumptool.render.scene import Scene, SceneObject, default_lights
registry = load_plugins()
ctx = headless.create_context()
renderer = Renderer(ctx, registry)
status = renderer.check_techniques()
sphere = uv_sphere(rings=8, segments=16)
scene = Scene(objects=[SceneObject("good", sphere, technique="toon"),
                       SceneObject("bad", sphere, technique="fixture_badshader")],
              lights=default_lights())
image, stats = renderer.render_image(scene, (64, 48))
print(json.dumps({
    "status": {k: list(v) for k, v in status.items()},
    "objects": [{"name": o.name, "error": o.error, "primitives": o.primitives} for o in stats.objects],
    "lit_pixels": int((image.max(axis=2) > 40).sum()),
    "plugins": {p["name"]: p for p in registry.to_list()},
    "gl_error": ctx.error,
}))
"""


def test_bad_shader_fails_its_technique_only_with_file_and_line():
    result = run_python(BAD_SHADER_RENDER)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    ok, reason = data["status"]["fixture_badshader"]
    assert not ok
    assert f"{FIXTURES}/bumptool_fixture_badshader/bad.frag:9" in reason and "undeclared_albedo" in reason
    for name in BUILTINS + ["toon", "fixture_valid"]:
        assert data["status"][name] == [True, ""], name
    record = data["plugins"]["fixture_badshader"]
    assert record["status"] == "failed" and record["errors"][0]["phase"] == "compile"
    assert "bad.frag:9" in record["technique_errors"]["fixture_badshader"]
    good, bad = data["objects"]
    assert good["error"] is None and good["primitives"] == 2 * 16 * 7
    assert "failed to compile" in bad["error"] and bad["primitives"] == 0
    assert data["lit_pixels"] > 200  # the good object was drawn
    assert data["gl_error"] == "GL_NO_ERROR"


# ------------------------------------------------------------------------- declarations


def basic_technique(**changes) -> Technique:
    fields = dict(
        name="probe",
        label="Probe",
        description="",
        shader_dir=shaders_dir() / "techniques" / "basic",
        fragment="basic.frag",
    )
    fields.update(changes)
    return Technique(**fields)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"name": "Bad Name"}, "must match"),
        ({"label": ""}, "label"),
        ({"fragment": "missing.frag"}, "fragment shader file not found"),
        ({"primitive": "quads"}, "is not triangles or patches"),
        ({"primitive": "patches"}, "needs tessellation stages"),
        ({"tess_control": "basic.vert"}, "needs both"),
        ({"needs": frozenset({"uvs", "colour"})}, "unknown needs"),
        ({"debug_views": ("heat",)}, "unknown debug view"),
        ({"params": (Param("a", "float", 1.0), Param("a", "float", 2.0))}, "duplicate parameter"),
        ({"params": (Param("model", "float", 1.0),)}, "shadows the host uniform u_model"),
        ({"params": (Param("c", "choice", "x"),)}, "needs string choices"),
        ({"params": (Param("f", "float", 5.0, min=0.0, max=1.0),)}, "above the maximum"),
        ({"params": (Param("f", "float", 0.5, min=2.0, max=1.0),)}, "min 2.0 > max 1.0"),
        ({"params": ("not a param",)}, "must be Param objects"),
    ],
)
def test_technique_validation(changes, message):
    with pytest.raises(TechniqueError, match=message):
        basic_technique(**changes).validate()


def test_builtin_declarations_validate_and_serialise():
    from bumptool.render.registry import load_plugins

    registry = load_plugins()
    for technique in registry:
        technique.validate()
        data = technique.to_dict()
        assert data["name"] == technique.name and data["plugin"] == technique.name
        assert set(data["stages"]) >= {"vertex", "fragment"}
    displacement = registry.get("displacement")
    assert displacement.primitive == "patches" and displacement.min_gl >= 400
    assert set(displacement.stages) == {"vertex", "tess_control", "tess_evaluation", "fragment"}
    # four built-ins ship only a fragment stage (the host's standard vertex stage); displacement
    # has its own (it adds the welded varyings for its tessellation stages)
    for name in ("basic", "blinn_bump", "normal", "parallax"):
        technique = registry.get(name)
        assert technique.uses_standard_vertex and technique.to_dict()["standard_vertex"] is True
        assert technique.stages["vertex"] == shaders_dir() / "lib" / "standard.vert"
        assert sorted(p.suffix for p in technique.shader_dir.iterdir()) == [".frag"]
    assert not displacement.uses_standard_vertex and displacement.stages["vertex"].name == "displacement.vert"
    assert "tess_level" in displacement.all_debug_views
    assert "pom_layers" in registry.get("parallax").all_debug_views
    # an override: unset (None) follows the object's relief; the report's 100 is the "report" preset
    assert registry.get("blinn_bump").param("scale").default is None


def test_param_coercion():
    f = Param("f", "float", 1.0, min=0.0, max=2.0)
    assert f.coerce("1.5") == 1.5 and f.coerce(2) == 2.0
    with pytest.raises(TechniqueError, match="below the minimum"):
        f.coerce("-1")
    with pytest.raises(TechniqueError, match="is not a number"):
        f.coerce("abc")
    with pytest.raises(TechniqueError, match="is not a number"):
        f.coerce(True)
    i = Param("i", "int", 3, min=1, max=8)
    assert i.coerce("4") == 4 and i.coerce(5.0) == 5
    with pytest.raises(TechniqueError, match="is not an integer"):
        i.coerce("2.5")
    b = Param("b", "bool", False)
    assert b.coerce("yes") is True and b.coerce("0") is False and b.uniform_value(True) == 1
    c = Param("c", "colour", (1.0, 1.0, 1.0))
    assert c.coerce("0.5,0.25,1") == (0.5, 0.25, 1.0)
    with pytest.raises(TechniqueError, match="three numbers"):
        c.coerce("2,0,0")
    ch = Param("m", "choice", "soft", choices=("soft", "hard"))
    assert ch.coerce("hard") == "hard" and ch.uniform_value("hard") == 1 and ch.coerce(0) == "soft"
    with pytest.raises(TechniqueError, match="one of soft, hard"):
        ch.coerce("medium")


def test_resolve_params_rejects_unknown_names():
    technique = basic_technique(params=(Param("depth", "float", 0.1, min=0.0, max=1.0),))
    assert technique.resolve_params({"depth": "0.3"}) == {"depth": 0.3}
    with pytest.raises(TechniqueError, match=r"no parameter 'width' \(known: depth\)"):
        technique.resolve_params({"width": 1})
