// Tessellation-level budget: with equal spacing and every level n, one triangle becomes
// T(n) = 1.5 n^2 (n even) or 1.5 n^2 - 0.5 (n odd) triangles; with inner level n and outer
// levels o_i <= n it becomes T(n) - 3 n + sum(o_i), which lies in [T(n_min), T(n)] when every
// level is in [n_min, n]. So levels in [level_min, level_max] keep a mesh of F faces within
// [min_triangles, max_triangles] (as far as the 1..64 level range allows).
// Mirrored in Python by bumptool.plugins.displacement.level_range.

float tess_triangles(float n) {
    n = max(n, 1.0);
    return mod(n, 2.0) == 0.0 ? 1.5 * n * n : 1.5 * n * n - 0.5;
}

// (level_min, level_max) for a mesh of `faces` faces and a triangle budget.
vec2 tess_level_range(float faces, float min_triangles, float max_triangles, float max_level) {
    faces = max(faces, 1.0);
    float lo = ceil(sqrt((min_triangles / faces + 0.5) / 1.5) - 1e-4);
    float hi = floor(sqrt((max_triangles / faces) / 1.5) + 1e-4);
    lo = clamp(lo, 1.0, max_level);
    hi = clamp(hi, 1.0, max_level);
    return vec2(lo, max(hi, lo));
}

// The level for a distance: level_max at lod_near and closer, level_min at lod_far and beyond.
float tess_level_at(float distance_to_eye, vec2 range, float lod_near, float lod_far) {
    float t = clamp((distance_to_eye - lod_near) / max(lod_far - lod_near, 1e-6), 0.0, 1.0);
    return floor(mix(range.y, range.x, t) + 0.5);
}
