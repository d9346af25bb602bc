// The fragment side of lib/tangent_vertex.glsl.
#include "fragment.glsl"
#include "lights.glsl"

in vec3 v_view_ts;
in vec3 v_light_ts[MAX_LIGHTS];
