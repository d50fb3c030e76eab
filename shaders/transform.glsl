// Per-object transforms, composed on the CPU in float64 (app/scene/frame.py).
uniform mat4 u_mvp;            // projection * view * model
uniform mat4 u_model_view;     // view * model
uniform mat3 u_normal_matrix;  // inverse transpose of model_view's upper 3x3 (up to scale)

in vec3 in_position;
#include "normal_encoding.glsl"
