#version 410 core
// parallax: parallax occlusion mapping. The view ray is marched through the height field in
// layers (between min_layers face-on and max_layers at grazing angles), the UV is interpolated
// between the last two layers, and the diffuse and normal maps are sampled at that UV.
// It marches the object's relief surface P + (h - m) D N (lib/relief.glsl) in world units: the
// ray's UV step is the depth D over the world length per UV unit, so it matches `displacement`;
// for m < 1 the march starts where the ray crosses the top plane, (1 - m) D above the mesh.
// height_scale / strength, when set, override D / the normal map's relief. What it cannot show:
// silhouettes (the relief never leaves the mesh's outline) and the raised part's extent past
// the mesh's edges.
#include "lib/tangent_fragment.glsl"
#include "lib/material.glsl"
#include "lib/height.glsl"
#include "lib/relief.glsl"
#include "lib/debug.glsl"

uniform float u_height_scale;  // < 0: unset (the object's relief depth)
uniform int u_min_layers;
uniform int u_max_layers;
uniform float u_strength;      // < 0: unset (follow the relief)

float g_lod = 0.0;  // the height map's mip level at this pixel, fixed for the whole march

// The UV shift along the view ray (v: unit, tangent space) over one relief depth.
vec2 parallax_shift(vec3 v, vec2 uv_per_depth) {
    return v.xy / max(v.z, 0.05) * uv_per_depth;
}

// Depth below the surface (0 at the top of the relief, 1 at its bottom) at a UV.
float depth_at(vec2 uv) {
    return 1.0 - sample_height_lod(uv, g_lod);
}

// v: unit tangent-space vector to the eye. uv_per_depth: UV shift per unit of depth along the
// ray's tangent-plane direction. Returns the displaced UV; layers: the layers marched.
vec2 occlusion_parallax_uv(vec2 uv, vec3 v, vec2 uv_per_depth, out float layers) {
    float count = mix(float(u_max_layers), float(u_min_layers), clamp(abs(v.z), 0.0, 1.0));
    count = max(floor(count + 0.5), 1.0);
    float layer_depth = 1.0 / count;
    vec2 shift = parallax_shift(v, uv_per_depth);  // the UV shift at full depth
    vec2 delta = shift / count;
    float depth = 0.0;
    vec2 current = uv;
    float map_depth = depth_at(current);
    layers = 0.0;
    for (int i = 0; i < 256; ++i) {
        if (depth >= map_depth || float(i) >= count) break;
        current -= delta;
        map_depth = depth_at(current);
        depth += layer_depth;
        layers += 1.0;
    }
    vec2 previous = current + delta;
    float after = map_depth - depth;
    float before = depth_at(previous) - depth + layer_depth;
    float denom = after - before;
    float weight = abs(denom) > 1e-6 ? after / denom : 0.0;
    return mix(current, previous, clamp(weight, 0.0, 1.0));
}

void main() {
    // Mip levels fixed up front: sampling with implicit or explicit gradients after the
    // divergent march speckles on some implementations (llvmpipe), explicit LODs do not.
    g_lod = textureQueryLod(u_height_map, v_uv).x;
    float normal_lod = textureQueryLod(u_normal_map, v_uv).x;
    float diffuse_lod = textureQueryLod(u_diffuse_map, v_uv).x;
    vec2 wpu = world_per_uv(v_world_pos, v_uv);
    vec3 v = normalize(v_view_ts);
    float layers;
    float depth = relief_depth_or(u_height_scale);
    vec2 uv_per_depth = depth / wpu;
    // The top of the relief lies (1 - m) D above the mesh: start where the ray crosses it.
    vec2 top = v_uv + parallax_shift(v, uv_per_depth) * (1.0 - u_relief_midlevel);
    vec2 uv = occlusion_parallax_uv(top, v, uv_per_depth, layers);
    g_pom_layers = layers / float(max(u_max_layers, 1));
    vec3 n = relief_map_normal(textureLod(u_normal_map, uv, normal_lod).rgb, wpu, depth, u_strength);
    vec3 albedo = textureLod(u_diffuse_map, uv, diffuse_lod).rgb;
    vec3 color = shade_tangent(n, v, v_light_ts, albedo);
    vec3 n_geom = normalize(v_normal);
    f_color = surface_output(color, n_geom, v_tangent, tbn_matrix(n_geom, v_tangent) * n, uv);
}
