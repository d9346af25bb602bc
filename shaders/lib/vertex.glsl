// The host's standard vertex stage: world-space position, normal, tangent and repeated UV.
// Vertex attributes the host provides: a_position, a_normal, a_uv, a_tangent (vec4, w = handedness).
#include "common.glsl"
#include "tbn.glsl"

in vec3 a_position;
in vec3 a_normal;
in vec2 a_uv;
in vec4 a_tangent;

out vec3 v_world_pos;
out vec3 v_normal;
out vec4 v_tangent;
out vec2 v_uv;

// Fills the v_* outputs; returns the world position (gl_Position is left to the caller).
vec3 surface_vertex_outputs() {
    vec4 world = u_model * vec4(a_position, 1.0);
    v_world_pos = world.xyz;
    v_normal = normalize(u_normal_matrix * a_normal);
    v_tangent = model_tangent(u_model, a_tangent);
    v_uv = a_uv * u_repetitions;
    return world.xyz;
}

void surface_vertex() {
    vec3 world = surface_vertex_outputs();
    gl_Position = u_projection * u_view * vec4(world, 1.0);
}
