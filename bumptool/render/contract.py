"""The GLSL host contract, as data: what a technique's shaders can rely on the host to provide.

This module is the one home of the contract. The renderer takes its texture units, sampler
fallbacks and include search order from here, :class:`~bumptool.render.technique.Param` refuses
parameter names that shadow a host uniform listed here, and ``docs/plugins.md`` is checked
against it (``tests/test_plugin_docs.py``). Pure data: no GL.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bumptool.render.scene import MAX_LIGHTS


@dataclass(frozen=True)
class HostVariable:
    """One name the host provides (or expects) in a technique's GLSL."""

    name: str
    glsl_type: str
    meaning: str
    unit: str = ""  # units or range of the value
    declared_in: str = ""  # the shader-library file that declares it ("" = the technique must)


ATTRIBUTES = (
    HostVariable("a_position", "vec3", "object-space position", "scene units", "lib/vertex.glsl"),
    HostVariable("a_normal", "vec3", "object-space unit normal", "unit vector", "lib/vertex.glsl"),
    HostVariable("a_uv", "vec2", "texture coordinate, OpenGL style (v runs up the image)", "texture space [0, 1]", "lib/vertex.glsl"),
    HostVariable("a_tangent", "vec4", "MikkTSpace tangent along +u; w = handedness, bitangent = w * cross(n, t)", "unit xyz, w = +1 or -1", "lib/vertex.glsl"),
    HostVariable("a_weld_uv", "vec2", "the UV of the first corner welded to this position (needs 'welded')", "texture space", ""),
    HostVariable("a_weld_normal", "vec3", "the normal shared by every corner at this position (needs 'welded')", "unit vector", ""),
    HostVariable("a_edge_uv", "vec4", "the owner face's UVs of the edge opposite this corner (needs 'welded')", "texture space", ""),
)

VARYINGS = (
    HostVariable("v_world_pos", "vec3", "world-space position (written by surface_vertex())", "scene units", "lib/vertex.glsl"),
    HostVariable("v_normal", "vec3", "world-space normal", "unit vector", "lib/vertex.glsl"),
    HostVariable("v_tangent", "vec4", "world-space tangent, w = handedness", "unit xyz", "lib/vertex.glsl"),
    HostVariable("v_uv", "vec2", "UV multiplied by u_repetitions", "texture space (repeats)", "lib/vertex.glsl"),
    HostVariable("v_view_ts", "vec3", "surface-to-eye vector in tangent space (lib/tangent_vertex.glsl users)", "scene units, not normalised", "lib/tangent_vertex.glsl"),
    HostVariable("v_light_ts", f"vec3[{MAX_LIGHTS}]", "surface-to-light vectors in tangent space", "scene units, not normalised", "lib/tangent_vertex.glsl"),
)

OUTPUTS = (
    HostVariable("f_color", "vec4", "the fragment colour; every fragment stage ends with f_color = surface_output(...)", "sRGB-encoded RGB [0, 1] (surface_output encodes the linear lighting), alpha 1", "lib/fragment.glsl"),
)

UNIFORMS = (
    HostVariable("u_model", "mat4", "object to world", "", "lib/common.glsl"),
    HostVariable("u_view", "mat4", "world to camera", "", "lib/common.glsl"),
    HostVariable("u_projection", "mat4", "camera to clip (perspective)", "", "lib/common.glsl"),
    HostVariable("u_normal_matrix", "mat3", "inverse transpose of mat3(u_model)", "", "lib/common.glsl"),
    HostVariable("u_camera_pos", "vec3", "eye position", "world space, scene units", "lib/common.glsl"),
    HostVariable("u_repetitions", "vec2", "texture repetitions in u and v", "count", "lib/common.glsl"),
    HostVariable("u_light_count", "int", "lights in use", f"0..{MAX_LIGHTS}", "lib/lights.glsl"),
    HostVariable("u_light_position", f"vec3[{MAX_LIGHTS}]", "point light positions", "world space, scene units", "lib/lights.glsl"),
    HostVariable("u_light_color", f"vec3[{MAX_LIGHTS}]", "light colours", "linear RGB [0, 1]", "lib/lights.glsl"),
    HostVariable("u_light_intensity", f"float[{MAX_LIGHTS}]", "light intensities", "multiplier >= 0", "lib/lights.glsl"),
    HostVariable("u_light_attenuation", f"vec3[{MAX_LIGHTS}]", "constant, linear, quadratic attenuation", "1, 1/unit, 1/unit^2", "lib/lights.glsl"),
    HostVariable("u_ambient", "float", "Blinn-Phong ambient weight", "[0, 1]", "lib/lights.glsl"),
    HostVariable("u_ambient_color", "vec3", "ambient colour", "linear RGB [0, 1]", "lib/lights.glsl"),
    HostVariable("u_diffuse", "float", "Blinn-Phong diffuse weight", "[0, 1]", "lib/lights.glsl"),
    HostVariable("u_specular", "float", "Blinn-Phong specular weight", "[0, 1]", "lib/lights.glsl"),
    HostVariable("u_specular_color", "vec3", "specular colour", "linear RGB [0, 1]", "lib/lights.glsl"),
    HostVariable("u_shininess", "float", "Blinn-Phong exponent", ">= 1", "lib/lights.glsl"),
    HostVariable("u_debug_view", "int", "the selected debug view (see Technique.all_debug_views)", "index", "lib/debug.glsl"),
    HostVariable("u_backface_marker", "vec4", "alpha > 0: back faces are drawn in this colour", "RGBA [0, 1]", "lib/debug.glsl"),
    HostVariable("u_face_count", "int", "triangles of the mesh being drawn", "count", ""),
    HostVariable("u_viewport_size", "vec2", "the viewport being drawn", "pixels", ""),
    HostVariable("u_back_faces_hidden", "int", "1 when the object's back faces cannot be seen (a closed mesh wound outwards seen from outside, no back-face marker) and GL culls them", "0 or 1", ""),
    HostVariable("u_relief_depth", "float", "the object's relief depth D: the surface is P + (h - m) D N", "world units >= 0", "lib/relief.glsl"),
    HostVariable("u_relief_midlevel", "float", "the object's relief midlevel m (1: carved in, 0: raised out)", "[0, 1]", "lib/relief.glsl"),
    HostVariable("u_normal_map_slope", "vec4", "xy: k when the bound normal map was derived from the height map and stores k dh/d(uv) (0 for a given map); zw: the scale a strength override of 1 shows", "per UV unit", "lib/relief.glsl"),
    HostVariable("u_exposure", "float", "the scene's exposure, applied by surface_output before the tone map", "multiplier > 0", "lib/output.glsl"),
    HostVariable("u_tone_map", "int", "1: surface_output tone-maps (identity to 0.6, then a smooth shoulder); 0: clip at 1", "0 or 1", "lib/output.glsl"),
    HostVariable("u_shading", "int", "the object's lighting model in shade_world / shade_tangent: 0 Blinn-Phong, 1 glTF metallic-roughness PBR", "0 or 1", "lib/lights.glsl"),
    HostVariable("u_base_color_factor", "vec4", "multiplies the diffuse map in sample_diffuse* (glTF baseColorFactor, MTL Kd)", "linear RGBA [0, 1]", "lib/material.glsl"),
    HostVariable("u_metallic_factor", "float", "PBR metalness, times the metallic-roughness map's blue", "[0, 1]", "lib/pbr.glsl"),
    HostVariable("u_roughness_factor", "float", "PBR perceptual roughness, times the map's green (alpha = roughness^2)", "[0, 1]", "lib/pbr.glsl"),
    HostVariable("u_occlusion_strength", "float", "how much the occlusion map darkens the ambient term", "[0, 1]", "lib/pbr.glsl"),
    HostVariable("u_emissive_factor", "vec3", "PBR emission, times the emissive map, added before exposure and tone map", "linear RGB >= 0", "lib/pbr.glsl"),
)

# Reserved for the host: not set today, but a parameter may not take these names either.
RESERVED_UNIFORMS = ("u_view_projection", "u_time", "u_model_scale")


@dataclass(frozen=True)
class Sampler:
    """A texture the host binds: its unit, what it holds and what is bound when the object has none."""

    name: str
    role: str  # the scene's texture role (textures = { diffuse = ... })
    unit: int
    meaning: str
    fallback: str
    declared_in: str


SAMPLERS = (
    Sampler("u_diffuse_map", "diffuse", 0, "base colour, sRGB-encoded RGB", "1x1 white (255, 255, 255)", "lib/material.glsl"),
    Sampler("u_height_map", "height", 1, "height in [0, 1] (one float channel, 1 = highest)", "1x1 zero (flat)", "lib/height.glsl"),
    Sampler("u_normal_map", "normal", 2, "tangent-space normal map, OpenGL convention (green = +Y up), RGB = n * 0.5 + 0.5 (DirectX maps flipped, two-channel maps given z when loaded)", "1x1 (128, 128, 255): the unperturbed normal", "lib/material.glsl"),
    Sampler("u_metallic_roughness_map", "metallic_roughness", 3, "linear: G = roughness, B = metallic (PBR)", "1x1 white: the factors alone", "lib/pbr.glsl"),
    Sampler("u_occlusion_map", "occlusion", 4, "linear: R = ambient occlusion (PBR)", "1x1 white: no occlusion", "lib/pbr.glsl"),
    Sampler("u_emissive_map", "emissive", 5, "emitted colour, sRGB-encoded RGB (PBR)", "1x1 white: the emissive factor alone", "lib/pbr.glsl"),
)
TEXTURE_UNITS = {sampler.role: sampler.unit for sampler in SAMPLERS}
TEXTURE_STATE = (
    "Textures repeat, have mipmaps and anisotropic filtering where available, and are flipped so "
    "that UV (0, 0) samples the image's bottom-left corner. Diffuse maps are sRGB textures "
    "(sampled as linear values), so are emissive maps; height, normal, metallic-roughness and "
    "occlusion maps are linear data. Lighting is linear; "
    "surface_output applies u_exposure, the tone map and the sRGB encoding (lib/output.glsl)."
)

DEFINES = {"MAX_LIGHTS": MAX_LIGHTS}  # #define'd right after #version in every stage

VERSION_RULE = (
    "Each stage file starts with its own #version line (e.g. '#version 410 core', at least the "
    "technique's min_gl); included files must not have one. The host inserts the DEFINES right "
    "after it."
)
# The host's standard vertex stage, relative to bumptool.resources.shaders_dir().
STANDARD_VERTEX = "lib/standard.vert"
STANDARD_VERTEX_RULE = (
    "A technique that names no vertex stage (vertex=None, the default) gets the host's standard "
    "one, lib/standard.vert (GLSL 3.30 core, so any min_gl can use it): it calls tangent_vertex(), "
    "so it writes gl_Position (clip space) and every varying below, v_view_ts and v_light_ts "
    "included. The fragment stage declares the ones it reads by including lib/fragment.glsl or "
    "lib/tangent_fragment.glsl; the linker drops the rest. Write your own vertex stage only to "
    "change the geometry or to add varyings (displacement does, for its tessellation stages)."
)
INCLUDE_ORDER = (
    "the including file's folder",
    "the technique's shader_dir",
    "the host shader library (bumptool.resources.shaders_dir(), which holds lib/)",
)
INCLUDE_RULE = (
    '#include "lib/name.glsl" (or <...>) is searched for in: ' + "; then ".join(INCLUDE_ORDER)
    + ". Each file is included once per stage; an include cycle is an error naming the chain."
)


def include_search_paths(shader_dir: Path) -> list[Path]:
    """The folders searched after the including file's own (INCLUDE_ORDER, 2 and 3)."""
    from bumptool.resources import shaders_dir

    return [Path(shader_dir), shaders_dir()]


def host_uniform_names() -> frozenset[str]:
    """Every uniform name the host owns (``u_`` included): parameters may not shadow these."""
    names = {v.name for v in UNIFORMS} | {s.name for s in SAMPLERS} | set(RESERVED_UNIFORMS)
    return frozenset(names)


__all__ = [
    "ATTRIBUTES",
    "DEFINES",
    "INCLUDE_ORDER",
    "INCLUDE_RULE",
    "MAX_LIGHTS",
    "OUTPUTS",
    "RESERVED_UNIFORMS",
    "SAMPLERS",
    "STANDARD_VERTEX",
    "STANDARD_VERTEX_RULE",
    "TEXTURE_STATE",
    "TEXTURE_UNITS",
    "UNIFORMS",
    "VARYINGS",
    "VERSION_RULE",
    "HostVariable",
    "Sampler",
    "host_uniform_names",
    "include_search_paths",
]
