"""Tries to register the reserved technique name 'all'."""

from bumptool import hookimpl
from _basic_shaders import technique


@hookimpl
def register_techniques(register):
    register(technique("all"))
