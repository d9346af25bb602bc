// The end of every lit fragment: the lighting is computed on linear values (diffuse maps are
// sRGB textures, decoded when sampled; height and normal maps are linear data), then scaled by
// the exposure, tone-mapped and encoded to sRGB here, explicitly (the framebuffer is plain RGBA8).
uniform float u_exposure;  // the scene's exposure (Lighting.exposure), a multiplier
uniform int u_tone_map;    // 1: tone_map() below; 0: clip at 1

// Identity up to TONE_KNEE, then a smooth shoulder that approaches 1 (C1 at the knee), per
// channel: mid-tones stay exact and many lights roll off instead of clipping to white.
const float TONE_KNEE = 0.6;

vec3 tone_map(vec3 x) {
    vec3 over = max(x - TONE_KNEE, 0.0);
    vec3 shoulder = TONE_KNEE + (1.0 - TONE_KNEE) * (1.0 - exp(-over / (1.0 - TONE_KNEE)));
    return mix(x, shoulder, step(TONE_KNEE, x));
}

// Linear -> sRGB transfer function (IEC 61966-2-1).
vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    vec3 low = c * 12.92;
    vec3 high = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(low, high, step(vec3(0.0031308), c));
}

// Linear lit colour -> the value written to the framebuffer.
vec3 display_encode(vec3 linear_color) {
    vec3 exposed = max(linear_color, 0.0) * u_exposure;
    return linear_to_srgb(u_tone_map != 0 ? tone_map(exposed) : exposed);
}
