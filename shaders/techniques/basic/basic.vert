#version 410 core
// basic: the host's standard vertex stage (world-space normal, light and view handled per fragment).
#include "lib/vertex.glsl"

void main() {
    surface_vertex();
}
