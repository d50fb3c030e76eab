// Per-object transforms, composed on the CPU in float64 (app/scene/frame.py).
uniform mat4 u_mvp;            // projection * view * model
uniform mat4 u_model_view;     // view * model
uniform mat3 u_normal_matrix;  // inverse transpose of model_view's upper 3x3 (up to scale)

in vec3 in_position;
// The depth pre-pass (depth.vert) computes gl_Position by the same expression: invariant in
// both, the two agree bit for bit, so the shading pass's equal depth test is exact.
invariant gl_Position;
#include "normal_encoding.glsl"
