#version 330 core
// Phong shading, stage 1: eye-space position and normal, to be interpolated.
#include "transform.glsl"

out vec3 v_position;
out vec3 v_normal;

void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    v_normal = u_normal_matrix * object_normal();
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
