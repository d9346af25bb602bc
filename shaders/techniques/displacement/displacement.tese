#version 410 core
// displacement: interpolate the patch and move each new vertex along its normal by
// height x height_scale (world units).
#include "lib/common.glsl"
#include "lib/height.glsl"

layout(triangles, equal_spacing, ccw) in;

in vec3 tc_world_pos[];
in vec3 tc_normal[];
in vec4 tc_tangent[];
in vec2 tc_uv[];
patch in vec2 tc_world_per_uv;
patch in float tc_level;

out vec3 v_world_pos;
out vec3 v_normal;
out vec4 v_tangent;
out vec2 v_uv;
flat out vec2 v_world_per_uv;
out float v_tess_level;

uniform float u_height_scale;

void main() {
    vec3 b = gl_TessCoord;
    precise vec3 p = b.x * tc_world_pos[0] + b.y * tc_world_pos[1] + b.z * tc_world_pos[2];
    vec3 n = normalize(b.x * tc_normal[0] + b.y * tc_normal[1] + b.z * tc_normal[2]);
    vec2 uv = b.x * tc_uv[0] + b.y * tc_uv[1] + b.z * tc_uv[2];
    vec4 t = b.x * tc_tangent[0] + b.y * tc_tangent[1] + b.z * tc_tangent[2];
    float h = sample_height_lod(uv, 0.0);
    precise vec3 displaced = p + n * (h * u_height_scale);
    v_world_pos = displaced;
    v_normal = n;
    v_tangent = vec4(t.xyz, tc_tangent[0].w);
    v_uv = uv;
    v_world_per_uv = tc_world_per_uv;
    v_tess_level = tc_level;
    gl_Position = u_projection * u_view * vec4(displaced, 1.0);
}
