#version 410 core
// normal: tangent-space normal mapping; the map is decoded from [0,1] to [-1,1] and lit in
// tangent space.
#include "lib/tangent_fragment.glsl"
#include "lib/material.glsl"
#include "lib/debug.glsl"

uniform float u_strength;

void main() {
    vec3 n = sample_normal(v_uv, u_strength);
    vec3 v = normalize(v_view_ts);
    vec3 albedo = sample_diffuse(v_uv);
    vec3 color = shade_tangent(n, v, v_light_ts, albedo);
    vec3 n_geom = normalize(v_normal);
    f_color = surface_output(color, n_geom, v_tangent, tbn_matrix(n_geom, v_tangent) * n, v_uv);
}
