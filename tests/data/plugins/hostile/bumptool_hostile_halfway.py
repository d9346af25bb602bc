"""Registers one technique, then hangs in its hook: what it registered must not stay behind."""

import time

from _basic_shaders import technique

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    register(technique("halfway"))
    while True:
        time.sleep(0.05)
