// The standard vertex stage plus the TBN built from the model-transformed normal, tangent and
// bitangent (w honoured), and the view and light vectors moved into tangent space.
#include "vertex.glsl"
#include "lights.glsl"

out vec3 v_view_ts;
out vec3 v_light_ts[MAX_LIGHTS];

void tangent_vertex() {
    surface_vertex();
    mat3 to_tangent = transpose(tbn_matrix(v_normal, v_tangent));
    v_view_ts = to_tangent * (u_camera_pos - v_world_pos);
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        v_light_ts[i] = to_tangent * (u_light_position[i] - v_world_pos);
    }
}
