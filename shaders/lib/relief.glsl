// The object's relief, shared by every technique: a height map h in [0, 1] (white = high), a
// relief depth D in world units and a midlevel m in [0, 1] describe the surface
//     P + (h - m) D N
// (m = 1: the mesh is the top of the relief, everything is carved in; m = 0: raised out).
// The host sets D and m per object; a technique's own relief parameter (an override, declared
// with default None) arrives as -1.0 when unset, and relief_depth_or / relief_midlevel_or then
// fall back to the object's values. Third-party techniques may use these freely, or ignore them.
#include "surface.glsl"
#include "material.glsl"

uniform float u_relief_depth;     // D: world units
uniform float u_relief_midlevel;  // m: in [0, 1]
// xy = k > 0: the bound normal map was derived from the height map and stores the tangent-space
// slopes (k.x dh/du, k.y dh/dv) per unit of (repeated) UV; 0: a given normal map (it carries
// its own relief). zw: the slope scale a strength override of 1 shows (the classic bake).
uniform vec4 u_normal_map_slope;

// An override parameter (< 0: unset) or the object's depth / midlevel.
float relief_depth_or(float override_value) {
    return override_value >= 0.0 ? override_value : u_relief_depth;
}

float relief_midlevel_or(float override_value) {
    return override_value >= 0.0 ? override_value : u_relief_midlevel;
}

// The relief surface's offset along the normal at height h: (h - m) D.
float relief_offset(float h, float depth, float midlevel) {
    return (h - midlevel) * depth;
}

// The relief's slope (rise per world length along T and B) from the height gradient per unit of
// UV and the world length per UV unit (lib/surface.glsl world_per_uv_edges, lib/fragment.glsl
// world_per_uv): D dh/du / |dP/du|. Independent of the map's resolution and of repetitions.
vec2 relief_slope(vec2 dh_duv, vec2 world_per_uv, float depth) {
    return depth * dh_duv / max(world_per_uv, vec2(1e-8));
}

// The tangent-space normal (geometric normal +Z) of a surface with that slope.
vec3 relief_normal_ts(vec2 slope) {
    return normalize(vec3(-slope, 1.0));
}

// True when the bound normal map was derived from the height map (see u_normal_map_slope).
bool normal_map_is_derived() {
    return u_normal_map_slope.x > 0.0 && u_normal_map_slope.y > 0.0;
}

// dh/d(uv) stored in a derived normal map texel (raw RGB in [0, 1]).
vec2 derived_normal_gradient(vec3 rgb) {
    vec3 n = rgb * 2.0 - 1.0;
    return -n.xy / (max(n.z, 1e-3) * max(u_normal_map_slope.xy, vec2(1e-12)));
}

// The tangent-space shading normal from a normal map texel (raw RGB), relief-consistent:
// strength_override < 0 (unset) and a derived map: the slopes of the relief of `depth` on this
// object (world_per_uv); unset and a given map: the map as it is; set: the map's slope times
// strength_override (the classic normal-map strength: 1 shows a derived map as classically baked,
// u_normal_map_slope.zw, bumptool.render.assets.AssetCache.normal_map_slope).
vec3 relief_map_normal(vec3 rgb, vec2 world_per_uv, float depth, float strength_override) {
    if (normal_map_is_derived()) {
        vec2 dh = derived_normal_gradient(rgb);
        vec2 slope = strength_override < 0.0 ? relief_slope(dh, world_per_uv, depth)
                                              : strength_override * u_normal_map_slope.zw * dh;
        return relief_normal_ts(slope);
    }
    return decode_normal(rgb, strength_override < 0.0 ? 1.0 : strength_override);
}
