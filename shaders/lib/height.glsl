// Height map sampling: h in [0, 1], white = high. UVs arrive multiplied by u_repetitions, and the
// map repeats (GL_REPEAT), so the same code tiles the height u_repetitions times in u and v.
uniform sampler2D u_height_map;

float sample_height(vec2 uv) {
    return texture(u_height_map, uv).r;
}

float sample_height_grad(vec2 uv, vec2 dx, vec2 dy) {
    return textureGrad(u_height_map, uv, dx, dy).r;
}

float sample_height_lod(vec2 uv, float lod) {
    return textureLod(u_height_map, uv, lod).r;
}

// One texel in UV units.
vec2 height_texel_size() {
    return 1.0 / vec2(textureSize(u_height_map, 0));
}

// Height differences between the neighbours at +-offset: ((h(u+o) - h(u-o)) / 2, same in v),
// i.e. the rise per `offset` step (a central difference).
vec2 height_differences(vec2 uv, vec2 offset) {
    float hr = texture(u_height_map, uv + vec2(offset.x, 0.0)).r;
    float hl = texture(u_height_map, uv - vec2(offset.x, 0.0)).r;
    float hu = texture(u_height_map, uv + vec2(0.0, offset.y)).r;
    float hd = texture(u_height_map, uv - vec2(0.0, offset.y)).r;
    return 0.5 * vec2(hr - hl, hu - hd);
}

vec2 height_differences_lod(vec2 uv, vec2 offset, float lod) {
    float hr = textureLod(u_height_map, uv + vec2(offset.x, 0.0), lod).r;
    float hl = textureLod(u_height_map, uv - vec2(offset.x, 0.0), lod).r;
    float hu = textureLod(u_height_map, uv + vec2(0.0, offset.y), lod).r;
    float hd = textureLod(u_height_map, uv - vec2(0.0, offset.y), lod).r;
    return 0.5 * vec2(hr - hl, hu - hd);
}

// dh/du, dh/dv per unit of (repeated) UV.
vec2 height_gradient(vec2 uv) {
    vec2 texel = height_texel_size();
    return height_differences(uv, texel) / texel;
}

// Bilinear height at mip level 0 from texelFetch, with repeat wrapping: the same value for the
// same UV in every invocation and stage (some implementations - llvmpipe - do not honour an
// explicit LOD bit-exactly outside fragment shaders). For watertight displacement.
float sample_height_exact(vec2 uv) {
    ivec2 size = textureSize(u_height_map, 0);
    vec2 texel = uv * vec2(size) - 0.5;
    vec2 f = fract(texel);
    ivec2 i0 = ivec2(floor(texel));
    ivec2 a = ((i0 % size) + size) % size;
    ivec2 b = (((i0 + 1) % size) + size) % size;
    float h00 = texelFetch(u_height_map, ivec2(a.x, a.y), 0).r;
    float h10 = texelFetch(u_height_map, ivec2(b.x, a.y), 0).r;
    float h01 = texelFetch(u_height_map, ivec2(a.x, b.y), 0).r;
    float h11 = texelFetch(u_height_map, ivec2(b.x, b.y), 0).r;
    return mix(mix(h00, h10, f.x), mix(h01, h11, f.x), f.y);
}
