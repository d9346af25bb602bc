"""Prints on stdout at import (print and the raw file descriptor) and in its hook; registers a valid technique."""

import os

from _basic_shaders import technique

from bumptool import hookimpl

print("hostile_print: hello from import")
os.write(1, b"hostile_print: hello through fd 1\n")


@hookimpl
def register_techniques(register):
    print("hostile_print: hello from the hook")
    register(technique("printer"))
