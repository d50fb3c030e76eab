#version 330 core
// Difference view: |current mode - Phong| per pixel as a heat map, so the
// highlights Gouraud interpolates away (and flat's facets) stand out.
// Both inputs are this viewport's size; pixels are fetched 1:1, no filtering.
uniform sampler2D u_current;
uniform sampler2D u_reference;
uniform ivec2 u_origin;  // the viewport's bottom-left in window pixels
uniform float u_gain;    // a difference of 1 / u_gain (largest channel) is full scale
uniform bool u_legend;   // draw the colour scale instead: t = v_uv.x

in vec2 v_uv;
layout(location = 0) out vec4 f_color;

// black -> blue -> red -> yellow -> white
vec3 heat(float t) {
    vec3 c0 = vec3(0.0), c1 = vec3(0.1, 0.2, 1.0), c2 = vec3(1.0, 0.1, 0.1),
         c3 = vec3(1.0, 0.9, 0.1), c4 = vec3(1.0);
    t = clamp(t, 0.0, 1.0) * 4.0;
    if (t < 1.0) return mix(c0, c1, t);
    if (t < 2.0) return mix(c1, c2, t - 1.0);
    if (t < 3.0) return mix(c2, c3, t - 2.0);
    return mix(c3, c4, t - 3.0);
}

void main() {
    if (u_legend) {
        f_color = vec4(heat(v_uv.x), 1.0);
        return;
    }
    ivec2 p = ivec2(gl_FragCoord.xy) - u_origin;
    vec3 d = abs(texelFetch(u_current, p, 0).rgb - texelFetch(u_reference, p, 0).rgb);
    f_color = vec4(heat(max(d.r, max(d.g, d.b)) * u_gain), 1.0);
}
