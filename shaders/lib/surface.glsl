// World length per unit of (repeated) UV along u and v: |dP/du|, |dP/dv|, from the affine map
// between the two, exact per triangle. Lets `height_scale` be a depth in world units for every
// technique (parallax in UV space, displacement in world space, Blinn's normal).

// From two world positions and UVs relative to a third (a triangle's edges).
vec2 world_per_uv_edges(vec3 dp1, vec3 dp2, vec2 duv1, vec2 duv2) {
    float det = duv1.x * duv2.y - duv1.y * duv2.x;
    if (abs(det) < 1e-20) return vec2(1.0);
    vec3 pu = (dp1 * duv2.y - dp2 * duv1.y) / det;
    vec3 pv = (dp2 * duv1.x - dp1 * duv2.x) / det;
    return max(vec2(length(pu), length(pv)), vec2(1e-8));
}
