#version 330 core
// WRONG ON PURPOSE (lecture figure 11 only, never the renderer's): Phong shading
// without renormalising the interpolated normal. Between the vertices the
// interpolated unit normals are shorter than 1, so N.L and N.H shrink and the
// middle of a large face comes out too dark. The equation is lighting.glsl's.
in vec3 v_position;
in vec3 v_normal;

#include "lighting.glsl"
#include "outputs.glsl"

void main() {
    vec3 N = v_normal;  // the mistake: no safe_normalize(v_normal)
    if (BACK_FACES_LIT && !gl_FrontFacing) N = -N;
    f_color = vec4(shade(v_position, N), 1.0);
#ifdef DIAGNOSTIC
    f_position = vec4(v_position, 1.0);
    f_normal = vec4(N, 0.0);
#endif
}
