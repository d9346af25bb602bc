"""The names the bakers accept for their choice arguments, in a module that imports nothing.

The bakers check their arguments against these, and the CLI builds its options' choices (and so
its ``--help``) from them without loading numpy or the bakers themselves.
"""

from __future__ import annotations

#: Derivative filters: (a, b) = cross-smoothing weights (a, b, a); the derivative taps are (-1, 0, 1).
FILTERS: dict[str, tuple[float, float]] = {
    "central": (0.0, 1.0),
    "sobel": (1.0, 2.0),
    "scharr": (3.0, 10.0),
    "prewitt": (1.0, 1.0),
}
#: Derivative operators ``heightfield.integrate_slopes`` can invert: the ideal one, then bake normal's.
INTEGRATION_FILTERS = ("spectral", *FILTERS)
#: Normal-map green-channel conventions: +Y up (OpenGL, glTF, Blender) or down (DirectX, Unreal).
CONVENTIONS = ("opengl", "directx")
BITS = (8, 16)  # bits per channel of the PNGs the bakers write
#: ``imageio.read_height``'s ``channel`` choices: one channel of the image, or the Rec. 709 luminance.
HEIGHT_CHANNELS = ("luminance", "r", "g", "b", "a")
#: ``occlusion.relief_map``'s kinds.
RELIEF_KINDS = ("ao", "cavity", "curvature")
#: ``bake.bake_mesh``'s UV-unwrap and tangent policies.
UNWRAP_MODES = ("auto", "always", "never")
TANGENT_MODES = ("keep", "regenerate")
NORMAL_FORMATS = ("png", "exr")  # bake normal's batch outputs: <stem>_normal.png or .exr
