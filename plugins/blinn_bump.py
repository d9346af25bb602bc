"""blinn_bump: Blinn's 1978 bump mapping in world space from a height map (built-in plugin)."""

from __future__ import annotations

from bumptool import hookimpl
from bumptool.render.technique import Param, Technique
from bumptool.resources import shaders_dir


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="blinn_bump",
            label="Blinn bump",
            description=(
                "Blinn (1978): b_u, b_v are height differences between neighbouring texels times "
                "a scale; the mesh tangent and bitangent are perturbed along the normal "
                "(P' = P + B N) and the shading normal is their cross product, in world space."
            ),
            shader_dir=shaders_dir() / "techniques" / "blinn_bump",
            vertex="blinn_bump.vert",
            fragment="blinn_bump.frag",
            params=(
                Param(
                    "offset",
                    "float",
                    0.0,
                    min=0.0,
                    max=0.05,
                    step=0.0001,
                    label="Sample offset (UV, 0 = one texel)",
                    group="Blinn bump",
                    help="Distance to the neighbouring height samples; 0 uses 1 / texture size.",
                ),
                Param(
                    "scale",
                    "float",
                    100.0,
                    min=0.0,
                    max=1000.0,
                    step=1.0,
                    label="Scale",
                    group="Blinn bump",
                    help="Multiplies the height differences b_u, b_v (the report uses 100).",
                ),
            ),
            needs=frozenset({"uvs", "tangents", "diffuse", "height"}),
            min_gl=410,
            order=20,
        )
    )
