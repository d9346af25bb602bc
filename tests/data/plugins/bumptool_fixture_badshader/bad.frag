#version 410 core
#include "lib/fragment.glsl"
#include "lib/lights.glsl"
#include "lib/material.glsl"
#include "lib/debug.glsl"

void main() {
    vec3 n = normalize(v_normal);
    vec3 color = shade_world(n, n, v_world_pos, undeclared_albedo);
    f_color = surface_output(color, n, v_tangent, n, v_uv);
}
