#version 410 core
// Writes f_color itself instead of ending with surface_output(): debug views would do nothing.
#include "lib/fragment.glsl"
#include "lib/lights.glsl"

void main() {
    vec3 n = normalize(v_normal);
    f_color = vec4(shade_world(n, n, v_world_pos, vec3(0.8)), 1.0);
}
