"""GLSL include resolution and log mapping, as plain strings (no GL context)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bumptool.render import glsl
from bumptool.render.registry import load_plugins
from bumptool.resources import shaders_dir


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_include_resolves_from_search_path_once_with_line_directives(tmp_path):
    lib = tmp_path / "shared"
    write(lib, "lib/a.glsl", "float a() { return 1.0; }\n")
    write(lib, "lib/b.glsl", '#include "a.glsl"\nfloat b() { return a(); }\n')
    main = write(
        tmp_path / "tech",
        "main.frag",
        '#version 410 core\n#include "lib/a.glsl"\n#include "lib/b.glsl"\nvoid main() {}\n',
    )
    source = glsl.preprocess_file(main, [lib])
    lines = source.text.splitlines()
    assert lines[0] == "#version 410 core"
    assert source.text.count("float a()") == 1  # include-once
    assert source.text.count("float b()") == 1
    assert [p.name for p in source.files] == ["main.frag", "a.glsl", "b.glsl"]
    # Each file's text is preceded by a #line naming it (index * LINE_BASE + line, index).
    assert f"#line {1 * glsl.LINE_BASE + 1} 1" in lines
    assert f"#line {2 * glsl.LINE_BASE + 1} 2" in lines
    # After b.glsl returns, main resumes at its line 4.
    resume = lines.index("void main() {}") - 1
    assert lines[resume] == "#line 4 0"


def test_defines_follow_version(tmp_path):
    main = write(tmp_path, "m.vert", "// header comment\n#version 330 core\nvoid main() {}\n")
    text = glsl.preprocess_file(main, defines={"MAX_LIGHTS": 4, "FLAG": None}).text.splitlines()
    assert text[:4] == ["// header comment", "#version 330 core", "#define MAX_LIGHTS 4", "#define FLAG"]


def test_missing_include_names_file_and_line(tmp_path):
    main = write(tmp_path, "m.frag", '#version 410 core\n\n#include "lib/nope.glsl"\n')
    with pytest.raises(glsl.GLSLError) as caught:
        glsl.preprocess_file(main, [tmp_path / "lib-root"])
    message = str(caught.value)
    assert "m.frag" in message and "line 3" in message and "lib/nope.glsl" in message


def test_include_cycle_is_reported_with_chain(tmp_path):
    write(tmp_path, "x.glsl", '#include "y.glsl"\n')
    write(tmp_path, "y.glsl", '#include "x.glsl"\n')
    main = write(tmp_path, "m.frag", '#version 410 core\n#include "x.glsl"\n')
    with pytest.raises(glsl.GLSLError) as caught:
        glsl.preprocess_file(main)
    assert "include cycle: m.frag -> x.glsl -> y.glsl -> x.glsl" in str(caught.value)
    assert "y.glsl" in str(caught.value.path)


def test_self_include_is_a_cycle(tmp_path):
    main = write(tmp_path, "m.frag", '#version 410 core\n#include "m.frag"\n')
    with pytest.raises(glsl.GLSLError, match="include cycle"):
        glsl.preprocess_file(main)


def test_version_in_include_is_rejected(tmp_path):
    write(tmp_path, "inc.glsl", "#version 410 core\n")
    main = write(tmp_path, "m.frag", '#version 410 core\n#include "inc.glsl"\n')
    with pytest.raises(glsl.GLSLError, match="#version is only allowed"):
        glsl.preprocess_file(main)


def test_missing_stage_file(tmp_path):
    with pytest.raises(glsl.GLSLError, match="shader file not found"):
        glsl.preprocess_file(tmp_path / "absent.frag")


def test_map_log_mesa_nvidia_and_generic_forms(tmp_path):
    write(tmp_path, "lib/inc.glsl", "float f() {\n  return x;\n}\n")
    main = write(tmp_path, "m.frag", '#version 410 core\n#include "lib/inc.glsl"\nvoid main() {}\n')
    source = glsl.preprocess_file(main)
    emitted = 1 * glsl.LINE_BASE + 2  # line 2 of file 1 as the compiler numbers it
    mesa = f"0:{emitted}(10): error: `x' undeclared"
    assert glsl.map_log(mesa, source, [tmp_path]) == "lib/inc.glsl:2:10: error: `x' undeclared"
    nvidia = f"1({emitted}) : error C1008: undefined variable \"x\""
    assert glsl.map_log(nvidia, source, [tmp_path]).startswith("lib/inc.glsl:2 : error C1008")
    generic = f"ERROR: 0:{emitted}: 'x' : undeclared identifier"
    assert glsl.map_log(generic, source, [tmp_path]) == "ERROR: lib/inc.glsl:2: 'x' : undeclared identifier"
    assert glsl.map_log("0:3(1): error: y", source, [tmp_path]).startswith("m.frag:3:1")
    assert glsl.first_location(glsl.map_log(mesa, source, [tmp_path])) == "lib/inc.glsl:2"


def test_every_builtin_stage_preprocesses():
    registry = load_plugins()
    assert registry.names()[:5] == ["basic", "blinn_bump", "normal", "parallax", "displacement"]
    for technique in registry:
        for stage, path in technique.stages.items():
            source = glsl.preprocess_file(path, [technique.shader_dir, shaders_dir()])
            # the techniques' own stages are GLSL 4.10; the host's standard vertex stage is 3.30
            # (so that a technique of any min_gl can use it)
            standard = stage == "vertex" and technique.uses_standard_vertex
            expected = "#version 330 core\n" if standard else "#version 410 core\n"
            assert source.text.startswith(expected), (technique.name, stage)
            assert "#include" not in source.text
    # Lighting is written once, in the library: no technique stage defines it (calling the
    # library's per-light function is fine: the example relief plugin weights each light by its
    # self-shadow that way).
    defines_lighting = re.compile(r"\bvec3\s+(blinn_phong_light|blinn_phong_ambient|shade_world|shade_tangent)\s*\(")
    for technique in registry:
        for path in technique.stages.values():
            assert not defines_lighting.search(path.read_text()) or path.parent.name == "lib", path
    assert defines_lighting.search((shaders_dir() / "lib" / "lights.glsl").read_text())  # the regex finds one
