#version 330 core
// Vertex normals: one line per vertex, from the vertex along its normal.
layout(points) in;
layout(line_strip, max_vertices = 2) out;

uniform mat4 u_projection;
uniform float u_length;      // eye-space units
uniform float u_depth_bias;

in vec3 v_position[];
in vec3 v_normal[];

void emit(vec3 p) {
    gl_Position = u_projection * vec4(p, 1.0);
    gl_Position.z -= u_depth_bias * gl_Position.w;
    EmitVertex();
}

void main() {
    emit(v_position[0]);
    emit(v_position[0] + v_normal[0] * u_length);
    EndPrimitive();
}
