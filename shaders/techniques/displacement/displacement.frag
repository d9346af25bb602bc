#version 410 core
// displacement: the tessellated surface is lit with normals recomputed by Blinn's method from the
// same height map: the slope of the relief (depth D, or height_scale when set, over the world
// length per UV unit; lib/relief.glsl), so the shading follows the geometric relief.
#include "lib/fragment.glsl"
#include "lib/lights.glsl"
#include "lib/material.glsl"
#include "lib/height.glsl"
#include "lib/relief.glsl"
#include "lib/debug.glsl"

flat in vec2 v_world_per_uv;
in float v_tess_level;

uniform float u_height_scale;  // < 0: unset (the object's relief depth)

void main() {
    vec3 n_geom = normalize(v_normal);
    mat3 tbn = tbn_matrix(n_geom, v_tangent);
    vec2 slope = relief_slope(height_gradient(v_uv), v_world_per_uv, relief_depth_or(u_height_scale));
    vec3 n = blinn_perturbed_normal(tbn, handedness(v_tangent), slope);
    g_tess_level = v_tess_level / 64.0;
    vec3 albedo = sample_diffuse(v_uv);
    vec3 color = shade_world(n, n_geom, v_world_pos, albedo);
    f_color = surface_output(color, n_geom, v_tangent, n, v_uv);
}
