#version 330 core
// WRONG ON PURPOSE (lecture figure 11 only, never the renderer's): Phong shading as a
// student's first try writes it, the interpolated normal used as it comes (no normalize)
// in the naive pow(max(N.H, 0), n) (lecture/naive_specular.glsl). Between the vertices
// the interpolated unit normals are shorter than 1, so N.L and N.H shrink: the middle of
// each face comes out darker and the highlight dim and faceted.
in vec3 v_position;
in vec3 v_normal;

#include "lecture/naive_specular.glsl"
#define SPECULAR_FACTOR naive_specular_factor
#include "lighting.glsl"
#include "outputs.glsl"

void main() {
    vec3 N = v_normal;  // the mistake: no normalize_normal(v_normal)
    if (BACK_FACES_LIT && !gl_FrontFacing) N = -N;
    f_color = vec4(shade(v_position, N), 1.0);
#ifdef DIAGNOSTIC
    f_position = vec4(v_position, 1.0);
    f_normal = vec4(N, 0.0);
#endif
}
