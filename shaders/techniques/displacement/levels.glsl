// Tessellation levels. Spacing is fractional_odd (displacement.tese): a level l is clamped to
// [1, 63] and covers the edge with ceil-to-odd(l) segments, two of them shortened by the
// fraction, so levels change continuously (no popping) and level 1 leaves a patch whole.
//
// Budget: with every level an odd integer n, one triangle becomes T(n) = 1.5 n^2 - 0.5
// triangles; with inner level n and outer levels o_i <= n it becomes T(n) - 3 n + sum(o_i),
// which lies in [T(n_min), T(n)] when every level is in [n_min, n]. So odd levels in
// [level_min, level_max] keep a mesh of F faces within [min_triangles, max_triangles] (as far
// as the 1..63 level range allows). Mirrored in Python by bumptool.plugins.displacement.level_range.

float tess_triangles(float n) {
    n = max(n, 1.0);
    return mod(n, 2.0) == 0.0 ? 1.5 * n * n : 1.5 * n * n - 0.5;
}

// The odd integer nearest to x (ties up).
float nearest_odd(float x) {
    return 2.0 * floor(0.5 * (x - 1.0) + 0.5) + 1.0;
}

// (level_min, level_max), both odd, for a mesh of `faces` faces and a triangle budget.
vec2 tess_level_range(float faces, float min_triangles, float max_triangles, float max_level) {
    faces = max(faces, 1.0);
    float top = max_level - 1.0 + mod(max_level, 2.0);  // the largest odd level <= max_level
    float lo = ceil(sqrt((min_triangles / faces + 0.5) / 1.5) - 1e-4);
    float hi = floor(sqrt((max_triangles / faces + 0.5) / 1.5) + 1e-4);
    lo = clamp(lo + 1.0 - mod(lo, 2.0), 1.0, top);   // up to odd
    hi = clamp(hi - 1.0 + mod(hi, 2.0), 1.0, top);   // down to odd
    return vec2(lo, max(hi, lo));
}

// Distance LOD (the report's): level_max at lod_near and closer, level_min at lod_far and
// beyond, snapped to odd integers (whole segments, as with equal spacing).
float tess_level_at(float distance_to_eye, vec2 range, float lod_near, float lod_far) {
    float t = clamp((distance_to_eye - lod_near) / max(lod_far - lod_near, 1e-6), 0.0, 1.0);
    return clamp(nearest_odd(mix(range.y, range.x, t)), range.x, range.y);
}

// Screen-space LOD: the edge's projected length in pixels over the target length. Both
// endpoints are projected (clip = view_projection x position, then the viewport); an edge with an
// endpoint near or behind the eye (w below 1 % of the edge's length) takes the projected size of
// its bounding sphere instead (diameter = the edge, centre = its midpoint), an upper bound that
// needs no clipping. Computed from the two endpoints alone, so both patches sharing the edge agree.
float tess_level_screen(vec3 a, vec3 b, mat4 view_projection, vec2 viewport, float target_px, vec2 range) {
    vec4 ca = view_projection * vec4(a, 1.0);
    vec4 cb = view_projection * vec4(b, 1.0);
    float len = distance(a, b);
    float pixels;
    if (min(ca.w, cb.w) > 0.01 * len) {
        pixels = length((ca.xy / ca.w - cb.xy / cb.w) * 0.5 * viewport);
    } else {
        float d = max(0.5 * (ca.w + cb.w), 1e-6);  // the midpoint's depth
        // projection[1][1] = the clip-space scale at depth 1: view_projection's y row
        pixels = len * 0.5 * viewport.y * length(vec3(view_projection[0][1], view_projection[1][1], view_projection[2][1])) / d;
    }
    return clamp(pixels / max(target_px, 0.01), range.x, range.y);
}
