#version 410 core
// displacement: the standard vertex stage without projection; the tessellation stages take over.
#include "lib/vertex.glsl"

void main() {
    surface_vertex_outputs();
}
