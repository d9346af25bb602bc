"""basic: Blinn-Phong shading with N point lights and a repeated diffuse texture (built-in plugin)."""

from __future__ import annotations

from bumptool import hookimpl
from bumptool.render.technique import Technique
from bumptool.resources import shaders_dir


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="basic",
            label="Basic (Blinn-Phong)",
            description=(
                "Blinn-Phong reflection (ambient, diffuse, specular, shininess) for several point "
                "lights with colour, intensity and attenuation; a diffuse texture with repetitions."
            ),
            shader_dir=shaders_dir() / "techniques" / "basic",
            fragment="basic.frag",
            needs=frozenset({"uvs", "diffuse"}),
            min_gl=410,
            order=10,
        )
    )
