// Point lights and the lighting models for up to MAX_LIGHTS lights, written once for every
// technique. Directions may be in any space (world or tangent) as long as all are in the same.
// u_shading picks the model per object: 0 the report's Blinn-Phong, 1 glTF metallic-roughness
// PBR (lib/pbr.glsl: the material maps are sampled where the base colour was). Both share the
// lights, their falloff, the terminator fade and the ambient term.
#include "common.glsl"
#include "pbr.glsl"

uniform int u_shading;

uniform int u_light_count;
uniform vec3 u_light_position[MAX_LIGHTS];     // world space
uniform vec3 u_light_color[MAX_LIGHTS];
uniform float u_light_intensity[MAX_LIGHTS];
uniform vec3 u_light_attenuation[MAX_LIGHTS];  // constant, linear, quadratic

// Global Blinn-Phong constants (the scene's "Blinn-Phong parameters").
uniform float u_ambient;
uniform vec3 u_ambient_color;
uniform float u_diffuse;
uniform float u_specular;
uniform vec3 u_specular_color;
uniform float u_shininess;

float light_falloff(int i, float d) {
    vec3 k = u_light_attenuation[i];
    return 1.0 / max(k.x + k.y * d + k.z * d * d, 1e-4);
}

vec3 blinn_phong_ambient(vec3 albedo) {
    return u_ambient * u_ambient_color * albedo;
}

// The self-shadow of a perturbed normal at the terminator: a light below the geometric surface
// lights nothing, and as the geometric N.L falls towards 0 the perturbed N.L is faded out with it
// (no hard cut where the mesh turns away while the bumped normal still faces the light). 1
// while the geometric N.L is at least 1 / TERMINATOR_RATIO of the perturbed one, so an
// unperturbed normal (n = n_geom) is never affected.
const float TERMINATOR_RATIO = 4.0;

float terminator(float ndl_shading, float ndl_geometric) {
    float ratio = clamp(TERMINATOR_RATIO * ndl_geometric / max(ndl_shading, 1e-4), 0.0, 1.0);
    return smoothstep(0.0, 1.0, ratio);
}

// One light. n: shading normal, v: unit vector to the eye, n_geom: the unperturbed normal (see
// terminator()), to_light: unnormalised. Colours are linear.
vec3 blinn_phong_light(int i, vec3 n, vec3 v, vec3 n_geom, vec3 to_light, vec3 albedo) {
    float d = length(to_light);
    vec3 l = to_light / max(d, 1e-6);
    float ndl_raw = max(dot(n, l), 0.0);
    float shadow = terminator(ndl_raw, dot(n_geom, l));
    float ndl = ndl_raw * shadow;
    vec3 h = normalize(l + v);
    float spec = ndl > 0.0 ? shadow * pow(max(dot(n, h), 0.0), max(u_shininess, 1.0)) : 0.0;
    vec3 radiance = u_light_color[i] * (u_light_intensity[i] * light_falloff(i, d));
    return radiance * (u_diffuse * ndl * albedo + u_specular * spec * u_specular_color);
}

// One light under the PBR model (lib/pbr.glsl), with the same falloff and terminator.
vec3 pbr_light(int i, vec3 n, vec3 v, vec3 n_geom, vec3 to_light, PbrMaterial m) {
    float d = length(to_light);
    vec3 l = to_light / max(d, 1e-6);
    float ndl_raw = max(dot(n, l), 0.0);
    float ndl = ndl_raw * terminator(ndl_raw, dot(n_geom, l));
    if (ndl <= 0.0) return vec3(0.0);
    vec3 radiance = u_light_color[i] * (u_light_intensity[i] * light_falloff(i, d));
    return radiance * ndl * pbr_brdf_pi(n, v, l, m);
}

// PBR without lights: the ambient term (a uniform environment reflecting the base colour,
// darkened by the occlusion map) and the emission.
vec3 pbr_unlit(PbrMaterial m) {
    return u_ambient * u_ambient_color * m.base_color * m.occlusion + m.emissive;
}

// The object's own model (u_shading), one term at a time, for techniques that weight each light
// themselves (self-shadowing): shade_unlit() once, then shade_light() per light.
vec3 shade_unlit(vec3 albedo) {
    if (u_shading == 1) return pbr_unlit(pbr_material(albedo));
    return blinn_phong_ambient(albedo);
}

vec3 shade_light(int i, vec3 n, vec3 v, vec3 n_geom, vec3 to_light, vec3 albedo) {
    if (u_shading == 1) return pbr_light(i, n, v, n_geom, to_light, pbr_material(albedo));
    return blinn_phong_light(i, n, v, n_geom, to_light, albedo);
}

// All lights, world space: p is the world position.
vec3 shade_world(vec3 n, vec3 n_geom, vec3 p, vec3 albedo) {
    vec3 v = normalize(u_camera_pos - p);
    if (u_shading == 1) {
        PbrMaterial m = pbr_material(albedo);
        vec3 color = pbr_unlit(m);
        for (int i = 0; i < MAX_LIGHTS; ++i) {
            if (i >= u_light_count) break;
            color += pbr_light(i, n, v, n_geom, u_light_position[i] - p, m);
        }
        return color;
    }
    vec3 color = blinn_phong_ambient(albedo);
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= u_light_count) break;
        color += blinn_phong_light(i, n, v, n_geom, u_light_position[i] - p, albedo);
    }
    return color;
}

// All lights, tangent space: to_light[i] and v already in tangent space (geometric normal +Z).
vec3 shade_tangent(vec3 n, vec3 v, vec3 to_light[MAX_LIGHTS], vec3 albedo) {
    vec3 n_geom = vec3(0.0, 0.0, 1.0);
    if (u_shading == 1) {
        PbrMaterial m = pbr_material(albedo);
        vec3 color = pbr_unlit(m);
        for (int i = 0; i < MAX_LIGHTS; ++i) {
            if (i >= u_light_count) break;
            color += pbr_light(i, n, v, n_geom, to_light[i], m);
        }
        return color;
    }
    vec3 color = blinn_phong_ambient(albedo);
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        if (i >= u_light_count) break;
        color += blinn_phong_light(i, n, v, n_geom, to_light[i], albedo);
    }
    return color;
}
