#version 330 core
// Depth only: colour writes are masked off; the fragment stage does nothing.
layout(location = 0) out vec4 f_color;

void main() {
    f_color = vec4(0.0);
}
