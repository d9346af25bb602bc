"""A parameter whose uniform the shader never declares (a typo'd name: it would do nothing)."""

from bumptool import Param, hookimpl
from _basic_shaders import technique


@hookimpl
def register_techniques(register):
    register(technique("typo", params=(Param("glosiness", "float", 0.5, min=0.0, max=1.0),)))
