#version 330 core
// Gouraud from eye-space vertices the CPU prepared (app/render/clip.py, for views the
// float32 pipeline cannot carry): the colours were lit by gouraud.vert at the mesh's
// own vertices (captured by transform feedback) and interpolated to any vertex the
// CPU clipping made, so nothing is relit here. gouraud.frag draws them as usual.
uniform mat4 u_mvp;  // the projection alone: positions are already in eye space

in vec3 in_position;  // eye space
in vec3 in_front;
in vec3 in_back;
out vec3 v_front;
out vec3 v_back;
#ifdef DIAGNOSTIC
in vec3 in_normal;    // eye space, unit at the mesh's vertices (as gouraud.vert's N)
out vec3 v_position;
out vec3 v_normal;
#endif

void main() {
    v_front = in_front;
    v_back = in_back;
#ifdef DIAGNOSTIC
    v_position = in_position;
    v_normal = in_normal;
#endif
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
