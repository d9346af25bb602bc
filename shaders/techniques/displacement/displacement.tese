#version 410 core
// displacement: interpolate the patch and move each new vertex along the normal onto the
// relief surface, by (h - m) D (lib/relief.glsl; height_scale / midlevel override D / m).
//
// Watertight by construction: a vertex on a patch edge is computed from that edge's two
// endpoints only, walking from the one with the smaller position by the tessellation weight of
// the other. Both patches along the edge have the same outer level (levels come from the edge
// alone), and the primitive generator's edge vertices depend only on that level and the spacing
// and come in exactly mirrored pairs (GL 4.x, tessellation invariance rules 3 and 4), so both
// patches see the same weight for the same endpoint and produce bit-identical positions; the
// height is sampled at the edge owner's UVs and the vertex moves along the welded normal, so UV
// seams (the sphere's poles, the teapot's charts) do not crack either. Corners use the welded UV
// and normal of their position.
#include "lib/common.glsl"
#include "lib/height.glsl"
#include "lib/relief.glsl"

layout(triangles, fractional_odd_spacing, ccw) in;

in vec3 tc_world_pos[];
in vec3 tc_normal[];
in vec4 tc_tangent[];
in vec2 tc_uv[];
in vec2 tc_weld_uv[];
in vec3 tc_weld_normal[];
patch in vec4 tc_edge_uv0;
patch in vec4 tc_edge_uv1;
patch in vec4 tc_edge_uv2;
patch in vec2 tc_world_per_uv;
patch in float tc_level;

out vec3 v_world_pos;
out vec3 v_normal;
out vec4 v_tangent;
out vec2 v_uv;
flat out vec2 v_world_per_uv;
out float v_tess_level;

uniform float u_height_scale;  // < 0: unset (the object's relief depth)
uniform float u_midlevel;      // < 0: unset (the object's midlevel)

bool position_less(vec3 a, vec3 b) {
    if (a.x != b.x) return a.x < b.x;
    if (a.y != b.y) return a.y < b.y;
    return a.z < b.z;
}

void main() {
    vec3 b = gl_TessCoord;
    vec3 n = normalize(b.x * tc_normal[0] + b.y * tc_normal[1] + b.z * tc_normal[2]);
    vec2 uv = b.x * tc_uv[0] + b.y * tc_uv[1] + b.z * tc_uv[2];
    vec4 t = b.x * tc_tangent[0] + b.y * tc_tangent[1] + b.z * tc_tangent[2];

    vec3 base;
    vec3 direction;
    vec2 height_uv;
    // Which edge (if any) holds this vertex; constant indices only.
    vec3 pa = vec3(0.0), pb = vec3(0.0), na = vec3(0.0), nb = vec3(0.0);
    vec4 edge_uv = vec4(0.0);
    float wa = 0.0, wb = 0.0;
    bool on_edge = true;
    if (b.x < 1e-6) {
        pa = tc_world_pos[1]; pb = tc_world_pos[2]; na = tc_weld_normal[1]; nb = tc_weld_normal[2];
        edge_uv = tc_edge_uv0; wa = b.y; wb = b.z;
    } else if (b.y < 1e-6) {
        pa = tc_world_pos[2]; pb = tc_world_pos[0]; na = tc_weld_normal[2]; nb = tc_weld_normal[0];
        edge_uv = tc_edge_uv1; wa = b.z; wb = b.x;
    } else if (b.z < 1e-6) {
        pa = tc_world_pos[0]; pb = tc_world_pos[1]; na = tc_weld_normal[0]; nb = tc_weld_normal[1];
        edge_uv = tc_edge_uv2; wa = b.x; wb = b.y;
    } else {
        on_edge = false;
    }
    if (b.x > 0.999999) {
        base = tc_world_pos[0]; direction = tc_weld_normal[0]; height_uv = tc_weld_uv[0];
    } else if (b.y > 0.999999) {
        base = tc_world_pos[1]; direction = tc_weld_normal[1]; height_uv = tc_weld_uv[1];
    } else if (b.z > 0.999999) {
        base = tc_world_pos[2]; direction = tc_weld_normal[2]; height_uv = tc_weld_uv[2];
    } else if (on_edge) {
        // From the edge's data alone: walk from the endpoint with the smaller position by the
        // other endpoint's weight, so both patches get bit-identical results.
        vec2 uv_a = edge_uv.xy * u_repetitions;
        vec2 uv_b = edge_uv.zw * u_repetitions;
        float s = wb;
        if (position_less(pb, pa)) {
            vec3 sp = pa; pa = pb; pb = sp;
            vec3 sn = na; na = nb; nb = sn;
            vec2 su = uv_a; uv_a = uv_b; uv_b = su;
            s = wa;
        }
        base = pa + (pb - pa) * s;
        direction = normalize(na + (nb - na) * s);
        height_uv = uv_a + (uv_b - uv_a) * s;
    } else {
        base = b.x * tc_world_pos[0] + b.y * tc_world_pos[1] + b.z * tc_world_pos[2];
        direction = normalize(b.x * tc_weld_normal[0] + b.y * tc_weld_normal[1] + b.z * tc_weld_normal[2]);
        height_uv = uv;
    }
    float h = sample_height_exact(height_uv);
    float offset = relief_offset(h, relief_depth_or(u_height_scale), relief_midlevel_or(u_midlevel));
    vec3 displaced = base + direction * offset;
    v_world_pos = displaced;
    v_normal = n;
    v_tangent = vec4(t.xyz, tc_tangent[0].w);
    v_uv = uv;
    v_world_per_uv = tc_world_per_uv;
    v_tess_level = tc_level;
    gl_Position = u_projection * (u_view * vec4(displaced, 1.0));
}
