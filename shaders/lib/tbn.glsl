// Tangent-frame helpers. Tangents are vec4: xyz along +u, w = +-1 handedness, and the bitangent
// (along +v) is w * cross(n, t.xyz) (MikkTSpace / glTF convention, bumptool.preprocess.mesh).

// A unit vector perpendicular to n (for degenerate tangents).
vec3 any_perpendicular(vec3 n) {
    vec3 a = abs(n.x) < 0.9 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    return normalize(cross(a, n));
}

float handedness(vec4 t) {
    return t.w < 0.0 ? -1.0 : 1.0;
}

vec3 tbn_bitangent(vec3 n, vec4 t) {
    return handedness(t) * cross(n, t.xyz);
}

// Orthonormal TBN (columns T, B, N) from an interpolated normal and tangent (Gram-Schmidt).
mat3 tbn_matrix(vec3 n, vec4 t) {
    vec3 N = normalize(n);
    vec3 T = t.xyz - N * dot(N, t.xyz);
    float len = length(T);
    T = len > 1e-8 ? T / len : any_perpendicular(N);
    vec3 B = handedness(t) * cross(N, T);
    return mat3(T, B, N);
}

// Object-space tangent -> world space. A mirroring model matrix (negative determinant) flips
// the handedness so the bitangent still follows the mirrored +v direction.
vec4 model_tangent(mat4 model, vec4 t) {
    mat3 m = mat3(model);
    float mirror = determinant(m) < 0.0 ? -1.0 : 1.0;
    return vec4(m * t.xyz, handedness(t) * mirror);
}

// Blinn (1978): perturb the tangent and bitangent along the normal (P' = P + B N) and return
// the normal of the perturbed frame, n = w * cross(T', B'), which stays outward for mirrored
// UVs. slope.x, slope.y: the height rise per unit length along T and B.
vec3 blinn_perturbed_normal(mat3 tbn, float w, vec2 slope) {
    vec3 T = tbn[0] + slope.x * tbn[2];
    vec3 B = tbn[1] + slope.y * tbn[2];
    return normalize(w * cross(T, B));
}
