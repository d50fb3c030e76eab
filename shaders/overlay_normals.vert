#version 330 core
// Normals overlay, stage 1: position and normal to eye space; the geometry
// shader turns each vertex (or face) into a short line.
uniform mat4 u_model_view;
uniform mat3 u_normal_matrix;

in vec3 in_position;
in vec3 in_normal;

out vec3 v_position;  // eye space
out vec3 v_normal;    // eye space, unit (zero stays zero)

void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    vec3 n = u_normal_matrix * in_normal;
    float len2 = dot(n, n);
    v_normal = len2 > 0.0 ? n * inversesqrt(len2) : vec3(0.0);
}
