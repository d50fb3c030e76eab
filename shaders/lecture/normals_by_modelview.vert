#version 330 core
// WRONG ON PURPOSE (lecture figure 15 only): the normal transformed by the model-view
// matrix itself instead of its inverse transpose. Right for rotations and uniform
// scales; under a non-uniform scale the normal leaves the surface's perpendicular.
#include "transform.glsl"

out vec3 v_position;
out vec3 v_normal;

void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    v_normal = mat3(u_model_view) * object_normal();  // the mistake: not u_normal_matrix
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
