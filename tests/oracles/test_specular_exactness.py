"""The specular term at high shininess, in both twins of the equation (issue 12).

float32 pow(N·H, n) amplified N·H's rounding near 1 by n (1 % at n = 1e5, 0.045 absolute
at n = 1e6). Both twins now take x = 1 − N·H as |N − H|²/2 and S = exp(n·log1p(−x)), so
the error no longer grows with n. Checked against an exact oracle: `decimal` at 60 digits
from the very float32 inputs the GPU was given (N and V normalised exactly, H exactly),
for n up to 1e6 and angles θ between N and H from 0 out to where S falls below
FLOOR = 1e-3/255:

- GLSL (shaders/lighting.glsl's shade, specular only, into a float32 target): within
  1e-3·S + FLOOR (so 1/255 absolute everywhere). Measured on llvmpipe: at most 6.4e-6
  absolute and 5.2e-5 relative (n = 1e6; 1.3e-5 at 1e5, <= 2e-5 below), 2.5 % of the
  allowance; n = 1 near N·H = 0 is the float32 dot's absolute 1.9e-7, under FLOOR.
- numpy (app/reference/lighting.py, float64): within float64 rounding carried through
  the same form, 16·2^-53·(1 + |ln S| + sqrt(2n·|ln S|))·S + 4·2^-53 (measured: 2.3e-13
  relative at n = 1e6, the sqrt(n) term: H's direction rounding times θ·n).
"""

import math
from decimal import Context, Decimal, localcontext

import numpy as np
import pytest

import tests.support.numerics as ns
from app.reference.lighting import shade
from app.scene.contract import Material
from app.scene.frame import EyeLight

SHININESS = [1.0, 8.0, 128.0, 1e3, 1e4, 1e5, 1e6]
FLOOR = 1e-3 / 255
REL = 1e-3
EPS = 2.0 ** -53
P = (0.02, -0.03, -3.0)          # the shaded point: V slightly off the view axis
LIGHT_TO = (0.25, 0.3, -1.0)     # where the directional light travels: L = -this


def light() -> EyeLight:
    """Directional, specular only (Is = 1)."""
    d = np.asarray(LIGHT_TO, float)
    return EyeLight(type="directional", position=np.zeros(3), direction=d / np.linalg.norm(d),
                    ambient=np.zeros(3), diffuse=np.zeros(3), specular=np.ones(3),
                    attenuation=np.array([1.0, 0.0, 0.0]), cutoff=1.0, beam_width=1.0)


def material(n: float) -> Material:
    """ks = 1, nothing else: the colour is S itself."""
    return Material(ambient=np.zeros(3), diffuse=np.zeros(3), specular=np.ones(3),
                    emission=np.zeros(3), shininess=n)


def theta_max(n: float) -> float:
    """The angle at which cos(θ)^n = FLOOR."""
    return math.acos(math.exp(math.log(FLOOR) / n))


def normals(n: float, h: np.ndarray) -> np.ndarray:
    """Float32 unit normals at angles θ from h, in several planes through h: θ = 0, tiny
    angles near N·H = 1 (1e-7 .. 1e-4 rad) and a log and a linear sweep out to theta_max."""
    top = theta_max(n)
    thetas = np.unique(np.r_[0.0, np.geomspace(1e-7, 1e-4, 8), np.geomspace(1e-4, top, 40),
                             np.linspace(0, top, 40)[1:]])
    rng = np.random.default_rng(int(n))
    out = []
    for _ in range(3):
        perp = np.cross(h, rng.normal(size=3))
        perp /= np.linalg.norm(perp)
        out.append(np.cos(thetas)[:, None] * h + np.sin(thetas)[:, None] * perp)
    return ns.f32(np.concatenate(out))


def _ctx():
    return localcontext(Context(prec=60))


def _dec_unit(v) -> list[Decimal]:
    d = [Decimal(float(x)) for x in v]
    norm = sum(x * x for x in d).sqrt()
    return [x / norm for x in d]


def exact_specular(p, n_vec, l_vec, n: float) -> tuple[float, float]:
    """(S, N̂·L) in 60-digit decimal from the float inputs: N̂ = N/|N|, V = −P/|P|,
    H = (L + V)/|L + V|, S = (N̂·H)^n where N̂·L > 0 and N̂·H > 0."""
    with _ctx():
        nn = _dec_unit(n_vec)
        v = _dec_unit([-float(x) for x in p])
        lv = [Decimal(float(a)) + b for a, b in zip(l_vec, v, strict=True)]
        h = _dec_unit(lv)
        n_dot_l = sum(a * Decimal(float(b)) for a, b in zip(nn, l_vec, strict=True))
        c = sum(a * b for a, b in zip(nn, h, strict=True))
        if not (n_dot_l > 0 and c > 0):
            return 0.0, float(n_dot_l)
        return float((Decimal(n) * c.ln()).exp()), float(n_dot_l)


def cases(n: float):
    """Float32 inputs (P, N, light, material) and the exact S and N̂·L for each normal."""
    lt = ns.f32_light(light())
    l_vec = -lt.direction
    p = ns.f32(P)
    v = -p / np.linalg.norm(p)
    h = (l_vec + v) / np.linalg.norm(l_vec + v)
    nv = normals(n, h)
    exact = np.array([exact_specular(p, row, l_vec, n) for row in nv])
    return p, nv, lt, ns.f32_material(material(n)), exact[:, 0], exact[:, 1]


def _comparable(n_dot_l: np.ndarray) -> np.ndarray:
    """Away from N·L = 0, where S is gated off and a rounding may fall either side."""
    return np.abs(n_dot_l) > 1e-4


@pytest.mark.parametrize("n", SHININESS)
def test_glsl_specular_is_exact_at_high_shininess(glsl, n):
    p, nv, lt, mat, exact, n_dot_l = cases(n)
    gpu = glsl.run("shade", np.tile(p, (len(nv), 1)), nv, lights=[lt], material=mat)[:, 0]
    assert np.isfinite(gpu).all()
    keep = _comparable(n_dot_l)
    err = np.abs(gpu.astype(float) - exact)[keep]
    assert (err <= REL * exact[keep] + FLOOR).all(), \
        f"n = {n}: worst {np.max(err / (REL * exact[keep] + FLOOR)):.2f} of the allowed error"
    assert exact.max() > 1 - 1e-6 and exact[keep].min() < 2 * FLOOR   # the sweep spans the highlight


@pytest.mark.parametrize("n", SHININESS)
def test_numpy_specular_is_exact_at_high_shininess(n):
    p, nv, lt, mat, exact, n_dot_l = cases(n)
    got = shade(np.tile(p, (len(nv), 1)), nv, [lt], mat)[:, 0]
    keep = _comparable(n_dot_l)
    with np.errstate(divide="ignore"):
        e = np.abs(np.log(np.where(exact > 0, exact, 1.0)))   # |ln S| = n·x
    # float64 rounding: of x (relative) and of N's and H's directions (δθ ~ 2^-53, so
    # δx ~ θ·δθ = sqrt(2x)·δθ), times n; near N·H = 0 (n = 1), the dot's absolute rounding
    bound = 16 * EPS * (1 + e + np.sqrt(2 * n * e)) * exact + 4 * EPS
    err = np.abs(got - exact)[keep]
    assert (err <= bound[keep]).all(), f"n = {n}: worst {np.max(err / bound[keep]):.3f} of the bound"


def test_float32_pow_would_miss_the_bound():
    """What the twins replaced: pow of the float32-rounded N·H, emulated in numpy at n = 1e6,
    is off by far more than the bound in the highlight (the old figure, 0.045)."""
    n = 1e6
    p, nv, lt, mat, exact, n_dot_l = cases(n)
    v = -p / np.linalg.norm(p)
    h = ((-lt.direction + v) / np.linalg.norm(-lt.direction + v)).astype(np.float32)
    dot32 = np.minimum(nv.astype(np.float32) @ h, np.float32(1.0))
    old = np.power(dot32.astype(np.float64), n)   # even an exact pow of the rounded base
    assert np.max(np.abs(old - exact) - (REL * exact + FLOOR)) > 0.01


def test_glsl_specular_guards_inconsistent_inputs(glsl):
    """x and N·H from non-unit vectors (the harness's, not the renderer's): never NaN, Inf
    or above 1, pow(1, inf) and log of a base above 1 never formed."""
    rows = [(n_dot_h, 0.5, n, x) for n_dot_h in (2.0, 1.0, 0.999, 1e-30)
            for x in (1e-3, 0.0625, 0.5, 3.0) for n in (1.0, 1e6, 1e30, np.inf)]
    gpu = glsl.run("specular_factor", ns.f32(rows))[:, 0]
    assert np.isfinite(gpu).all() and (gpu >= 0).all() and (gpu <= 1).all()


def highlight_scene(n: float):
    """A unit sphere seen through a 1° field of view at its highlight (light and eye on +z)."""
    from app.scene.parse import parse_scene

    return parse_scene({
        "camera": {"eye": [0.0, 0.0, 4.5], "target": [0.0, 0.0, 0.0], "fov_y": 1.0},
        "render": {"size": [64, 64]},
        "light": [{"type": "directional", "direction": [0.004, -0.003, -1.0], "ambient": [0.0] * 3,
                   "diffuse": [0.2] * 3, "specular": [1.0] * 3}],
        "object": [{"mesh": "sphere", "segments": 256, "rings": 128,
                    "material": {"ambient": [0.0] * 3, "diffuse": [0.3] * 3, "specular": [0.7] * 3,
                                 "emission": [0.0] * 3, "shininess": n}}]}, "<highlight>")


@pytest.mark.parametrize("n", [1e4, 1e5, 1e6])
def test_phong_highlight_is_exact_at_high_shininess(renderer, n):
    """Through the renderer: each fragment against the float64 reference at the float32 P and
    N it was shaded with (the float targets), within 1e-3·colour + FLOOR."""
    renderer.load(highlight_scene(n))
    t = ns.render_float(renderer, "phong", (64, 64))
    ref = ns.phong_reference(t, renderer.frame(None, 1.0), renderer.scene.objects[0].material)
    err = np.abs(t.color - ref)[t.covered]
    assert (err <= REL * ref[t.covered] + FLOOR).all(), f"worst {err.max():.2e}"
    spec = ref[t.covered][:, 0] - 0.2 * 0.3   # above the diffuse's ~0.06: the highlight
    assert spec.max() > 0.6 and ((spec > 0.01) & (spec < 0.5)).sum() >= 8   # its flank is sampled
