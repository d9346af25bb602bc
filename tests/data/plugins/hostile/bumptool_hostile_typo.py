"""Two techniques that compile but are wrong in ways only `plugins --check` sees: a parameter
whose uniform the shader never declares (a typo'd name does nothing), and a fragment stage that
does not end with surface_output()."""

from pathlib import Path

from _basic_shaders import technique

from bumptool import Param, hookimpl


@hookimpl
def register_techniques(register):
    register(technique("typo", params=(Param("glosiness", "float", 0.5, min=0.0, max=1.0),)))
    register(technique("plain", shader_dir=Path(__file__).parent / "shaders", vertex="../../bumptool_fixture_toon/shaders/toon.vert", fragment="plain.frag"))
