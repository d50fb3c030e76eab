#version 330 core
// Wireframe overlay: the mesh's own vertices, pulled slightly towards the eye
// so the lines win the depth test against the shaded surface they lie on.
uniform mat4 u_mvp;
uniform float u_depth_bias;  // in NDC depth units, times w

in vec3 in_position;

void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
    gl_Position.z -= u_depth_bias * gl_Position.w;
}
