#version 410 core
// blinn_bump: Blinn (1978) in world space. b_u, b_v are the height differences between the
// neighbouring texels at `offset` (0 = one texel of the bound height map) times `scale`; the
// mesh tangent and bitangent are perturbed along the normal (P' = P + B N) and the shading
// normal is their cross product.
#include "lib/fragment.glsl"
#include "lib/lights.glsl"
#include "lib/material.glsl"
#include "lib/height.glsl"
#include "lib/debug.glsl"

uniform float u_offset;
uniform float u_scale;

void main() {
    vec3 n_geom = normalize(v_normal);
    mat3 tbn = tbn_matrix(n_geom, v_tangent);
    vec2 offset = u_offset > 0.0 ? vec2(u_offset) : height_texel_size();
    vec2 b = height_differences(v_uv, offset) * u_scale;
    vec3 n = blinn_perturbed_normal(tbn, handedness(v_tangent), b);
    vec3 albedo = sample_diffuse(v_uv);
    vec3 color = shade_world(n, n_geom, v_world_pos, albedo);
    f_color = surface_output(color, n_geom, v_tangent, n, v_uv);
}
