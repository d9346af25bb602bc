#version 410 core
// Light gizmos: a small sphere at each light, drawn by the host (not a technique).
#include "common.glsl"

in vec3 a_position;
uniform vec3 u_gizmo_center;
uniform float u_gizmo_radius;

void main() {
    vec3 world = u_gizmo_center + a_position * u_gizmo_radius;
    gl_Position = u_projection * u_view * vec4(world, 1.0);
}
