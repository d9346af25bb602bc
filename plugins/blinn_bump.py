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
                "Blinn (1978): b_u, b_v are height differences between neighbouring texels; the "
                "mesh tangent and bitangent are perturbed along the normal (P' = P + B N) and the "
                "shading normal is their cross product, in world space. By default the height is "
                "the object's relief (depth x h) and b_u, b_v its rise per world length, so it "
                "shows the same slopes as displacement; a set scale uses the report's b = dh x scale."
            ),
            shader_dir=shaders_dir() / "techniques" / "blinn_bump",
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
                    None,
                    min=0.0,
                    max=1000.0,
                    step=1.0,
                    label="Scale (override)",
                    group="Relief",
                    help="Unset: follow the object's relief. Set: multiplies the height differences "
                    "b_u, b_v per texel (the report uses 100).",
                ),
            ),
            needs=frozenset({"uvs", "tangents", "diffuse", "height"}),
            min_gl=410,
            order=20,
        )
    )
