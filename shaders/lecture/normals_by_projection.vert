#version 330 core
// WRONG ON PURPOSE (lecture figure 14 only): the normal also given the projection, as if
// lighting were done after it. The map the projection makes of eye space, p -> the
// normalised device coordinates (P p).xyz / (P p).w, has at p the Jacobian
// J = (P3 - ndc w^T) / w (P3: P's upper 3x3, w^T: its last row's first three entries);
// a normal pushed through it as a direction, J N, is no longer perpendicular to the
// projected surface: the projection does not keep angles, and the more so off-centre
// and under a wide field of view. P also flips z (eye space looks down -z, NDC depth
// grows into the screen), which turns every normal away from the eye; NO_Z_FLIP undoes
// that flip alone, leaving the angle distortion the slide means.
#include "transform.glsl"

out vec3 v_position;
out vec3 v_normal;

void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    gl_Position = u_mvp * vec4(in_position, 1.0);
    mat4 projection = u_mvp * inverse(u_model_view);
    vec3 ndc = gl_Position.xyz / gl_Position.w;
    vec3 w_row = vec3(projection[0][3], projection[1][3], projection[2][3]);
    mat3 J = (mat3(projection) - outerProduct(ndc, w_row)) / gl_Position.w;
#ifdef NO_Z_FLIP
    J = mat3(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0) * J;
#endif
    v_normal = J * (u_normal_matrix * object_normal());  // the mistake
}
