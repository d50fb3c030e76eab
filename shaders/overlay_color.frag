#version 330 core
// One colour for overlay lines (wireframe, normals).
uniform vec4 u_color;

layout(location = 0) out vec4 f_color;

void main() {
    f_color = u_color;
}
