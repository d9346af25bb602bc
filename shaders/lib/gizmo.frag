#version 410 core
uniform vec3 u_gizmo_color;
out vec4 f_color;

void main() {
    f_color = vec4(u_gizmo_color, 1.0);
}
