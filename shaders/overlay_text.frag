#version 330 core
// HUD text: an RGBA image drawn by Pillow, blended over the view.
uniform sampler2D u_texture;

in vec2 v_uv;
layout(location = 0) out vec4 f_color;

void main() {
    f_color = texture(u_texture, v_uv);
}
