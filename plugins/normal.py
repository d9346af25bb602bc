"""normal: tangent-space normal mapping with the TBN built in the vertex stage (built-in plugin)."""

from __future__ import annotations

from bumptool import hookimpl
from bumptool.render.technique import Param, Technique
from bumptool.resources import shaders_dir


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="normal",
            label="Normal mapping",
            description=(
                "Tangent-space normal mapping: the TBN matrix is built per vertex from the "
                "model-transformed normal, tangent and bitangent (handedness honoured); light and "
                "view vectors are moved into tangent space; the map is decoded from [0,1] to [-1,1]. "
                "A map derived from the height map shows the object's relief (depth over the world "
                "length per UV unit); a given map is used as it is; a set strength scales its slope."
            ),
            shader_dir=shaders_dir() / "techniques" / "normal",
            fragment="normal.frag",
            params=(
                Param(
                    "strength",
                    "float",
                    None,
                    min=0.0,
                    max=10.0,
                    step=0.05,
                    label="Strength (override)",
                    group="Relief",
                    help="Unset: follow the object's relief (a given map as it is). Set: scales the "
                    "map's slope (x, y) before renormalising; 1 = as baked.",
                ),
            ),
            needs=frozenset({"uvs", "tangents", "diffuse", "normal"}),
            min_gl=410,
            order=30,
        )
    )
