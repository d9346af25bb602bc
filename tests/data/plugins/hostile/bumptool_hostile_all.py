"""Tries to register the reserved technique name 'all'."""

from _basic_shaders import technique

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    register(technique("all"))
