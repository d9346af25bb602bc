"""What the viewer says about things that have no words of their own: debug-view colours and the Blinn-Phong constants.

The library's debug views and the lighting constants belong to the host
(``bumptool.render.technique.DEBUG_VIEWS``, ``bumptool.render.scene.LIGHTING_PARAMS``), not to a
technique, so their explanations live here; a technique's own words (its ``description``, each
parameter's ``help``, each ``DebugView``'s ``meaning``) come from its declaration.
"""

from __future__ import annotations

# view -> (legend text, True when the view is a blue-to-red heat map)
DEBUG_LEGENDS: dict[str, tuple[str, bool]] = {
    "none": ("lit: Blinn-Phong with the technique's normal", False),
    "tangent": ("tangent (+u) as colour: x red, y green, z blue; 0.5 grey = 0", False),
    "bitangent": ("bitangent (+v) as colour: x red, y green, z blue; 0.5 grey = 0", False),
    "normal": ("geometric normal as colour: x red, y green, z blue", False),
    "shading_normal": ("the normal lighting uses (after the technique) as colour", False),
    "handedness": ("green: right-handed tangent frame (w = +1), red: mirrored UVs (w = -1)", False),
    "uv_checker": ("8 x 8 checker over one UV tile, tinted red by u and green by v: jumps are seams", False),
    "uv_seams": ("the UV checker with UV seams drawn as red lines", False),
    "pom_layers": ("parallax layers per pixel: blue fewest ... red most; grey: not computed", True),
    "tess_level": ("tessellation level: blue lowest ... red highest; grey: not tessellated", True),
}

HEAT_STOPS = ((0.0, (0.0, 0.0, 1.0)), (0.25, (0.0, 1.0, 1.0)), (0.5, (0.0, 1.0, 0.0)), (0.75, (1.0, 1.0, 0.0)), (1.0, (1.0, 0.0, 0.0)))

LIGHTING_HELP = {
    "ambient": "light every surface gets from everywhere (k_a): lifts the shadowed side",
    "ambient_colour": "the colour of the ambient light",
    "diffuse": "Lambert term weight (k_d): brightness from the angle between the normal and the light",
    "specular": "highlight weight (k_s) of the Blinn-Phong half-vector term",
    "specular_colour": "the colour of the highlights",
    "shininess": "highlight exponent: higher is a smaller, sharper highlight (a glossier surface)",
    "exposure": "multiplies the linear lit colour before the tone map: brighter or darker, like a camera",
    "tone_map": "roll bright values off smoothly towards white (identity up to 0.6) instead of clipping at 1",
}


def legend(view: str, technique=None) -> tuple[str, bool]:
    """(text, heat map?) for a debug view: a technique's own view (a ``DebugView`` of
    ``technique``) is explained by its ``meaning``; a view without a legend gets its own name."""
    own = technique.debug_view(view) if technique is not None else None
    if own is not None:
        return own.meaning or own.display_label, own.heat
    return DEBUG_LEGENDS.get(view, (view.replace("_", " "), False))
