"""A plugin whose hook raises."""

from bumptool import hookimpl


@hookimpl
def register_techniques(register):
    raise RuntimeError("fixture hook exploded")
