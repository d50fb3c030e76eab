// Render targets: colour, plus the eye-space position and normal the equation
// was evaluated with (float targets, read back by tests and benchmarks).
layout(location = 0) out vec4 f_color;
layout(location = 1) out vec4 f_position;  // xyz eye space, w = 1 where covered
layout(location = 2) out vec4 f_normal;    // xyz unit normal used, w = face index (flat only)
