"""A valid technique on the built-in basic shaders, for the fixtures that need one."""

from bumptool import Technique
from bumptool.resources import shaders_dir


def technique(name: str, **changes) -> Technique:
    fields = dict(
        name=name, label=name.title(), description="fixture",
        shader_dir=shaders_dir() / "techniques" / "basic", fragment="basic.frag",
    )
    fields.update(changes)
    return Technique(**fields)
