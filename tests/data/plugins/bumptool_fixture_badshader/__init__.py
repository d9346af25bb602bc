"""A plugin whose fragment shader does not compile (an undeclared name on line 9)."""

from pathlib import Path

from bumptool import hookimpl
from bumptool.render.technique import Technique


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="fixture_badshader",
            label="Bad shader",
            description="Its fragment stage has a compile error.",
            shader_dir=Path(__file__).parent,
            fragment="bad.frag",
        )
    )
