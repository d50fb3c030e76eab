#version 330 core
// Gouraud shading: the lighting equation per vertex, colour interpolated.
#include "transform.glsl"
#include "lighting.glsl"

out vec3 v_front;     // colour lit with N (clamped per vertex, as OpenGL does)
out vec3 v_back;      // colour lit with -N, for back faces when two-sided
#ifdef DIAGNOSTIC
out vec3 v_position;  // eye space, for the float targets only
out vec3 v_normal;
#endif

void main() {
    vec3 P = (u_model_view * vec4(in_position, 1.0)).xyz;
    vec3 N = normalize_normal(u_normal_matrix * object_normal());
    v_front = shade(P, N);
    v_back = BACK_FACES_LIT ? shade(P, -N) : v_front;  // one evaluation when one-sided
#ifdef DIAGNOSTIC
    v_position = P;
    v_normal = N;
#endif
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
