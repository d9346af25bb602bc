#version 410 core
// relief: relief mapping with soft self-shadowing toward each light (Policarpo, Oliveira &
// Comba, "Real-Time Relief Mapping on Arbitrary Polygonal Surfaces", I3D 2005; Tatarchuk,
// "Dynamic Parallax Occlusion Mapping with Approximate Soft Shadows", I3D 2006).
//
// The surface is the object's relief P + (h - m) D N (lib/relief.glsl): D and m come from the
// host (u_relief_depth, u_relief_midlevel) unless the height_scale / midlevel overrides are set.
// Depths s are measured down from the top of the relief (s = 1 - h, 0 at the top plane, which
// lies (1 - m) D above the mesh, 1 at the bottom); one unit of s is D world units, and a
// horizontal world length L is L / |dP/du| in UV (world_per_uv), so the march is in world units
// and matches the real displaced geometry.
//
// 1. The view ray enters the top plane and is stepped down in linear_steps_min (face-on) to
//    linear_steps_max (grazing) equal depth steps until it is first below the height field;
// 2. binary_steps bisections between the last step above and the first below find the hit;
// 3. toward each light, shadow_steps samples along the ray from the hit up to the top plane
//    measure by how much the relief rises above the light's direction, seen from the hit; a
//    light of angular radius light_size is visible by the share of its disc above that horizon
//    (a soft penumbra; light_size 0: hard shadows, as in Policarpo et al.).
// The diffuse and normal maps are sampled at the hit, and every light vector starts there.
#include "lib/tangent_fragment.glsl"
#include "lib/material.glsl"
#include "lib/height.glsl"
#include "lib/relief.glsl"
#include "lib/debug.glsl"

uniform float u_height_scale;     // < 0: unset (the object's relief depth D)
uniform float u_midlevel;         // < 0: unset (the object's midlevel m)
uniform int u_linear_steps_min;
uniform int u_linear_steps_max;
uniform int u_binary_steps;
uniform int u_self_shadow;        // bool
uniform int u_shadow_steps;
uniform float u_light_size;       // degrees: the lights' angular radius seen from the surface
uniform float u_strength;         // < 0: unset (the normal map follows the relief)

float g_lod = 0.0;  // the height map's mip level at this pixel, fixed for every march

float depth_at(vec2 uv) {
    return 1.0 - sample_height_lod(uv, g_lod);
}

// The UV a ray moves per unit of depth along tangent-space direction d (unit, d.z > 0: pointing
// away from the surface), given the UV per world unit times D.
vec2 uv_per_depth_along(vec3 d, vec2 uv_per_depth) {
    return d.xy / max(d.z, 0.05) * uv_per_depth;
}

// Steps the view ray (entering the top plane at `top`, moving `step_uv` per unit of depth) down
// to the height field: linear search, then binary refinement. Returns the hit's depth (the middle
// of the last bracket); its UV is top - step_uv * depth. `steps`: the linear steps taken (for the
// pom_layers debug view); `error`: the bracket's half width, the hit's depth uncertainty.
float relief_hit(vec2 top, vec2 step_uv, float count, out float steps, out float error) {
    float delta = 1.0 / count;
    float above = 0.0;   // the last depth known to be above the surface
    float below = 1.0;   // the first depth known to be on or below it (s = 1 always is)
    steps = 0.0;
    error = 0.0;
    if (depth_at(top) <= 0.0) return 0.0;  // the ray meets the relief's top at the entry point
    steps = count;
    for (int i = 1; i <= 256; ++i) {
        if (float(i) > count) break;
        float s = float(i) * delta;
        if (s >= depth_at(top - step_uv * s)) {
            below = s;
            steps = float(i);
            break;
        }
        above = s;
    }
    for (int i = 0; i < 32; ++i) {
        if (i >= u_binary_steps) break;
        float mid = 0.5 * (above + below);
        if (mid >= depth_at(top - step_uv * mid)) below = mid; else above = mid;
    }
    error = 0.5 * (below - above);
    return 0.5 * (above + below);
}

// The share of light i visible from the hit (depth s at uv), light direction l (unit, tangent
// space). The ray toward the light rises from depth s to the top plane (depth 0): beyond it
// nothing covers the light's centre (relief further out could still dim the lower rim of a large
// light: not sampled, an approximation). Each sample's horizon is the angle at which the relief there is seen from
// the hit, against the light's elevation. `tolerance`: the hit's depth uncertainty; the relief
// must rise by more than that to count (else the surface shadows itself near peaks, where the
// march is short: shadow acne).
float self_shadow(vec2 uv, float s, float tolerance, vec3 l, vec2 uv_per_depth) {
    if (u_self_shadow == 0 || s <= 0.0 || l.z <= 0.0) return 1.0;
    vec2 step_uv = uv_per_depth_along(l, uv_per_depth);
    float horizontal = length(l.xy) / max(l.z, 0.05);  // horizontal distance per unit of rise
    float light_angle = atan(1.0, horizontal);
    float radius = radians(max(u_light_size, 0.0));
    float visible = 1.0;
    float n = float(max(u_shadow_steps, 1));
    for (int j = 1; j <= 128; ++j) {
        if (float(j) > n) break;
        float t = s * float(j) / n;  // rise of the ray above the hit, in depth units
        float rise = s - tolerance - depth_at(uv + step_uv * t);  // the relief's rise above the hit
        float horizon = atan(rise, t * horizontal);   // the angle it is seen at from the hit
        float margin = horizon - light_angle;          // > 0: it covers the light's centre
        float share = radius > 0.0 ? clamp(0.5 - 0.5 * margin / radius, 0.0, 1.0)
                                   : (margin > 0.0 ? 0.0 : 1.0);
        visible = min(visible, share);
    }
    return smoothstep(0.0, 1.0, visible);
}

void main() {
    // Mip levels fixed up front: sampling with implicit gradients after the divergent march
    // speckles on some implementations (llvmpipe), explicit LODs do not.
    g_lod = textureQueryLod(u_height_map, v_uv).x;
    float normal_lod = textureQueryLod(u_normal_map, v_uv).x;
    float diffuse_lod = textureQueryLod(u_diffuse_map, v_uv).x;
    vec2 wpu = world_per_uv(v_world_pos, v_uv);
    float depth = relief_depth_or(u_height_scale);
    float midlevel = relief_midlevel_or(u_midlevel);
    vec2 uv_per_depth = depth / max(wpu, vec2(1e-8));
    vec3 v = normalize(v_view_ts);
    vec2 step_uv = uv_per_depth_along(v, uv_per_depth);
    vec2 top = v_uv + step_uv * (1.0 - midlevel);  // where the view ray crosses the top plane
    float count = mix(float(u_linear_steps_max), float(u_linear_steps_min), clamp(v.z, 0.0, 1.0));
    count = max(floor(count + 0.5), 1.0);
    float steps = 0.0;
    float error = 0.0;
    float s = depth > 0.0 ? relief_hit(top, step_uv, count, steps, error) : 1.0 - midlevel;
    vec2 uv = depth > 0.0 ? top - step_uv * s : v_uv;
    g_pom_layers = steps / float(max(u_linear_steps_max, 1));

    // The hit in tangent space, relative to the mesh point (world units): lights and eye from there.
    vec3 offset = vec3((uv - v_uv) * wpu, (1.0 - s - midlevel) * depth);
    vec3 n = relief_map_normal(textureLod(u_normal_map, uv, normal_lod).rgb, wpu, depth, u_strength);
    vec3 albedo = sample_diffuse_lod(uv, diffuse_lod);  // the base-colour factor included
    vec3 to_eye = normalize(v_view_ts - offset);
    vec3 color = shade_unlit(albedo);  // the object's lighting model: Blinn-Phong or PBR
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= u_light_count) break;
        vec3 to_light = v_light_ts[i] - offset;
        float lit = self_shadow(uv, s, 2.0 * error + 1e-3, normalize(to_light), uv_per_depth);
        color += lit * shade_light(i, n, to_eye, vec3(0.0, 0.0, 1.0), to_light, albedo);
    }
    vec3 n_geom = normalize(v_normal);
    f_color = surface_output(color, n_geom, v_tangent, tbn_matrix(n_geom, v_tangent) * n, uv);
}
