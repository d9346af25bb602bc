#version 410 core
#include "lib/vertex.glsl"

void main() {
    surface_vertex();
}
