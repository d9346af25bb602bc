// The fragment side of lib/vertex.glsl, the output, and derivative helpers.
#include "common.glsl"
#include "tbn.glsl"
#include "surface.glsl"

in vec3 v_world_pos;
in vec3 v_normal;
in vec4 v_tangent;
in vec2 v_uv;

out vec4 f_color;

// |dP/du|, |dP/dv| at this fragment from screen-space derivatives (exact per triangle).
// Call it in uniform control flow (at the top of main).
vec2 world_per_uv(vec3 p, vec2 uv) {
    return world_per_uv_edges(dFdx(p), dFdy(p), dFdx(uv), dFdy(uv));
}
