#version 330 core
// Phong shading: the interpolated normal renormalised, the equation per fragment.
in vec3 v_position;
in vec3 v_normal;

#include "lighting.glsl"
#include "outputs.glsl"

void main() {
    vec3 N = normalize_normal(v_normal);
    if (BACK_FACES_LIT && !gl_FrontFacing) N = -N;
    f_color = vec4(shade(v_position, N), 1.0);
#ifdef DIAGNOSTIC
    f_position = vec4(v_position, 1.0);
    f_normal = vec4(N, 0.0);
#endif
}
