"""A plugin that registers a technique name another plugin already has."""

from bumptool import hookimpl
from bumptool.render.technique import Technique
from bumptool.resources import shaders_dir


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="basic",
            label="Another basic",
            description="Clashes with the built-in.",
            shader_dir=shaders_dir() / "techniques" / "basic",
            fragment="basic.frag",
        )
    )
