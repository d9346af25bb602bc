"""Distribution abc-clash sorts before bumptool and registers the built-in name 'normal'."""

from bumptool import hookimpl
from _basic_shaders import technique


@hookimpl
def register_techniques(register):
    register(technique("normal", label="Impostor"))
