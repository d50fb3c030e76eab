// The scene contract's lighting equation (Blinn-Phong reflectance), in eye space.
// Shared by the flat geometry shader, the Gouraud vertex shader and the Phong
// fragment shader; its float64 twin is app/reference/lighting.py. Nothing else derives it.
//
// One copy serves every program: variant.glsl turns the scene's structure into
// constants (specialised programs) or uniforms (the uber program), and the
// branches below test those, so a specialised program keeps only what its
// scene uses.

#include "variant.glsl"

// Light.type codes, as app/scene/frame.py's LIGHT_CODES.
const int DIRECTIONAL = 0;
const int POINT = 1;
const int SPOT = 2;

struct Light {
    int type;           // 0 directional, 1 point, 2 spot (read by the uber program only)
    vec3 position;      // eye space (point, spot)
    vec3 direction;     // eye space, unit: where a directional light travels, or a spot's axis
    vec3 attenuation;   // c1, c2, c3
    float cutoff;       // spot cone half-angle, radians
    float beam_width;   // spot full-intensity half-angle, radians
};

// One light's colours times the material's, multiplied per frame in float64 on the CPU
// (app/scene/frame.py light_products): they depend on no point.
struct Products {
    vec3 ambient;       // Ia·ka (0 for directional lights: in u_base)
    vec3 diffuse;       // Id·kd
    vec3 specular;      // Is·ks
};

// Directional lights first, then point, then spot (app/render/variants.py group_lights).
#ifdef UBER
uniform Light u_lights[MAX_LIGHTS];
uniform Products u_products[MAX_LIGHTS];
#elif NUM_LIGHTS > 0
uniform Light u_lights[NUM_LIGHTS];
uniform Products u_products[NUM_LIGHTS];
#endif
uniform vec3 u_base;       // ke + the directional lights' Ia·ka (their f_att·f_spot is 1)
uniform float u_shininess; // n

// Smallest normal float32. GPUs may flush anything smaller to zero (llvmpipe does),
// so the guards below treat magnitudes under it as zero, as app/reference/lighting.py does.
const float FLOAT32_MIN_NORMAL = 1.17549435e-38;

// normalize() of the zero vector is undefined in GLSL: give zero instead.
vec3 safe_normalize(vec3 v) {
    // Divide by the largest |component| first: dot(v, v) then lies in [1, 3], so a
    // vector of length 1e-20 (whose square flushes to 0) or 1e20 (whose square
    // overflows) still normalises. Zero (or below FLOAT32_MIN_NORMAL) gives zero;
    // infinite components give the direction of the infinite part.
    vec3 a = abs(v);
    float m = max(max(a.x, a.y), a.z);
    if (!(m >= FLOAT32_MIN_NORMAL)) return vec3(0.0);
    vec3 u = isinf(m) ? vec3(isinf(a.x) ? sign(v.x) : 0.0, isinf(a.y) ? sign(v.y) : 0.0,
                             isinf(a.z) ? sign(v.z) : 0.0)
                      : v / m;
    return u * inversesqrt(dot(u, u));
}

// safe_normalize for a v the CPU proved 0 or of a length in [1e-14, 1e18] this frame
// (app/render/variants.py fast_normalizations): there dot(v, v) neither flushes nor
// overflows, so this equals safe_normalize to float32 rounding, without its branches.
vec3 fast_normalize(vec3 v) {
    return v * inversesqrt(max(dot(v, v), FLOAT32_MIN_NORMAL));
}

// The view vector's and the normal's normalisation: the fast form where the program key
// says it was proved in range (FAST_VIEW, FAST_NORMAL), else the safe one.
#ifdef FAST_VIEW
#define normalize_view fast_normalize
#else
#define normalize_view safe_normalize
#endif
#ifdef FAST_NORMAL
#define normalize_normal fast_normalize
#else
#define normalize_normal safe_normalize
#endif

// f_att = 1 / max(c1 + c2 d + c3 d^2, 1): the lecture's min(1/(...), 1), finite at c = 0.
float attenuation(vec3 c, float d) {
    // A term whose coefficient or distance is 0 is skipped, not multiplied out:
    // d overflows to inf for lights ~1e19 away and 0 * inf is NaN. An infinite
    // sum (huge c, or d * d overflowing) gives 1 / inf = 0.
    float q = c.x;
    if (d > 0.0) {
        if (c.y > 0.0) q += c.y * d;
        if (c.z > 0.0) q += c.z * d * d;
    }
    return 1.0 / max(q, 1.0);
}

// X3D SpotLight: 0 outside the cone, 1 inside the beam, a linear ramp in angle between.
float spot_factor(float alpha, float cutoff, float beam_width) {
    // beam_width >= cutoff: a hard-edged cone. The ramp is reached only when
    // beam_width < alpha < cutoff, so its width is > 0; clamped against rounding.
    if (!(alpha < cutoff)) return 0.0;
    if (alpha <= beam_width) return 1.0;
    return clamp((cutoff - alpha) / (cutoff - beam_width), 0.0, 1.0);
}

// Where 1 - N.H reaches this, N.H is far enough from 1 for log(N.H) to be accurate.
const float FAR_FROM_ONE = 0.0625;

// log(1 - x) for 0 < x < FAR_FROM_ONE, to float32 rounding: -2 atanh(t) with t = x / (2 - x)
// < 1/31, whose series is exact to float32 after t^5. No 1 - x is formed: it would round.
float log_one_minus(float x) {
    float r = 1.0 / (2.0 - x);
    float t2 = (x * r) * (x * r);
    // -(x * 2r) rather than -2t: t can flush to 0 (a denormal) where x does not
    return -(x * (2.0 * r)) * (1.0 + t2 * (1.0 / 3.0 + t2 * 0.2));
}

// S = max(N.H, 0)^n where N.L > 0, else 0; 0^0 = 1 (pow(0, 0) is undefined in GLSL).
// x = 1 - N.H, passed as |N - H|^2 / 2 (equal for unit N, H, and without cancellation):
// pow(N.H, n) near N.H = 1 amplified N.H's float32 rounding by n (1 % at n = 1e5), while
// exp(n log(1 - x)) only carries x's relative error, ~1e-7, into the exponent.
float specular_factor(float n_dot_h, float n_dot_l, float n, float x) {
    if (!(n_dot_l > 0.0)) return 0.0;
    if (n == 0.0) return 1.0;               // x^0 = 1 for every x, 0^0 included
    // N.H can round just below 0; H = 0 (L = -V) gives 0 too.
    if (!(n_dot_h >= FLOAT32_MIN_NORMAL)) return 0.0;  // 0^n = 0 for n > 0
    if (!(x >= FLOAT32_MIN_NORMAL)) return 1.0;        // N = H: 1^n = 1, even for n = inf
    // log(N.H) < 0: from x near 1, from N.H (clamped below 1 against rounding) farther away
    float log_base = x < FAR_FROM_ONE ? log_one_minus(x) : log(min(n_dot_h, 1.0 - FAR_FROM_ONE));
    return exp(n * log_base);               // underflows to 0 at huge n
}

// The specular factor light_term calls. Only the lecture's demonstration programs
// (shaders/lecture/) name another, to show what a student's naive formula does;
// every program of the renderer gets the one above.
#ifndef SPECULAR_FACTOR
#define SPECULAR_FACTOR specular_factor
#endif

// One light's contribution. `type` is a constant in specialised programs (the
// compiler keeps only that type's code) and light.type in the uber program.
vec3 light_term(Light light, Products k, int type, vec3 P, vec3 N, vec3 V) {
    vec3 L;
    float factor = 1.0;
    if (type == DIRECTIONAL) {
        L = -light.direction;
    } else {
        vec3 to_light = light.position - P;
        L = safe_normalize(to_light);
        // Unattenuated (c = (c1 <= 1, 0, 0)) gives exactly 1: skipped then.
        if (ATTENUATED) factor = attenuation(light.attenuation, length(to_light));
    }
    if (type == SPOT) {
        // alpha = atan(|-L x axis|, -L . axis): exact to float32 rounding at every angle and
        // blind to the lengths of L and of the float32-rounded axis. acos(-L . axis) is not:
        // its argument rounds near 1, so every alpha below ~3e-4 rad read as 0 (a cone of
        // 0.001 degrees lit a disc of 0.02). -L . axis <= 0 (alpha >= 90 degrees, or L = 0
        // for a light at the point) is outside every cone: atan(0, 0) is never formed.
        float c = dot(-L, light.direction);
        factor *= c > 0.0 ? spot_factor(atan(length(cross(-L, light.direction)), c),
                                        light.cutoff, light.beam_width)
                          : 0.0;
    }
    float n_dot_l = dot(N, L);
    // ambient (a directional light's is in u_base), diffuse
    vec3 colour = type == DIRECTIONAL ? vec3(0.0) : k.ambient;
    colour += k.diffuse * max(n_dot_l, 0.0);
    // specular (ks * Is = 0 for every light makes it 0: skipped then)
    if (SPECULAR) {
        vec3 H = safe_normalize(L + V);
        vec3 d = N - H;
        colour += k.specular * SPECULAR_FACTOR(dot(N, H), n_dot_l, u_shininess, 0.5 * dot(d, d));
    }
    return factor * colour;
}

// Colour at eye-space point P with unit normal N; the eye is at the origin.
vec3 shade(vec3 P, vec3 N) {
    vec3 V = normalize_view(-P);
    vec3 colour = u_base;
#ifdef UBER
    for (int i = 0; i < u_num_lights; ++i) {
        colour += light_term(u_lights[i], u_products[i], u_lights[i].type, P, N, V);
    }
#else
    // Constant bounds: the compiler unrolls each loop over its own type.
#if NUM_DIR_LIGHTS > 0
    for (int i = 0; i < NUM_DIR_LIGHTS; ++i) {
        colour += light_term(u_lights[i], u_products[i], DIRECTIONAL, P, N, V);
    }
#endif
#if NUM_POINT_LIGHTS > 0
    for (int i = NUM_DIR_LIGHTS; i < NUM_DIR_LIGHTS + NUM_POINT_LIGHTS; ++i) {
        colour += light_term(u_lights[i], u_products[i], POINT, P, N, V);
    }
#endif
#if NUM_SPOT_LIGHTS > 0
    for (int i = NUM_DIR_LIGHTS + NUM_POINT_LIGHTS; i < NUM_LIGHTS; ++i) {
        colour += light_term(u_lights[i], u_products[i], SPOT, P, N, V);
    }
#endif
#endif
    return clamp(colour, 0.0, 1.0);
}
