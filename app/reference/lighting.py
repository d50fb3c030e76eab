"""The lighting equation in float64 numpy: the reference every image test uses.

This is one of the two places the equation is written (the other is
shaders/lighting.glsl). For each light, in eye space:

    term  = f_att · f_spot · (Ia·ka + Id·kd·max(N·L, 0) + Is·ks·S)
    S     = max(N·H, 0)^n  if N·L > 0 else 0      (0^0 = 1), as exp(n·log1p(−x)) near N·H = 1,
            x = |N − H|²/2 = 1 − N·H for unit N, H (see specular_factor)
    f_att = 1 / max(c1 + c2·d + c3·d², 1)          (1 for directional lights)
    f_spot: 0 if α >= cutoff, 1 if α <= beam_width, else (cutoff − α)/(cutoff − beam_width),
            α = atan2(|−L × axis|, −L · axis); f_spot = 0 where −L · axis <= 0
    colour = clamp(ke + Σ term, 0, 1)
"""

import numpy as np

from app.scene.contract import Material
from app.scene.frame import EyeLight

#: Smallest normal float32: magnitudes below it count as zero in both copies of the
#: equation (GPUs may flush float32 denormals to zero; llvmpipe does).
FLOAT32_MIN_NORMAL = float(np.finfo(np.float32).tiny)


def _unit(v: np.ndarray) -> np.ndarray:
    """Normalise along the last axis, as the shaders' safe_normalize does.

    Components below FLOAT32_MIN_NORMAL count as zero (a GPU may flush them), so
    a vector with none above it (the zero vector included) gives zero; infinite
    components give the direction of the infinite part; never NaN for non-NaN input.
    """
    v = np.asarray(v, dtype=np.float64)
    a = np.abs(v)
    v = np.where(a < FLOAT32_MIN_NORMAL, 0.0, v)
    m = a.max(axis=-1, keepdims=True)
    ok = m >= FLOAT32_MIN_NORMAL
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        u = np.where(np.isinf(m), np.where(np.isinf(a), np.sign(v), 0.0), v / np.where(ok, m, 1.0))
        n = np.sqrt(np.sum(u * u, axis=-1, keepdims=True))
        return np.where(ok, u / np.where(ok, n, 1.0), 0.0)


def attenuation(c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """f_att = 1 / max(c1 + c2·d + c3·d², 1): the lecture's min(1/(…), 1), finite at c = 0.

    As in the shader, a term whose coefficient or distance is 0 is left out (so
    d = inf with c2 = c3 = 0 gives 1/max(c1, 1), not NaN); an infinite sum gives 0.
    """
    d = np.asarray(d, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        denom = c[0] + np.where((d > 0) & (c[1] > 0), c[1] * d, 0.0) \
            + np.where((d > 0) & (c[2] > 0), c[2] * d * d, 0.0)
    return 1.0 / np.maximum(denom, 1.0)


def spot_factor(alpha: np.ndarray, cutoff: float, beam_width: float) -> np.ndarray:
    """X3D SpotLight ramp; alpha, cutoff and beam_width in radians."""
    alpha = np.asarray(alpha, dtype=np.float64)
    # the ramp is only reached when beam_width < alpha < cutoff, so its width is > 0 there
    ramp = (cutoff - alpha) / (cutoff - beam_width) if cutoff > beam_width else np.ones_like(alpha)
    return np.where(alpha >= cutoff, 0.0, np.where(alpha <= beam_width, 1.0, np.clip(ramp, 0.0, 1.0)))


def spot_angle(l_vec: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """α between −L and the spot axis, as atan2(|−L × axis|, −L · axis), as the shader does.

    Accurate at every angle and independent of the lengths of L and axis, unlike
    arccos(−L · axis), whose argument rounds near 1 (in float32 every α below
    ~3e-4 rad read as 0). Only used where −L · axis > 0 (see spot_term).
    """
    minus_l = -np.asarray(l_vec, dtype=np.float64)
    axis = np.asarray(axis, dtype=np.float64)
    return np.arctan2(np.linalg.norm(np.cross(minus_l, axis), axis=-1), np.sum(minus_l * axis, axis=-1))


def spot_term(l_vec: np.ndarray, axis: np.ndarray, cutoff: float, beam_width: float) -> np.ndarray:
    """f_spot at unit light vectors L: 0 where −L · axis <= 0 (α >= 90° is outside every
    cone, L = 0 for a light at the point included), else spot_factor(spot_angle)."""
    c = np.sum(-np.asarray(l_vec, dtype=np.float64) * axis, axis=-1)
    return np.where(c > 0, spot_factor(spot_angle(l_vec, axis), cutoff, beam_width), 0.0)


#: Where 1 − N·H reaches this, N·H is far enough from 1 for log(N·H) (as the shader's).
FAR_FROM_ONE = 0.0625


def specular_factor(n_dot_h: np.ndarray, n_dot_l: np.ndarray, shininess: float,
                    x: np.ndarray | None = None) -> np.ndarray:
    """S = max(N·H, 0)^n where N·L > 0, else 0; with 0^0 = 1.

    x = 1 − N·H, which light_term passes as |N − H|²/2 (the same for unit N, H, and
    without cancellation); omitted, 1 − n_dot_h (exact for n_dot_h in [0.5, 1]). As in
    the shader: S = exp(n·log(N·H)), log(N·H) = log1p(−x) while x < FAR_FROM_ONE; N·H
    below FLOAT32_MIN_NORMAL gives 0, x below it gives 1 (1^n = 1, n = inf included).
    """
    n_dot_h = np.asarray(n_dot_h, dtype=np.float64)
    x = 1.0 - n_dot_h if x is None else np.asarray(x, dtype=np.float64)
    if shininess == 0:
        s = np.ones(np.broadcast(n_dot_h, x).shape)
    else:
        with np.errstate(under="ignore", invalid="ignore", divide="ignore", over="ignore"):
            log_base = np.where(x < FAR_FROM_ONE, np.log1p(-np.minimum(x, FAR_FROM_ONE)),
                                np.log(np.clip(n_dot_h, FLOAT32_MIN_NORMAL, 1.0 - FAR_FROM_ONE)))
            s = np.exp(shininess * log_base)
            s = np.where(n_dot_h >= FLOAT32_MIN_NORMAL, np.where(x >= FLOAT32_MIN_NORMAL, s, 1.0), 0.0)
    return np.where(n_dot_l > 0, s, 0.0)


def _light_vector(light: EyeLight, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit L towards the light, and the distance d (inf for directional lights)."""
    if light.type == "directional":
        return np.broadcast_to(-light.direction, p.shape), np.full(p.shape[:-1], np.inf)
    to_light = light.position - p
    return _unit(to_light), np.linalg.norm(to_light, axis=-1)


def light_term(light: EyeLight, material: Material, p: np.ndarray, n: np.ndarray,
               v: np.ndarray) -> np.ndarray:
    """One light's contribution at eye-space points p with unit normals n and view vectors v."""
    l_vec, d = _light_vector(light, p)
    h = _unit(l_vec + v)
    n_dot_l = np.sum(n * l_vec, axis=-1)
    n_dot_h = np.sum(n * h, axis=-1)
    one_minus_n_dot_h = 0.5 * np.sum((n - h) ** 2, axis=-1)  # |N − H|²/2: no cancellation
    # ambient, diffuse, specular
    ambient = light.ambient * material.ambient
    diffuse = light.diffuse * material.diffuse * np.maximum(n_dot_l, 0.0)[..., None]
    specular = (light.specular * material.specular
                * specular_factor(n_dot_h, n_dot_l, material.shininess, one_minus_n_dot_h)[..., None])
    factor = np.ones(p.shape[:-1])
    if light.type != "directional":
        factor = attenuation(light.attenuation, d)
    if light.type == "spot":
        factor = factor * spot_term(l_vec, light.direction, light.cutoff, light.beam_width)
    return factor[..., None] * (ambient + diffuse + specular)


def shade(p: np.ndarray, n: np.ndarray, lights: list[EyeLight], material: Material,
          clamp: bool = True) -> np.ndarray:
    """Colour at eye-space points p (…,3) with normals n (…,3), in float64.

    n is renormalised here, as the Phong fragment shader does; the eye sits at
    the eye-space origin, so V = normalize(−p).
    """
    p = np.asarray(p, dtype=np.float64)
    n = _unit(np.asarray(n, dtype=np.float64))
    v = _unit(-p)
    colour = np.broadcast_to(material.emission, p.shape).astype(np.float64)
    for light in lights:
        colour = colour + light_term(light, material, p, n, v)
    return np.clip(colour, 0.0, 1.0) if clamp else colour


def to_8bit(colour: np.ndarray) -> np.ndarray:
    """round(clamp(c, 0, 1) · 255), the contract's colour encoding."""
    return np.round(np.clip(colour, 0.0, 1.0) * 255.0).astype(np.uint8)
