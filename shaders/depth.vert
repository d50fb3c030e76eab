#version 330 core
// Depth only: the pre-pass (shade each visible pixel once) and the visible-sample count.
// gl_Position is the shading programs' own expression, invariant in both (transform.glsl),
// so an equal depth test against what this writes passes exactly where they are nearest.
uniform mat4 u_mvp;  // projection * view * model, as transform.glsl's
in vec3 in_position;
invariant gl_Position;

void main() {
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
