#version 410 core
// displacement: the standard vertex stage without projection, plus the welded (per-position)
// UV and normal the tessellation stages use to stay watertight across UV seams.
#include "lib/vertex.glsl"

in vec2 a_weld_uv;
in vec3 a_weld_normal;
in vec4 a_edge_uv;   // the owner UVs of the edge opposite this corner (host: needs "welded")

out vec2 v_weld_uv;
out vec3 v_weld_normal;
out vec4 v_edge_uv;

void main() {
    surface_vertex_outputs();
    v_weld_uv = a_weld_uv * u_repetitions;
    v_weld_normal = normalize(u_normal_matrix * a_weld_normal);
    v_edge_uv = a_edge_uv;
}
