"""docs/plugins.md cannot rot: every public name, field, host variable, library function, switch
and option it should cover is there, and every such name it mentions exists."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

import bumptool
from bumptool import testing
from bumptool.cli import app
from bumptool.render import contract
from bumptool.render.technique import NEEDS, PARAM_TYPES, DebugView, Param, Technique
from bumptool.resources import shaders_dir

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "plugins.md").read_text()
CODE = {m.group(1) for m in re.finditer(r"`([^`\n]+)`", DOC)}  # every `code span`
_FUNCTION = re.compile(r"^\s*((?:float|int|bool|void|vec[234]|mat[34])\s+(\w+)\s*\([^)]*\))\s*\{", re.M)


def library_functions() -> dict[str, str]:
    """name -> signature of every function the shader library defines."""
    found = {}
    for path in sorted((shaders_dir() / "lib").glob("*.glsl")):
        for signature, name in _FUNCTION.findall(path.read_text()):
            found[name] = " ".join(signature.split())
    return found


def test_every_public_name_is_documented():
    missing = [n for n in bumptool.__all__ if n != "__version__" and f"bumptool.{n}" not in CODE]
    assert not missing, missing
    for name in testing.__all__ + ["bumptool_context", "bumptool_plugin"]:
        assert any(name in code for code in CODE), name


@pytest.mark.parametrize("cls", [Technique, Param, DebugView])
def test_every_field_is_documented(cls):
    for field in dataclasses.fields(cls):
        assert any(re.search(rf"\b{field.name}\b", code) for code in CODE), f"{cls.__name__}.{field.name}"


def test_every_needs_value_and_param_type_is_explained():
    for value in sorted(NEEDS):
        assert f'`"{value}"`' in DOC, value
    for kind in PARAM_TYPES:
        assert f"| `{kind}` | `uniform" in DOC, kind


def test_the_host_contract_is_documented_whole():
    for variable in (*contract.ATTRIBUTES, *contract.VARYINGS, *contract.OUTPUTS, *contract.UNIFORMS):
        assert f"| `{variable.name}` | `{variable.glsl_type}` |" in DOC, variable.name
    for sampler in contract.SAMPLERS:
        assert f"| `{sampler.name}` | `{sampler.role}` | {sampler.unit} |" in DOC, sampler.name
    for text in (contract.VERSION_RULE, contract.INCLUDE_RULE, contract.TEXTURE_STATE, contract.STANDARD_VERTEX_RULE):
        assert text in DOC
    assert f"`MAX_LIGHTS` = {contract.MAX_LIGHTS}" in DOC
    assert f"`bumptool.PLUGIN_API` is {bumptool.PLUGIN_API}." in DOC


def test_every_uniform_the_doc_names_exists():
    host = contract.host_uniform_names()
    declared_in_examples = {f"u_{name}" for name in re.findall(r'Param\("(\w+)"', DOC)}
    for name in set(re.findall(r"\bu_\w+", DOC)) - {"u_"}:
        assert name in host or name in declared_in_examples, name


def test_every_library_function_is_documented_with_its_signature_and_nothing_else():
    functions = library_functions()
    for signature in functions.values():
        assert f"| `{signature}` |" in DOC, signature
    documented = re.findall(r"^\| `((?:float|int|bool|void|vec[234]|mat[34]) (\w+)\([^`]*\))` \|", DOC, re.M)
    assert documented
    for signature, name in documented:
        assert functions.get(name) == signature, signature


def test_every_switch_is_documented_and_exists():
    registry_source = (ROOT / "bumptool" / "render" / "registry.py").read_text()
    read = set(re.findall(r'"(BUMPTOOL_\w*PLUGIN\w*)"', registry_source))
    assert read >= {"BUMPTOOL_PLUGINS", "BUMPTOOL_BLOCK_PLUGINS", "BUMPTOOL_STRICT_PLUGINS", "BUMPTOOL_PLUGIN_PATH", "BUMPTOOL_PLUGIN_TIMEOUT"}
    assert read <= set(re.findall(r"BUMPTOOL_\w+", DOC)), read
    for name in set(re.findall(r"BUMPTOOL_\w*PLUGIN\w*", DOC)):
        assert f'"{name}"' in registry_source, name


@pytest.mark.parametrize(
    "command, options",
    [
        (["new-technique"], ["--dir", "--from", "--force"]),
        (["plugins"], ["--check", "--json", "--compile", "--plugin"]),
        (["render"], ["--plugin"]),
        (["bench"], ["--plugin"]),
        (["view"], ["--plugin", "--no-watch"]),
    ],
)
def test_every_documented_option_exists(command, options):
    result = CliRunner().invoke(app, [*command, "--help"], terminal_width=200)
    assert result.exit_code == 0, result.output
    for option in options:
        assert option in result.output, (command, option)
        assert option in DOC, option
