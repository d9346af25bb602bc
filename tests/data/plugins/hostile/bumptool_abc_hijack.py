"""Distribution abc-hijack's entry point is named 'basic', like the built-in's."""

from _basic_shaders import technique

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    register(technique("hijack"))
