// Host-set transforms, shared by every stage. Technique authors: see docs in bumptool/render/renderer.py.
#ifndef MAX_LIGHTS
#define MAX_LIGHTS 8
#endif

uniform mat4 u_model;          // object -> world
uniform mat4 u_view;           // world -> camera
uniform mat4 u_projection;     // camera -> clip
uniform mat3 u_normal_matrix;  // inverse transpose of mat3(u_model)
uniform vec3 u_camera_pos;     // world-space eye position
uniform vec2 u_repetitions;    // texture repetitions in u and v (applied in lib/vertex.glsl)
