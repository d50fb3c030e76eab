#version 330 core
// Flat shading, stage 1: only transforms; the face is lit once in flat.geom.
#include "transform.glsl"

out vec3 v_position;  // eye space

void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
