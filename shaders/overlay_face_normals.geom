#version 330 core
// Face normals: one line per triangle, from its centre along the normal that
// flat shading uses, N = normalize((v1 - v0) x (v2 - v0)).
layout(triangles) in;
layout(line_strip, max_vertices = 2) out;

uniform mat4 u_projection;
uniform float u_length;      // eye-space units
uniform float u_depth_bias;
uniform float u_winding;     // -1 for mirroring transforms, as in flat.geom

in vec3 v_position[];
in vec3 v_normal[];

void emit(vec3 p) {
    gl_Position = u_projection * vec4(p, 1.0);
    gl_Position.z -= u_depth_bias * gl_Position.w;
    EmitVertex();
}

void main() {
    vec3 p0 = v_position[0], p1 = v_position[1], p2 = v_position[2];
    vec3 c = cross(p1 - p0, p2 - p0);
    float len2 = dot(c, c);
    if (len2 <= 0.0) return;  // degenerate: no normal to show
    vec3 centre = (p0 + p1 + p2) / 3.0;
    emit(centre);
    emit(centre + u_winding * c * inversesqrt(len2) * u_length);
    EndPrimitive();
}
