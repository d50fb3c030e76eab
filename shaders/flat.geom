#version 330 core
// Flat shading, geometry path: the lighting equation once per face, at the point and with
// the normal app/geometry/faces.py gives it: the triangle's centroid and normal
// N = normalize((v1 - v0) x (v2 - v0)), or where two coplanar triangles split one quad,
// the quad's area-weighted centroid and their normal (the flat layout's rule, so both
// flat paths draw the same image). The CPU chose the pairs: the adjacency indices put the
// partner's far corner across the shared edge and the edge's own start across the others.
layout(triangles_adjacency) in;
layout(triangle_strip, max_vertices = 3) out;

#include "lighting.glsl"

uniform float u_winding;  // -1 for mirroring transforms (det < 0), else 1

in vec3 v_position[];  // 0, 2, 4: the face's corners; 1, 3, 5: across its edges
flat out vec3 g_color;
#ifdef DIAGNOSTIC
flat out vec3 g_position;
flat out vec3 g_normal;
flat out int g_face;
#endif

void main() {
    vec3 p0 = v_position[0], p1 = v_position[2], p2 = v_position[4];
    vec3 n = cross(p1 - p0, p2 - p0);  // twice the area, along the normal
    vec3 center = (p0 + p1 + p2) / 3.0;
    for (int k = 0; k < 3; ++k) {
        vec3 a = v_position[2 * k], b = v_position[(2 * k + 2) % 6], q = v_position[2 * k + 1];
        if (q != a) {  // the quad partner (b, a, q): weigh both centroids by area
            vec3 m = cross(a - b, q - b);
            float wa = length(n), wb = length(m);
            center = (wa * center + wb * (a + b + q) / 3.0) / max(wa + wb, FLOAT32_MIN_NORMAL);
            n += m;
            break;
        }
    }
    vec3 N = u_winding * safe_normalize(n);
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
        gl_Position = gl_in[2 * i].gl_Position;
        EmitVertex();
    }
    EndPrimitive();
}
