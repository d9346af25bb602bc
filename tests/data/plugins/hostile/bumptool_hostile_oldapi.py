"""A technique written for a plugin API version this bumptool does not have."""

from _basic_shaders import technique

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    register(technique("oldapi", plugin_api=0))
