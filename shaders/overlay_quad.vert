#version 330 core
// A screen rectangle made from gl_VertexID (no vertex buffer), drawn as a
// 4-vertex triangle strip. v_uv is (0, 0) at the rectangle's top-left because
// HUD images are uploaded top row first.
uniform vec4 u_rect;  // x0, y0, x1, y1 in normalised device coordinates

out vec2 v_uv;

void main() {
    vec2 corner = vec2(gl_VertexID & 1, gl_VertexID >> 1);  // (0,0) (1,0) (0,1) (1,1)
    v_uv = vec2(corner.x, 1.0 - corner.y);
    gl_Position = vec4(mix(u_rect.xy, u_rect.zw, corner), 0.0, 1.0);
}
