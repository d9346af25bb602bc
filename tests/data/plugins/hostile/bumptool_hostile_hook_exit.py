"""Imports fine, then calls sys.exit(3) inside its hook."""

import sys

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    sys.exit(3)
