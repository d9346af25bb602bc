#version 410 core
// parallax: the same tangent-space vertex stage as normal mapping.
#include "lib/tangent_vertex.glsl"

void main() {
    tangent_vertex();
}
