#version 330 core
// WRONG ON PURPOSE (lecture figure 14 only): the normal also given the projection,
// as if lighting were done after it. The projection does not keep angles, so the
// normal no longer is one; the slide: normals get the model-view, not the projection.
#include "transform.glsl"

out vec3 v_position;
out vec3 v_normal;

void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    mat4 projection = u_mvp * inverse(u_model_view);
    v_normal = mat3(projection) * (u_normal_matrix * object_normal());  // the mistake
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
