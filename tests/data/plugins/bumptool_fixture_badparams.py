"""A plugin registering one technique with an invalid parameter and one valid technique."""

from bumptool import hookimpl
from bumptool.render.technique import Param, Technique
from bumptool.resources import shaders_dir

BASIC = shaders_dir() / "techniques" / "basic"


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="fixture_badparams",
            label="Bad params",
            description="Declares a parameter of an unknown type.",
            shader_dir=BASIC,
            fragment="basic.frag",
            params=(Param("depth", "vector", (0.0, 0.0)),),
        )
    )
    register(
        Technique(
            name="fixture_valid",
            label="Valid",
            description="Reuses the basic stages.",
            shader_dir=BASIC,
            fragment="basic.frag",
            params=(Param("unused", "float", 1.0, min=0.0, max=2.0),),
        )
    )
