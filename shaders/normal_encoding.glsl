// The vertex normal attribute, in the storage app/geometry/normal_encoding.py chose
// (NORMAL_ENCODING, written by app/render/variants.py; that file's numpy `decode`
// mirrors the decoders below):
//   0 float32, 1 half float: GL converts, the attribute is a vec3
//   2 packed 10-10-10-2 snorm in a uint (moderngl has no GL_INT_2_10_10_10_REV format)
//   3 octahedral, 2 x int16 snorm arriving unnormalised (moderngl has no snorm16 format)

#ifndef NORMAL_ENCODING
#define NORMAL_ENCODING 0
#endif

#if NORMAL_ENCODING == 2
in uint in_normal;

// Three 10-bit two's-complement fields at bits 0, 10, 20: shift each to the top,
// then an arithmetic shift back sign-extends it.
vec3 object_normal() {
    int bits = int(in_normal);
    ivec3 q = ivec3(bits << 22, bits << 12, bits << 2) >> 22;
    return normalize(max(vec3(q) / 511.0, -1.0));
}
#elif NORMAL_ENCODING == 3
in vec2 in_normal;

// Octahedral unfold (Meyer et al. 2010): the lower hemisphere sits in the corners.
vec3 object_normal() {
    vec2 e = max(in_normal / 32767.0, -1.0);
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) {
        vec2 sign_not_zero = vec2(n.x >= 0.0 ? 1.0 : -1.0, n.y >= 0.0 ? 1.0 : -1.0);
        n.xy = (1.0 - abs(n.yx)) * sign_not_zero;
    }
    return normalize(n);
}
#else
in vec3 in_normal;

vec3 object_normal() {
    return in_normal;
}
#endif
