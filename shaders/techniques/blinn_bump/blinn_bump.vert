#version 410 core
// blinn_bump: the standard vertex stage; the world-space tangent and normal go to the fragment.
#include "lib/vertex.glsl"

void main() {
    surface_vertex();
}
