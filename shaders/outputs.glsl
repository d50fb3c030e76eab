// Render targets: colour; the DIAGNOSTIC variant (app/render/variants.py), which only
// tests and benchmarks ask for, adds the eye-space position and normal the equation
// was evaluated with, so an image's program computes and writes nothing it discards.
layout(location = 0) out vec4 f_color;
#ifdef DIAGNOSTIC
layout(location = 1) out vec4 f_position;  // xyz eye space, w = 1 where covered
layout(location = 2) out vec4 f_normal;    // xyz unit normal used, w = face index (flat only)
#endif
