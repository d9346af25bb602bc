"""The declared plugin API: the top-level re-exports, py.typed, the typed hookspec, PLUGIN_API, and
the GLSL host contract (bumptool.render.contract) checked against the shader library and the renderer."""

from __future__ import annotations

import re
import subprocess
import sys
import typing
from collections.abc import Callable
from pathlib import Path

import pytest

import bumptool
from bumptool.render import contract
from bumptool.resources import shaders_dir

ROOT = Path(__file__).resolve().parents[1]


def test_every_public_name_resolves_and_nothing_heavy_is_imported_by_import_bumptool():
    for name in bumptool.__all__:
        assert getattr(bumptool, name) is not None, name
    from bumptool.render.technique import Param, Technique, TechniqueError

    assert (bumptool.Technique, bumptool.Param, bumptool.TechniqueError) == (Technique, Param, TechniqueError)
    assert bumptool.testing.render_technique.__module__ == "bumptool.testing"
    assert set(dir(bumptool)) >= set(bumptool.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nosuch'"):
        bumptool.nosuch  # noqa: B018
    probe = "import sys, bumptool; print(sorted(m for m in ('pluggy', 'numpy', 'moderngl', 'bumptool.render.technique') if m in sys.modules))"
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout.strip()
    assert loaded == "[]"


def test_hookimpl_from_the_top_level_is_the_one_plugins_use():
    from bumptool.render.hookspecs import hookimpl

    assert bumptool.hookimpl is hookimpl
    assert hookimpl.project_name == "bumptool"


def test_py_typed_ships_as_package_data():
    assert (Path(bumptool.__file__).parent / "py.typed").is_file()
    assert '"bumptool" = ["py.typed"]' in (ROOT / "pyproject.toml").read_text()


def test_hookspec_types_register_as_a_technique_callback():
    from bumptool.render import hookspecs
    from bumptool.render.technique import Technique

    hints = typing.get_type_hints(hookspecs.register_techniques, {"Technique": Technique, "Callable": Callable})
    assert hints["register"] == Callable[[Technique], None]


def test_plugin_api_is_an_integer_and_a_technique_may_declare_it():
    from bumptool.render.technique import TechniqueError

    assert isinstance(bumptool.PLUGIN_API, int) and bumptool.PLUGIN_API >= 1
    technique = bumptool.Technique(
        name="probe", label="Probe", description="", shader_dir=shaders_dir() / "techniques" / "basic",
        fragment="basic.frag", plugin_api=bumptool.PLUGIN_API,
    )
    technique.validate()
    assert technique.to_dict()["plugin_api"] == bumptool.PLUGIN_API
    technique.plugin_api = "1"
    with pytest.raises(TechniqueError, match="plugin_api must be an integer"):
        technique.validate()


# ------------------------------------------------------------------------- the host contract


def _library_declarations() -> dict[str, tuple[str, str, set[str]]]:
    """name -> (first qualifier, type, lib files) for every uniform/in/out the shader library declares."""
    declared = {}
    pattern = re.compile(r"^\s*(uniform|in|out)\s+(\w+)\s+(\w+)(\[MAX_LIGHTS\])?\s*;", re.M)
    for path in sorted((shaders_dir() / "lib").glob("*.glsl")):
        for qualifier, glsl_type, name, array in pattern.findall(path.read_text()):
            glsl_type += f"[{contract.MAX_LIGHTS}]" if array else ""
            declared.setdefault(name, (qualifier, glsl_type, set()))[2].add(f"lib/{path.name}")
    return declared


def test_contract_matches_what_the_shader_library_declares():
    library = _library_declarations()
    listed = {v.name: v for v in (*contract.ATTRIBUTES, *contract.VARYINGS, *contract.OUTPUTS, *contract.UNIFORMS)}
    listed.update({s.name: contract.HostVariable(s.name, "sampler2D", s.meaning, "", s.declared_in) for s in contract.SAMPLERS})
    for name, (_qualifier, glsl_type, where) in library.items():
        assert name in listed, f"{where} declares {name}, which the contract does not list"
        assert listed[name].glsl_type == glsl_type and listed[name].declared_in in where, name
    for variable in listed.values():
        if variable.declared_in:
            assert variable.name in library, f"the contract says {variable.declared_in} declares {variable.name}"
    assert {v.name for v in contract.ATTRIBUTES} >= {n for n in library if n.startswith("a_")} == {
        "a_position", "a_normal", "a_uv", "a_tangent"
    }


def test_renderer_uses_the_contract_and_sets_every_host_uniform():
    """The renderer's texture units are the contract's, and its source sets every contract uniform
    (by name, or through the light arrays and the lighting parameters)."""
    from bumptool.render import renderer

    assert renderer.TEXTURE_UNITS is contract.TEXTURE_UNITS
    assert contract.TEXTURE_UNITS == {"diffuse": 0, "height": 1, "normal": 2, "metallic_roughness": 3, "occlusion": 4, "emissive": 5}
    from bumptool.render.scene import LIGHTING_UNIFORMS

    lighting = set(LIGHTING_UNIFORMS.values())  # set from the scene's lighting parameters
    assert {"u_ambient", "u_diffuse", "u_specular", "u_shininess", "u_exposure", "u_tone_map"} <= lighting
    source = (ROOT / "bumptool" / "render" / "renderer.py").read_text()
    for variable in contract.UNIFORMS:
        name = variable.name
        assert f'"{name}"' in source or name.startswith("u_light_") or name in lighting, (
            f"the renderer never sets {name}")
    assert lighting <= {v.name for v in contract.UNIFORMS}


def test_parameters_may_not_shadow_any_host_uniform_or_sampler():
    from bumptool.render.technique import Param, TechniqueError

    for name in sorted(contract.host_uniform_names()):
        with pytest.raises(TechniqueError, match="shadows the host uniform"):
            Param(name[2:], "float", 0.0).validate()
    Param("relief", "float", 0.0).validate()  # an ordinary name is fine


def test_include_order_is_what_the_preprocessor_does(tmp_path):
    from bumptool.render import glsl

    own, technique_dir = tmp_path / "stage", tmp_path / "technique"
    own.mkdir(), technique_dir.mkdir()
    (own / "x.glsl").write_text("// X_STAGE\n")
    (technique_dir / "x.glsl").write_text("// X_TECHNIQUE\n")
    (technique_dir / "y.glsl").write_text("// Y_TECHNIQUE\n")
    stage = own / "main.frag"
    stage.write_text('#version 410 core\n#include "x.glsl"\n#include "y.glsl"\n#include "lib/common.glsl"\nvoid main() {}\n')
    text = glsl.preprocess_file(stage, contract.include_search_paths(technique_dir), contract.DEFINES).text
    assert "X_STAGE" in text and "X_TECHNIQUE" not in text  # 1 before 2
    assert "Y_TECHNIQUE" in text and "uniform mat4 u_model;" in text  # 2, then 3 (the library)
    assert f"#define MAX_LIGHTS {contract.MAX_LIGHTS}" in text
