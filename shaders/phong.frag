#version 330 core
// Phong shading: the interpolated normal renormalised, the equation per fragment.
in vec3 v_position;
in vec3 v_normal;

uniform bool u_two_sided;

#include "lighting.glsl"
#include "outputs.glsl"

void main() {
    vec3 N = safe_normalize(v_normal);
    if (u_two_sided && !gl_FrontFacing) N = -N;
    f_color = vec4(shade(v_position, N), 1.0);
    f_position = vec4(v_position, 1.0);
    f_normal = vec4(N, 0.0);
}
