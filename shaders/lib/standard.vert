#version 330 core
// GLSL 3.30 core, so a technique of any min_gl can use it (stages of different versions link).
// The host's standard vertex stage (bumptool.contract.STANDARD_VERTEX): used by every
// technique that names no vertex stage of its own. It writes every varying of the host contract
// (lib/vertex.glsl: v_world_pos, v_normal, v_tangent, v_uv; lib/tangent_vertex.glsl: v_view_ts,
// v_light_ts) and gl_Position; a fragment stage declares and reads the ones it needs (through
// lib/fragment.glsl or lib/tangent_fragment.glsl), the linker drops the rest.
#include "tangent_vertex.glsl"

void main() {
    tangent_vertex();
}
