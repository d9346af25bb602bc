#version 410 core
// displacement: patches of 3. Each outer level comes from its edge's two endpoints alone (the
// same on both patches sharing the edge, so no crack opens): in "screen" LOD mode from the
// edge's projected length in pixels over target_edge_px, in "distance" mode (the report's) from
// its midpoint's distance to the eye. The inner level is the largest outer level. Levels are
// clamped to the range the mesh's face count and the triangle budget allow (levels.glsl).
// With cull_patches, a patch whose displaced volume lies outside the view frustum, or that faces
// away where the host says back faces cannot show, gets level 0 (it is dropped).
#include "lib/common.glsl"
#include "lib/surface.glsl"
#include "lib/relief.glsl"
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

uniform int u_face_count;
uniform vec2 u_viewport_size;
uniform int u_back_faces_hidden;  // host: 1 when this object's back faces cannot be seen
uniform float u_min_triangles;
uniform float u_max_triangles;
uniform int u_lod_mode;           // 0: screen, 1: distance
uniform float u_target_edge_px;
uniform float u_lod_near;
uniform float u_lod_far;
uniform bool u_cull_patches;
uniform float u_height_scale;     // < 0: unset (the object's relief depth)
uniform float u_midlevel;         // < 0: unset (the object's midlevel)

float edge_level(vec3 a, vec3 b, mat4 view_projection, vec2 range) {
    if (u_lod_mode == 1) {
        return tess_level_at(distance(0.5 * (a + b), u_camera_pos), range, u_lod_near, u_lod_far);
    }
    return tess_level_screen(a, b, view_projection, u_viewport_size, u_target_edge_px, range);
}

// True when no point of the displaced patch can be seen. The displaced patch lies within the
// sphere around the corners' centroid grown by the largest offset |(h - m) D|; outside one frustum
// plane (Gribb-Hartmann, from projection x view) it is off screen. Facing away is tested only where
// back faces cannot show (u_back_faces_hidden: a closed mesh seen from outside, or GL culling),
// and conservatively: the eye must lie behind the tangent plane at every corner and behind the
// flat triangle's plane by more than the relief's whole depth plus 10 % of its distance (about
// 6 degrees), so relief rising over the silhouette and curvature between corners are kept.
bool patch_hidden(mat4 m, float depth, float midlevel) {
    vec3 p0 = v_world_pos[0], p1 = v_world_pos[1], p2 = v_world_pos[2];
    vec3 c = (p0 + p1 + p2) / 3.0;
    float reach = depth * max(midlevel, 1.0 - midlevel);
    float radius = sqrt(max(max(dot(p0 - c, p0 - c), dot(p1 - c, p1 - c)), dot(p2 - c, p2 - c))) + reach;
    vec4 r0 = vec4(m[0][0], m[1][0], m[2][0], m[3][0]);
    vec4 r1 = vec4(m[0][1], m[1][1], m[2][1], m[3][1]);
    vec4 r2 = vec4(m[0][2], m[1][2], m[2][2], m[3][2]);
    vec4 r3 = vec4(m[0][3], m[1][3], m[2][3], m[3][3]);
    vec4 planes[6] = vec4[6](r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 + r2, r3 - r2);
    for (int i = 0; i < 6; ++i) {
        if (dot(planes[i].xyz, c) + planes[i].w < -radius * length(planes[i].xyz)) return true;
    }
    if (u_back_faces_hidden == 0) return false;
    vec3 face = cross(p1 - p0, p2 - p0);
    float face_len = length(face);
    if (face_len <= 0.0) return false;
    vec3 to_eye = u_camera_pos - c;
    if (dot(face / face_len, to_eye) >= -(depth + 0.1 * length(to_eye))) return false;
    for (int i = 0; i < 3; ++i) {
        vec3 v = u_camera_pos - v_world_pos[i];
        if (dot(normalize(v_weld_normal[i]), v) >= -(depth + 0.1 * length(v))) return false;
    }
    return true;
}

void main() {
    tc_world_pos[gl_InvocationID] = v_world_pos[gl_InvocationID];
    tc_normal[gl_InvocationID] = v_normal[gl_InvocationID];
    tc_tangent[gl_InvocationID] = v_tangent[gl_InvocationID];
    tc_uv[gl_InvocationID] = v_uv[gl_InvocationID];
    tc_weld_uv[gl_InvocationID] = v_weld_uv[gl_InvocationID];
    tc_weld_normal[gl_InvocationID] = v_weld_normal[gl_InvocationID];
    if (gl_InvocationID == 0) {
        tc_edge_uv0 = v_edge_uv[0];
        tc_edge_uv1 = v_edge_uv[1];
        tc_edge_uv2 = v_edge_uv[2];
        tc_world_per_uv = world_per_uv_edges(v_world_pos[1] - v_world_pos[0], v_world_pos[2] - v_world_pos[0],
                                             v_uv[1] - v_uv[0], v_uv[2] - v_uv[0]);
        mat4 view_projection = u_projection * u_view;
        if (u_cull_patches && patch_hidden(view_projection, relief_depth_or(u_height_scale), relief_midlevel_or(u_midlevel))) {
            gl_TessLevelOuter[0] = 0.0;
            gl_TessLevelOuter[1] = 0.0;
            gl_TessLevelOuter[2] = 0.0;
            gl_TessLevelInner[0] = 0.0;
            tc_level = 0.0;
            return;
        }
        vec2 range = tess_level_range(float(u_face_count), u_min_triangles, u_max_triangles,
                                      float(gl_MaxTessGenLevel));
        float l0 = edge_level(v_world_pos[1], v_world_pos[2], view_projection, range);
        float l1 = edge_level(v_world_pos[2], v_world_pos[0], view_projection, range);
        float l2 = edge_level(v_world_pos[0], v_world_pos[1], view_projection, range);
        gl_TessLevelOuter[0] = l0;
        gl_TessLevelOuter[1] = l1;
        gl_TessLevelOuter[2] = l2;
        float inner = max(max(l0, l1), l2);
        gl_TessLevelInner[0] = inner;
        tc_level = inner;
    }
}
