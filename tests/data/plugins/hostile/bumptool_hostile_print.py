"""Prints on stdout at import and in its hook; registers a valid technique."""

from bumptool import hookimpl
from _basic_shaders import technique

print("hostile_print: hello from import")


@hookimpl
def register_techniques(register):
    print("hostile_print: hello from the hook")
    register(technique("printer"))
