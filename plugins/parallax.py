"""parallax: parallax occlusion mapping with a view-angle-dependent layer count (built-in plugin)."""

from __future__ import annotations

from bumptool import hookimpl
from bumptool.render.technique import Param, Technique
from bumptool.resources import shaders_dir


def describe(params, face_count):
    return {"POM layers": f"{params['min_layers']}-{params['max_layers']}"}


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="parallax",
            label="Parallax occlusion",
            description=(
                "Parallax occlusion mapping: the view ray is marched through the height field in "
                "min_layers (face-on) to max_layers (grazing) layers, the UV interpolated between "
                "the last two; diffuse and normal maps are sampled at the displaced UV. It marches "
                "the object's relief in world units (from the top plane when the midlevel is below "
                "1), so it matches displacement; it cannot show silhouettes or the relief's outline."
            ),
            shader_dir=shaders_dir() / "techniques" / "parallax",
            fragment="parallax.frag",
            params=(
                Param(
                    "height_scale",
                    "float",
                    None,
                    min=0.0,
                    max=0.5,
                    step=0.001,
                    label="Height scale (override)",
                    group="Relief",
                    help="Unset: the object's relief depth. Set: the relief depth in world units; "
                    "the same meaning as in displacement.",
                ),
                Param("min_layers", "int", 8, min=1, max=256, step=1, label="Min layers", group="Parallax"),
                Param("max_layers", "int", 32, min=1, max=256, step=1, label="Max layers", group="Parallax"),
                Param(
                    "strength",
                    "float",
                    None,
                    min=0.0,
                    max=10.0,
                    step=0.05,
                    label="Normal strength (override)",
                    group="Relief",
                    help="Unset: the normal map follows the object's relief. Set: scales its slope.",
                ),
            ),
            needs=frozenset({"uvs", "tangents", "diffuse", "height", "normal"}),
            min_gl=410,
            order=40,
            debug_views=("pom_layers",),
            describe=describe,
        )
    )
