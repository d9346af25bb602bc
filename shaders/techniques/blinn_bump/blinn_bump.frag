#version 410 core
// blinn_bump: Blinn (1978) in world space. The height differences between the neighbours at
// `offset` (0 = one texel of the bound height map) give b_u, b_v; the mesh tangent and
// bitangent are perturbed along the normal (P' = P + B N) and the shading normal is their cross
// product. `scale` unset: the height is the object's relief D h and b_u, b_v are its rise per
// world length (the world length per UV unit from screen-space derivatives of the position, as
// in Mikkelsen 2010), so the slopes match displacement's; `scale` set: the report's b = dh x scale.
#include "lib/fragment.glsl"
#include "lib/lights.glsl"
#include "lib/material.glsl"
#include "lib/height.glsl"
#include "lib/relief.glsl"
#include "lib/debug.glsl"

uniform float u_offset;
uniform float u_scale;  // < 0: unset (follow the relief)

void main() {
    vec2 wpu = world_per_uv(v_world_pos, v_uv);
    vec3 n_geom = normalize(v_normal);
    mat3 tbn = tbn_matrix(n_geom, v_tangent);
    vec2 offset = u_offset > 0.0 ? vec2(u_offset) : height_texel_size();
    vec2 dh = height_differences(v_uv, offset);
    vec2 b = u_scale >= 0.0 ? dh * u_scale : relief_slope(dh / offset, wpu, u_relief_depth);
    vec3 n = blinn_perturbed_normal(tbn, handedness(v_tangent), b);
    vec3 albedo = sample_diffuse(v_uv);
    vec3 color = shade_world(n, n_geom, v_world_pos, albedo);
    f_color = surface_output(color, n_geom, v_tangent, n, v_uv);
}
