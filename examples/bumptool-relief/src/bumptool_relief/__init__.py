"""relief: relief mapping with soft self-shadowing, a bumptool technique plugin.

Started from ``bumptool new-technique relief --from parallax``; built only on bumptool's public
API (``bumptool.Technique``, ``bumptool.Param``, ``bumptool.hookimpl``) and its GLSL host
contract (``bumptool.contract``, docs/plugins.md). The shading is in ``shaders/relief.frag``; the
vertex stage is the host's standard one.
"""

from pathlib import Path

from bumptool import Param, Technique, hookimpl

PLUGIN_API = 1  # the bumptool.PLUGIN_API this plugin was written for
SHADERS = Path(__file__).parent / "shaders"


def describe(params, face_count):
    """Facts for the viewer's overlay: the search's step counts and the shadow's."""
    facts = {
        "Relief steps": f"{params['linear_steps_min']}-{params['linear_steps_max']} linear"
        f" + {params['binary_steps']} binary",
    }
    if params["self_shadow"]:
        facts["Shadow"] = f"{params['shadow_steps']} steps, light radius {params['light_size']:g} deg"
    return facts


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="relief",
            label="Relief mapping",
            description=(
                "Relief mapping (Policarpo, Oliveira & Comba 2005): the view ray is stepped down "
                "through the object's relief in linear_steps_min (face-on) to linear_steps_max "
                "(grazing) equal steps until it is below the height field, then binary_steps "
                "bisections find the hit; diffuse and normal maps are sampled there. Toward each "
                "light a second march measures by how much the relief rises above the light's "
                "direction and darkens by the share of a light of angular radius light_size that it "
                "hides (soft self-shadowing, after Tatarchuk 2006). It follows the object's relief "
                "depth and midlevel (overridable), so it matches displacement; like parallax it "
                "cannot show silhouettes."
            ),
            shader_dir=SHADERS,
            # no vertex=: the host's standard vertex stage (lib/standard.vert)
            fragment="relief.frag",
            params=(
                Param("height_scale", "float", None, min=0.0, max=0.5, step=0.001,
                      label="Relief depth (override)", group="Relief",
                      help="Unset: the object's relief depth. Set: the relief depth in world units, "
                      "as in displacement."),
                Param("midlevel", "float", None, min=0.0, max=1.0, step=0.01,
                      label="Midlevel (override)", group="Relief",
                      help="Unset: the object's midlevel. Set: 1 carves the relief in, 0 raises it out."),
                Param("strength", "float", None, min=0.0, max=10.0, step=0.05,
                      label="Normal strength (override)", group="Relief",
                      help="Unset: the normal map follows the relief. Set: scales its slope."),
                Param("linear_steps_min", "int", 8, min=1, max=256, step=1,
                      label="Linear steps (face-on)", group="Search"),
                Param("linear_steps_max", "int", 32, min=1, max=256, step=1,
                      label="Linear steps (grazing)", group="Search"),
                Param("binary_steps", "int", 6, min=0, max=32, step=1,
                      label="Binary steps", group="Search",
                      help="Bisections after the linear search; each halves the depth error."),
                Param("self_shadow", "bool", True, label="Self-shadowing", group="Shadows"),
                Param("shadow_steps", "int", 16, min=1, max=128, step=1,
                      label="Shadow steps", group="Shadows"),
                Param("light_size", "float", 3.0, min=0.0, max=30.0, step=0.1,
                      label="Light radius (degrees)", group="Shadows",
                      help="The lights' angular radius seen from the surface: the penumbra's "
                      "width. 0: hard shadows."),
            ),
            needs=frozenset({"uvs", "tangents", "diffuse", "height", "normal"}),
            min_gl=410,
            debug_views=("pom_layers",),
            describe=describe,
            plugin_api=PLUGIN_API,
        )
    )
