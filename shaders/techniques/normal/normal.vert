#version 410 core
// normal: TBN from the model-transformed normal, tangent and bitangent (w honoured); the light
// and view vectors leave this stage in tangent space (the report's tangent.vert).
#include "lib/tangent_vertex.glsl"

void main() {
    tangent_vertex();
}
