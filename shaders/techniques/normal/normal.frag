#version 410 core
// normal: tangent-space normal mapping, lit in tangent space. A normal map derived from the
// height map gives the slopes of the object's relief (depth D over the world length per UV unit,
// lib/relief.glsl); a given map is used as it is; `strength`, when set, scales the map's slope.
#include "lib/tangent_fragment.glsl"
#include "lib/material.glsl"
#include "lib/relief.glsl"
#include "lib/debug.glsl"

uniform float u_strength;  // < 0: unset (follow the relief)

void main() {
    vec2 wpu = world_per_uv(v_world_pos, v_uv);
    vec3 n = relief_map_normal(texture(u_normal_map, v_uv).rgb, wpu, u_relief_depth, u_strength);
    vec3 v = normalize(v_view_ts);
    vec3 albedo = sample_diffuse(v_uv);
    vec3 color = shade_tangent(n, v, v_light_ts, albedo);
    vec3 n_geom = normalize(v_normal);
    f_color = surface_output(color, n_geom, v_tangent, tbn_matrix(n_geom, v_tangent) * n, v_uv);
}
