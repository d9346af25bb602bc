// glTF 2.0 metallic-roughness shading (the specification's Appendix B, as in the Khronos glTF
// Sample Viewer): GGX / Trowbridge-Reitz distribution, Smith height-correlated visibility,
// Schlick Fresnel, Lambert diffuse weighted by (1 - F). Point lights only (no image-based
// light): a light of colour x intensity x falloff E gives PI x BRDF x E x N.L, so a white
// Lambertian surface reflects exactly E N.L, what the Blinn-Phong model gives at diffuse 1;
// a white dielectric (F0 = 0.04) head-on reflects (1 - 0.04) E plus its specular lobe.
#include "material.glsl"

uniform sampler2D u_metallic_roughness_map;  // linear: G = roughness, B = metallic
uniform sampler2D u_occlusion_map;           // linear: R = ambient occlusion
uniform sampler2D u_emissive_map;            // sRGB colour, decoded when sampled
uniform float u_metallic_factor;
uniform float u_roughness_factor;
uniform float u_occlusion_strength;
uniform vec3 u_emissive_factor;              // linear, added before exposure and tone map

const float PBR_PI = 3.14159265358979;
// Perceptual roughness is clamped here: below it a point light's lobe is narrower than a pixel.
const float PBR_MIN_ROUGHNESS = 0.03;

struct PbrMaterial {
    vec3 base_color;  // linear
    float metallic;
    float roughness;  // perceptual; alpha = roughness^2
    float occlusion;
    vec3 emissive;
};

// The material at the point where the technique sampled its base colour (lib/material.glsl).
PbrMaterial pbr_material(vec3 base_color) {
    vec4 mr = sample_material_map(u_metallic_roughness_map);
    float ao = sample_material_map(u_occlusion_map).r;
    PbrMaterial m;
    m.base_color = base_color;
    m.metallic = clamp(u_metallic_factor * mr.b, 0.0, 1.0);
    m.roughness = clamp(u_roughness_factor * mr.g, PBR_MIN_ROUGHNESS, 1.0);
    m.occlusion = 1.0 + u_occlusion_strength * (ao - 1.0);
    m.emissive = u_emissive_factor * sample_material_map(u_emissive_map).rgb;
    return m;
}

// D: GGX normal distribution.
float pbr_distribution(float n_dot_h, float alpha) {
    float a2 = alpha * alpha;
    float f = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PBR_PI * f * f);
}

// V: Smith's height-correlated visibility, G / (4 N.L N.V).
float pbr_visibility(float n_dot_l, float n_dot_v, float alpha) {
    float a2 = alpha * alpha;
    float ggx_v = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    float ggx_l = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    float sum = ggx_v + ggx_l;
    return sum > 0.0 ? 0.5 / sum : 0.0;
}

// F: Schlick's Fresnel (F90 = 1).
vec3 pbr_fresnel(vec3 f0, float v_dot_h) {
    return f0 + (1.0 - f0) * pow(clamp(1.0 - v_dot_h, 0.0, 1.0), 5.0);
}

// The BRDF times PI: what one light of irradiance E (at normal incidence) contributes per unit
// E and per unit N.L.
vec3 pbr_brdf_pi(vec3 n, vec3 v, vec3 l, PbrMaterial m) {
    vec3 h = normalize(l + v);
    float n_dot_l = clamp(dot(n, l), 0.0, 1.0);
    float n_dot_v = clamp(abs(dot(n, v)), 1e-4, 1.0);
    float n_dot_h = clamp(dot(n, h), 0.0, 1.0);
    float v_dot_h = clamp(dot(v, h), 0.0, 1.0);
    float alpha = m.roughness * m.roughness;
    vec3 f0 = mix(vec3(0.04), m.base_color, m.metallic);
    vec3 c_diff = mix(m.base_color, vec3(0.0), m.metallic);
    vec3 F = pbr_fresnel(f0, v_dot_h);
    vec3 diffuse = (1.0 - F) * c_diff;  // x 1 / PI, times PI
    vec3 specular = PBR_PI * F * pbr_distribution(n_dot_h, alpha) * pbr_visibility(n_dot_l, n_dot_v, alpha);
    return diffuse + specular;
}
