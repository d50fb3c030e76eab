#version 330 core
// Gouraud shading: the interpolated vertex colour, front or back.
in vec3 v_front;
in vec3 v_back;
#ifdef DIAGNOSTIC
in vec3 v_position;
in vec3 v_normal;
#endif

#include "outputs.glsl"

void main() {
    f_color = vec4(gl_FrontFacing ? v_front : v_back, 1.0);
#ifdef DIAGNOSTIC
    f_position = vec4(v_position, 1.0);
    f_normal = vec4(v_normal, 0.0);
#endif
}
