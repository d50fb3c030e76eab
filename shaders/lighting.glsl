// The scene contract's lighting equation (Blinn-Phong reflectance), in eye space.
// Shared by the flat geometry shader, the Gouraud vertex shader and the Phong
// fragment shader; its float64 twin is app/lighting.py. Nothing else derives it.

#ifndef MAX_LIGHTS
#define MAX_LIGHTS 16
#endif

struct Light {
    int type;           // 0 directional, 1 point, 2 spot
    vec3 position;      // eye space (point, spot)
    vec3 direction;     // eye space, unit: where a directional light travels, or a spot's axis
    vec3 ambient;       // Ia
    vec3 diffuse;       // Id
    vec3 specular;      // Is
    vec3 attenuation;   // c1, c2, c3
    float cutoff;       // spot cone half-angle, radians
    float beam_width;   // spot full-intensity half-angle, radians
};

struct Material {
    vec3 ambient;       // ka
    vec3 diffuse;       // kd
    vec3 specular;      // ks
    vec3 emission;      // ke
    float shininess;    // n
};

uniform Light u_lights[MAX_LIGHTS];
uniform int u_num_lights;
uniform Material u_material;

// normalize() of the zero vector is undefined in GLSL: give zero instead.
vec3 safe_normalize(vec3 v) {
    float len2 = dot(v, v);
    return len2 > 0.0 ? v * inversesqrt(len2) : vec3(0.0);
}

// f_att = 1 / max(c1 + c2 d + c3 d^2, 1): the lecture's min(1/(...), 1), finite at c = 0.
float attenuation(vec3 c, float d) {
    return 1.0 / max(c.x + c.y * d + c.z * d * d, 1.0);
}

// X3D SpotLight: 0 outside the cone, 1 inside the beam, a linear ramp in angle between.
float spot_factor(float alpha, float cutoff, float beam_width) {
    if (alpha >= cutoff) return 0.0;
    if (alpha <= beam_width) return 1.0;
    return (cutoff - alpha) / (cutoff - beam_width);
}

// S = max(N.H, 0)^n where N.L > 0, else 0; 0^0 = 1 (pow(0, 0) is undefined in GLSL).
float specular_factor(float n_dot_h, float n_dot_l, float n) {
    if (n_dot_l <= 0.0) return 0.0;
    if (n == 0.0) return 1.0;
    float base = max(n_dot_h, 0.0);
    return base > 0.0 ? pow(base, n) : 0.0;
}

vec3 light_term(Light light, vec3 P, vec3 N, vec3 V) {
    vec3 L;
    float factor = 1.0;
    if (light.type == 0) {
        L = -light.direction;
    } else {
        vec3 to_light = light.position - P;
        L = safe_normalize(to_light);
        factor = attenuation(light.attenuation, length(to_light));
    }
    if (light.type == 2) {
        float alpha = acos(clamp(dot(-L, light.direction), -1.0, 1.0));
        factor *= spot_factor(alpha, light.cutoff, light.beam_width);
    }
    vec3 H = safe_normalize(L + V);
    float n_dot_l = dot(N, L);
    // ambient
    vec3 ambient = light.ambient * u_material.ambient;
    // diffuse
    vec3 diffuse = light.diffuse * u_material.diffuse * max(n_dot_l, 0.0);
    // specular
    vec3 specular = light.specular * u_material.specular
                  * specular_factor(dot(N, H), n_dot_l, u_material.shininess);
    return factor * (ambient + diffuse + specular);
}

// Colour at eye-space point P with unit normal N; the eye is at the origin.
vec3 shade(vec3 P, vec3 N) {
    vec3 V = safe_normalize(-P);
    vec3 colour = u_material.emission;
    for (int i = 0; i < u_num_lights; ++i) {
        colour += light_term(u_lights[i], P, N, V);
    }
    return clamp(colour, 0.0, 1.0);
}
