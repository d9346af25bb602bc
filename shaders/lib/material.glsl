// Diffuse and normal map sampling. UVs arrive already multiplied by u_repetitions.
uniform sampler2D u_diffuse_map;
uniform sampler2D u_normal_map;

vec3 sample_diffuse(vec2 uv) {
    return texture(u_diffuse_map, uv).rgb;
}

vec3 sample_diffuse_grad(vec2 uv, vec2 dx, vec2 dy) {
    return textureGrad(u_diffuse_map, uv, dx, dy).rgb;
}

// A tangent-space normal map texel (OpenGL convention, green = +v) decoded from [0,1] to
// [-1,1]; strength scales the slope (x, y) before renormalising.
vec3 decode_normal(vec3 rgb, float strength) {
    vec3 n = rgb * 2.0 - 1.0;
    n.xy *= strength;
    return normalize(n);
}

vec3 sample_normal(vec2 uv, float strength) {
    return decode_normal(texture(u_normal_map, uv).rgb, strength);
}

vec3 sample_normal_grad(vec2 uv, vec2 dx, vec2 dy, float strength) {
    return decode_normal(textureGrad(u_normal_map, uv, dx, dy).rgb, strength);
}
