#version 330 core
// Flat shading: the lighting equation once per face, with the face normal
// N = normalize((v1 - v0) x (v2 - v0)) at the face center.
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;

#include "lighting.glsl"

uniform float u_winding;  // -1 for mirroring transforms (det < 0), else 1

in vec3 v_position[];
flat out vec3 g_color;
#ifdef DIAGNOSTIC
flat out vec3 g_position;
flat out vec3 g_normal;
flat out int g_face;
#endif

void main() {
    vec3 p0 = v_position[0], p1 = v_position[1], p2 = v_position[2];
    vec3 N = u_winding * safe_normalize(cross(p1 - p0, p2 - p0));
    vec3 center = (p0 + p1 + p2) / 3.0;
    // Seen from its back (the eye is at the origin): two-sided lighting uses -N.
    if (BACK_FACES_LIT && dot(N, -center) < 0.0) N = -N;
    vec3 colour = shade(center, N);
    for (int i = 0; i < 3; ++i) {
        g_color = colour;
#ifdef DIAGNOSTIC
        g_position = center;
        g_normal = N;
        g_face = gl_PrimitiveIDIn;
#endif
        gl_Position = gl_in[i].gl_Position;
        EmitVertex();
    }
    EndPrimitive();
}
