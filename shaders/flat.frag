#version 330 core
// Flat shading: every pixel of a face gets the face's colour.
flat in vec3 g_color;
#ifdef DIAGNOSTIC
flat in vec3 g_position;
flat in vec3 g_normal;
flat in int g_face;
#endif

#include "outputs.glsl"

void main() {
    f_color = vec4(g_color, 1.0);
#ifdef DIAGNOSTIC
    f_position = vec4(g_position, 1.0);
    f_normal = vec4(g_normal, float(g_face));
#endif
}
