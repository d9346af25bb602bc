"""Distribution abc-clash sorts before bumptool and registers the built-in name 'normal'."""

from _basic_shaders import technique

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    register(technique("normal", label="Impostor"))
