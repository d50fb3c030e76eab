// WRONG ON PURPOSE (lecture figure 11 only, never the renderer's): the specular factor as
// a student writes it, pow(max(N.H, 0), n), for a program that forgets to renormalise.
//
// lighting.glsl's specular_factor computes 1 - N.H as |N - H|^2 / 2, exact only for a
// unit N: fed a short interpolated normal it draws a hard-edged halo that no student's
// shader has, so figure 11 would show an artefact of our formula instead of the missing
// normalize(). This function is the naive expression itself and nothing more; the rest of
// the equation (ambient, diffuse, attenuation, the N.L gate) stays lighting.glsl's.
float naive_specular_factor(float n_dot_h, float n_dot_l, float n, float unused_x) {
    if (!(n_dot_l > 0.0)) return 0.0;  // the same gate as specular_factor: no light, no highlight
    return pow(max(n_dot_h, 0.0), n);
}
