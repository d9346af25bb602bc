#version 410 core
#include "lib/fragment.glsl"
#include "lib/lights.glsl"
#include "lib/material.glsl"
#include "lib/debug.glsl"

uniform int u_bands;
uniform vec3 u_tint;
uniform int u_outline;
uniform int u_mode;

void main() {
    vec3 n = normalize(v_normal);
    vec3 lit = shade_world(n, n, v_world_pos, vec3(1.0));
    float level = clamp(dot(lit, vec3(0.333)), 0.0, 1.0) * float(u_bands);
    float band = (u_mode == 1 ? floor(level) : floor(level) + smoothstep(0.4, 0.6, fract(level))) / float(u_bands);
    vec3 color = sample_diffuse(v_uv) * u_tint * (0.2 + band);
    if (u_outline == 1 && dot(n, normalize(u_camera_pos - v_world_pos)) < 0.25) color *= 0.2;
    f_color = surface_output(color, n, v_tangent, n, v_uv);
}
