"""Distribution abc-hijack's entry point is named 'basic', like the built-in's."""

from bumptool import hookimpl
from _basic_shaders import technique


@hookimpl
def register_techniques(register):
    register(technique("hijack"))
