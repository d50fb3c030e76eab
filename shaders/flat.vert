#version 330 core
// Flat shading, stage 1. Two paths (app/render/variants.py FLAT_PATHS):
//  - face vertices (default): the mesh's flat layout (app/render/gpu_mesh.py) gives each
//    face f a vertex of its own, vertex f, its last (GL's provoking vertex), carrying the
//    face's centroid and normal; the equation runs here once per vertex, so once per
//    face, and `flat` interpolation hands the colour to the whole face. (The few
//    vertices no face owns shade a colour nobody reads.)
//  - FLAT_GEOMETRY: only transforms; flat.geom lights each face.
#include "transform.glsl"

#ifdef FLAT_GEOMETRY
out vec3 v_position;  // eye space

void main() {
    v_position = (u_model_view * vec4(in_position, 1.0)).xyz;
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
#else
#include "lighting.glsl"

in vec3 in_center;       // object space: the face's centroid
in vec3 in_face_normal;  // object space: the face's unit normal (0 for a degenerate face)
#ifdef EYE_FACE_INDEX
in float in_face;        // CPU-clipped eye-space vertices (app/render/clip.py): their face
#endif

flat out vec3 g_color;
#ifdef DIAGNOSTIC
flat out vec3 g_position;
flat out vec3 g_normal;
flat out int g_face;
#endif

void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
    vec3 center = (u_model_view * vec4(in_center, 1.0)).xyz;
    // The cofactor normal matrix maps a face normal as the eye-space cross product of
    // its edges would be, times u_winding: no winding sign is needed here.
    vec3 N = normalize_normal(u_normal_matrix * in_face_normal);
    // Seen from its back (the eye is at the origin): two-sided lighting uses -N.
    if (BACK_FACES_LIT && dot(N, -center) < 0.0) N = -N;
    g_color = shade(center, N);
#ifdef DIAGNOSTIC
    g_position = center;
    g_normal = N;
#ifdef EYE_FACE_INDEX
    g_face = int(in_face);
#else
    g_face = gl_VertexID;  // vertex f of the flat layout is face f's own
#endif
#endif
}
#endif
