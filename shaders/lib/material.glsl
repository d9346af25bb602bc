// Diffuse and normal map sampling. UVs arrive already multiplied by u_repetitions.
// The base colour is the diffuse map (sRGB, decoded to linear when sampled) times the object's
// linear u_base_color_factor (glTF baseColorFactor, an MTL Kd; 1 = the map as it is).
uniform sampler2D u_diffuse_map;
uniform sampler2D u_normal_map;
uniform vec4 u_base_color_factor;

// Where the technique last sampled its base colour (for parallax: the shifted UV), and how (a
// fixed mip level when >= 0): the other material maps (lib/pbr.glsl) are sampled there too.
vec2 g_material_uv = vec2(0.0);
float g_material_lod = -1.0;
vec4 g_material_grad = vec4(0.0);  // explicit gradients (dx, dy) when g_material_lod == -2

vec3 sample_diffuse(vec2 uv) {
    g_material_uv = uv;
    g_material_lod = -1.0;
    return texture(u_diffuse_map, uv).rgb * u_base_color_factor.rgb;
}

vec3 sample_diffuse_grad(vec2 uv, vec2 dx, vec2 dy) {
    g_material_uv = uv;
    g_material_lod = -2.0;
    g_material_grad = vec4(dx, dy);
    return textureGrad(u_diffuse_map, uv, dx, dy).rgb * u_base_color_factor.rgb;
}

vec3 sample_diffuse_lod(vec2 uv, float lod) {
    g_material_uv = uv;
    g_material_lod = max(lod, 0.0);
    return textureLod(u_diffuse_map, uv, lod).rgb * u_base_color_factor.rgb;
}

// Another material map sampled where and as the base colour was (see g_material_uv); a fixed
// mip level is moved by the maps' size ratio.
vec4 sample_material_map(sampler2D map) {
    if (g_material_lod == -1.0) return texture(map, g_material_uv);
    if (g_material_lod == -2.0) return textureGrad(map, g_material_uv, g_material_grad.xy, g_material_grad.zw);
    vec2 ratio = vec2(textureSize(map, 0)) / vec2(textureSize(u_diffuse_map, 0));
    return textureLod(map, g_material_uv, max(g_material_lod + log2(max(ratio.x, ratio.y)), 0.0));
}

// A tangent-space normal map texel (OpenGL convention, green = +v) decoded from [0,1] to
// [-1,1]; strength scales the slope (x, y) before renormalising. (DirectX maps are flipped and
// two-channel maps get z when loaded: bumptool.render.assets.load_normal.)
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
