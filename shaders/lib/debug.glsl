// The library's debug views (u_debug_view, the numbers of bumptool.render.technique.DEBUG_VIEWS;
// a technique's own DebugView entries are numbered from 100 and drawn by its own shader, which
// the host gives a DEBUG_<NAME> define for each) and the
// back-face marker. A technique ends its fragment main with
//     f_color = surface_output(lit_colour, geometric_normal, tangent, shading_normal, uv);
// lit_colour is linear; the lit view is exposed, tone-mapped and sRGB-encoded (lib/output.glsl).
// and may set g_pom_layers / g_tess_level (in [0, 1]) for the heat-map views.
#include "common.glsl"
#include "tbn.glsl"
#include "output.glsl"

uniform int u_debug_view;
uniform vec4 u_backface_marker;  // alpha > 0: back faces are drawn in this colour

float g_pom_layers = -1.0;
float g_tess_level = -1.0;

// Blue -> cyan -> green -> yellow -> red for t in [0, 1].
vec3 heat_map(float t) {
    t = clamp(t, 0.0, 1.0);
    vec3 c = clamp(vec3(4.0 * t - 2.0, 2.0 - abs(4.0 * t - 2.0), 2.0 - 4.0 * t), 0.0, 1.0);
    return c;
}

vec3 direction_color(vec3 d) {
    return normalize(d) * 0.5 + 0.5;
}

// 8x8 checker over the unrepeated UV square, tinted by (u, v): UV seams show as jumps.
vec3 uv_checker(vec2 uv) {
    vec2 raw = uv / max(abs(u_repetitions), vec2(1e-6));
    float check = mod(floor(raw.x * 8.0) + floor(raw.y * 8.0), 2.0);
    vec3 tint = vec3(fract(raw), 0.35);
    return mix(tint * 0.45, tint, check);
}

vec4 surface_output(vec3 lit, vec3 n_geom, vec4 tangent, vec3 n_shading, vec2 uv) {
    if (u_backface_marker.a > 0.0 && !gl_FrontFacing) {
        return vec4(u_backface_marker.rgb, 1.0);
    }
    mat3 tbn = tbn_matrix(n_geom, tangent);
    switch (u_debug_view) {
        case 1: return vec4(direction_color(tbn[0]), 1.0);
        case 2: return vec4(direction_color(tbn[1]), 1.0);
        case 3: return vec4(direction_color(n_geom), 1.0);
        case 4: return vec4(direction_color(n_shading), 1.0);
        case 5: return vec4(handedness(tangent) > 0.0 ? vec3(0.1, 0.8, 0.2) : vec3(0.9, 0.1, 0.1), 1.0);
        case 6: return vec4(uv_checker(uv), 1.0);
        case 7: return vec4(g_pom_layers >= 0.0 ? heat_map(g_pom_layers) : vec3(0.5), 1.0);
        case 8: return vec4(g_tess_level >= 0.0 ? heat_map(g_tess_level) : vec3(0.5), 1.0);
        default: return vec4(display_encode(lit), 1.0);
    }
}
