#version 410 core
// displacement: patches of 3. Outer levels come from each edge alone (its midpoint's distance to
// the eye), so the two patches sharing an edge pick the same level and no crack opens; the inner
// level is the largest outer level. The level range comes from the mesh's face count and the
// triangle budget (levels.glsl).
#include "lib/common.glsl"
#include "lib/surface.glsl"
#include "levels.glsl"

layout(vertices = 3) out;

in vec3 v_world_pos[];
in vec3 v_normal[];
in vec4 v_tangent[];
in vec2 v_uv[];
in vec2 v_weld_uv[];
in vec3 v_weld_normal[];
in vec4 v_edge_uv[];

out vec3 tc_world_pos[];
out vec3 tc_normal[];
out vec4 tc_tangent[];
out vec2 tc_uv[];
out vec2 tc_weld_uv[];
out vec3 tc_weld_normal[];
patch out vec4 tc_edge_uv0;
patch out vec4 tc_edge_uv1;
patch out vec4 tc_edge_uv2;   // per edge i (corner i+1 -> i+2): the owner face's UVs
patch out vec2 tc_world_per_uv;
patch out float tc_level;
patch out vec3 tc_outer;

uniform int u_face_count;
uniform float u_min_triangles;
uniform float u_max_triangles;
uniform float u_lod_near;
uniform float u_lod_far;

// An edge's level from the edge alone: its midpoint's distance to the eye (the same on both
// patches that share it, so no T-junction cracks).
float edge_level(vec3 a, vec3 b, vec2 range) {
    vec3 mid = 0.5 * (a + b);
    return tess_level_at(distance(mid, u_camera_pos), range, u_lod_near, u_lod_far);
}

void main() {
    tc_world_pos[gl_InvocationID] = v_world_pos[gl_InvocationID];
    tc_normal[gl_InvocationID] = v_normal[gl_InvocationID];
    tc_tangent[gl_InvocationID] = v_tangent[gl_InvocationID];
    tc_uv[gl_InvocationID] = v_uv[gl_InvocationID];
    tc_weld_uv[gl_InvocationID] = v_weld_uv[gl_InvocationID];
    tc_weld_normal[gl_InvocationID] = v_weld_normal[gl_InvocationID];
    if (gl_InvocationID == 0) {
        vec2 range = tess_level_range(float(u_face_count), u_min_triangles, u_max_triangles,
                                      float(gl_MaxTessGenLevel));
        float l0 = edge_level(v_world_pos[1], v_world_pos[2], range);
        float l1 = edge_level(v_world_pos[2], v_world_pos[0], range);
        float l2 = edge_level(v_world_pos[0], v_world_pos[1], range);
        gl_TessLevelOuter[0] = l0;
        gl_TessLevelOuter[1] = l1;
        gl_TessLevelOuter[2] = l2;
        float inner = max(max(l0, l1), l2);
        tc_edge_uv0 = v_edge_uv[0];
        tc_edge_uv1 = v_edge_uv[1];
        tc_edge_uv2 = v_edge_uv[2];
        gl_TessLevelInner[0] = inner;
        tc_level = inner;
        tc_outer = vec3(l0, l1, l2);
        tc_world_per_uv = world_per_uv_edges(v_world_pos[1] - v_world_pos[0], v_world_pos[2] - v_world_pos[0],
                                             v_uv[1] - v_uv[0], v_uv[2] - v_uv[0]);
    }
}
