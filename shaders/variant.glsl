// What a shading program models: the scene-structure switches that
// app/render/variants.py writes as #defines right after #version.
//
// A specialised program gets them as constants, so the GLSL compiler drops
// every loop, branch and uniform the scene does not need. The uber program
// (UBER defined) reads the same switches from uniforms at run time. Either way
// lighting.glsl's code is the same: the switches below are the only difference.
//
//   NUM_DIR_LIGHTS, NUM_POINT_LIGHTS, NUM_SPOT_LIGHTS
//                     lights of each type; uploaded into u_lights grouped in that order
//   USE_ATTENUATION   1: some point or spot light is attenuated (0: f_att = 1 for all)
//   USE_SPECULAR      1: some ks * Is is non-zero (0: the specular term is 0 everywhere)
//   TWO_SIDED         1: back faces are lit with -N
//
// A file compiled with none of them (a GLSL linter, an old caller) gets UBER.

#ifndef MAX_LIGHTS
#define MAX_LIGHTS 16
#endif

#if !defined(UBER) && !defined(NUM_DIR_LIGHTS)
#define UBER 1
#endif

#ifdef UBER
uniform int u_num_lights;
uniform bool u_use_attenuation;
uniform bool u_use_specular;
uniform bool u_two_sided;
#define ATTENUATED u_use_attenuation
#define SPECULAR u_use_specular
#define BACK_FACES_LIT u_two_sided
#else
#define NUM_LIGHTS (NUM_DIR_LIGHTS + NUM_POINT_LIGHTS + NUM_SPOT_LIGHTS)
#define ATTENUATED (USE_ATTENUATION != 0)
#define SPECULAR (USE_SPECULAR != 0)
#define BACK_FACES_LIT (TWO_SIDED != 0)
#endif
