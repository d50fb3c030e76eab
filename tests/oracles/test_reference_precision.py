"""The float64 reference (app/reference/lighting.py) against exact values at the extremes (issue #5).

Every image test trusts app/reference/lighting.py; here it is itself checked, at the same
extremes oracles/test_numerics.py renders, against values computed in higher precision:
`fractions.Fraction` where the value is rational (attenuation, the spot ramp) and
`decimal` at 60 significant digits where it is not (square roots, atan, pow). The
float64 inputs are taken as exact (Fraction(x) and Decimal(x) convert a float
exactly), and the exact value follows the rules docs/numerics.md documents, which are
part of the definition, not errors: magnitudes below FLOAT32_MIN_NORMAL count as
0, N·H is clamped to 1, 0^0 = 1, a term with a 0 coefficient or distance is left
out, −L·axis <= 0 is outside every cone.

Tolerances (float64 ulps, ulp(x) = np.spacing(|x|) at the exact value x), with the
largest error measured on these inputs:

- attenuation, spot ramp, _unit: within ULPS = 4 ulps, or within FLOOR = 2^-1022
  where the exact value is below float64's normal range (an intermediate that
  overflows to inf gives 0 there: 1 / inf, a ratio that underflows). Measured:
  1.9, 0.5 (ramp, 2 allowed) and 1.5 ulps.
- specular_factor, S = exp(n·log N·H): within ULPS·(1 + |ln S|) ulps, exp's condition
  number carrying the rounding of n·log(N·H) (35 ulps at N·H = 0.9999, n = 1e6,
  where S = 3.7e-44; tests/oracles/test_specular_exactness.py checks it from vectors).
- spot angle: within 4 ulps of α plus 4·2^-53 rad absolute: atan2 of the cross
  product is accurate to float64's absolute rounding of unit vectors, at every
  angle (measured 1.7e-16 rad); arccos(−L·axis), which it replaced, is off by up
  to ~1e-8 rad near 0.
- shade (the whole equation): relative 2^-49·(1 + n) of ke + Σ f·(Ia·ka + Id·kd +
  Is·ks): 16 float64 roundings of its terms, and pow multiplies a relative error
  in N·H by n. Measured: 2.1e-16 for n <= 40, 2.2e-13 at n = 1e4 (allowed 1.8e-11),
  all far below the output quantum 1/255.
"""

import math
from decimal import Context, Decimal, localcontext
from fractions import Fraction

import numpy as np
import pytest

from app.reference.lighting import (
    FLOAT32_MIN_NORMAL,
    _unit,
    attenuation,
    shade,
    specular_factor,
    spot_angle,
    spot_factor,
    spot_term,
)
from app.scene.contract import Material
from app.scene.frame import EyeLight

ULPS = 4
FLOOR = 2.0 ** -1022
PREC = 60


def _ctx():
    return localcontext(Context(prec=PREC, Emax=999_999, Emin=-999_999))


def assert_ulps(got, exact, ulps: float = ULPS, floor: float = FLOOR, extra: float = 0.0) -> None:
    """|got - exact| <= ulps · ulp(exact) + extra, or <= floor where |exact| < floor."""
    got = float(got)
    assert math.isfinite(got), got
    with _ctx():
        _assert_ulps(got, exact, ulps, floor, extra)


def _assert_ulps(got, exact, ulps, floor, extra) -> None:
    exact = Decimal(exact) if isinstance(exact, float | int) else exact
    if isinstance(exact, Fraction):
        exact = Decimal(exact.numerator) / Decimal(exact.denominator)
    err = abs(Decimal(got) - exact)
    allowed = Decimal(ulps) * Decimal(float(np.spacing(abs(float(exact))))) + Decimal(extra)
    if abs(exact) < Decimal(floor):
        allowed = max(allowed, Decimal(floor))
    assert err <= allowed, f"got {got!r}, exact {exact:.20e}, error {err:.3e} > {allowed:.3e}"


def log_uniform(rng, n, lo, hi) -> np.ndarray:
    """n magnitudes 10^U(lo, hi) with random signs."""
    return rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(lo, hi, n)


# ---------------------------------------------------------------- exact versions


def exact_unit(v) -> list[Decimal]:
    """The documented _unit in exact arithmetic: |x| < FLOAT32_MIN_NORMAL is 0, zero stays 0,
    infinite components give the direction of the infinite part."""
    v = [float(x) for x in v]
    if any(math.isinf(x) for x in v):
        v = [math.copysign(1.0, x) if math.isinf(x) else 0.0 for x in v]
    with _ctx():
        d = [Decimal(0) if abs(x) < FLOAT32_MIN_NORMAL else Decimal(x) for x in v]
        norm = sum(x * x for x in d).sqrt()
        return [Decimal(0) if norm == 0 else x / norm for x in d]


def exact_attenuation(c, d: float) -> Fraction | Decimal:
    c1, c2, c3 = (float(x) for x in c)
    if math.isinf(d):
        return Fraction(0) if (c2 > 0 or c3 > 0) else 1 / max(Fraction(c1), Fraction(1))
    q = Fraction(c1)
    if d > 0:
        q += (Fraction(c2) * Fraction(d) if c2 > 0 else 0)
        q += (Fraction(c3) * Fraction(d) ** 2 if c3 > 0 else 0)
    return 1 / max(q, Fraction(1))


def exact_spot_factor(alpha, cutoff, beam) -> Fraction:
    a, c, b = Fraction(alpha), Fraction(cutoff), Fraction(beam)
    if a >= c:
        return Fraction(0)
    if a <= b:
        return Fraction(1)
    return (c - a) / (c - b)


def dec_atan(t: Decimal) -> Decimal:
    """atan(t) for t >= 0 in Decimal: halve the angle until t < 1e-4, then the Taylor series."""
    with _ctx():
        doublings = 0
        while t > Decimal("1e-4"):
            t = t / (1 + (1 + t * t).sqrt())
            doublings += 1
        term, total, k, t2 = t, t, 1, t * t
        while abs(term) > Decimal(10) ** (-PREC - 5) * max(abs(total), Decimal(10) ** -999_000):
            term = -term * t2
            total += term / (2 * k + 1)
            k += 1
        return total * (2 ** doublings)


def exact_spot_angle(minus_l, axis) -> Decimal:
    """The angle between two (not necessarily unit) vectors, exact to 60 digits."""
    with _ctx():
        a = [Decimal(float(x)) for x in minus_l]
        b = [Decimal(float(x)) for x in axis]
        cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        s = sum(x * x for x in cross).sqrt()
        c = sum(x * y for x, y in zip(a, b, strict=True))
        assert c > 0
        return dec_atan(s / c)


def exact_specular(n_dot_h, n_dot_l, n: float) -> Decimal:
    """S with its documented rules; n_dot_h and n_dot_l are floats or exact Decimals."""
    with _ctx():
        n_dot_h, n_dot_l = Decimal(n_dot_h), Decimal(n_dot_l)
        if not n_dot_l > 0:
            return Decimal(0)
        if n == 0:
            return Decimal(1)
        base = min(n_dot_h, Decimal(1))
        if not base >= Decimal(FLOAT32_MIN_NORMAL):
            return Decimal(0)
        if base == 1:
            return Decimal(1)
        if math.isinf(n):
            return Decimal(0)
        return base ** Decimal(n)


# ---------------------------------------------------------------- _unit


UNIT_CASES = [
    (1.0, 0.0, 0.0), (3.0, 4.0, 12.0), (1e-20, 2e-20, -3e-20), (1e20, -2e20, 3e20),
    (1e300, 1e300, 1e300),            # squares overflow float64
    (1.7e308, -1.7e308, 1.0),         # and the sum of the scaled squares is 2
    (FLOAT32_MIN_NORMAL, 0.0, 0.0),   # the smallest magnitude that counts
    (1e-30, 1e-39, 0.0),              # 1e-39 counts as 0
    (1e-39, -1e-39, 1e-45),           # every component counts as 0: the zero vector
    (0.0, 0.0, 0.0),
    (1e300, 1e-30, 1.0),              # ratios far below float64's normal range
    (np.inf, 1.0, -np.inf), (0.0, -np.inf, 5.0),
]


@pytest.mark.parametrize("v", UNIT_CASES)
def test_unit_at_every_magnitude(v):
    got = _unit(np.array(v))
    for g, e in zip(got, exact_unit(v), strict=True):
        assert_ulps(g, e)


def test_unit_on_log_uniform_random_vectors():
    rng = np.random.default_rng(5)
    v = log_uniform(rng, (600, 3), -320, 308).reshape(600, 3)
    v[rng.random((600, 3)) < 0.15] = 0.0
    got = _unit(v)
    for row, g in zip(v, got, strict=True):
        for gi, ei in zip(g, exact_unit(row), strict=True):
            assert_ulps(gi, ei)


# ---------------------------------------------------------------- attenuation

CS = [0.0, 1e-300, 1e-17, 0.5, 1.0, 3.0, 1e18, 1e300]
DS = [0.0, 1e-300, 1e-20, 0.5, 1.0, 2.0, 1e10, 1e18, 1e150, 1e160, 1e300, np.inf]


@pytest.mark.parametrize("d", DS)
def test_attenuation_against_fractions(d):
    for c1 in CS:
        for c2 in CS:
            for c3 in CS:
                c = np.array([c1, c2, c3])
                assert_ulps(attenuation(c, np.array(d)), exact_attenuation(c, d))


def test_attenuation_documented_values_exactly():
    assert attenuation(np.zeros(3), np.array(0.0)) == 1.0
    assert attenuation(np.array([0.5, 0, 0]), np.array(1e300)) == 1.0
    assert attenuation(np.array([1.0, 0.0, 0.0]), np.array(np.inf)) == 1.0   # 0·inf never formed
    assert attenuation(np.array([1.0, 0.0, 1e-3]), np.array(np.inf)) == 0.0
    assert attenuation(np.array([1.0, 1e300, 0.0]), np.array(1e300)) == 0.0  # c2·d overflows: 0
    assert attenuation(np.array([2.0, 1.0, 1.0]), np.array(0.0)) == 0.5      # d = 0: 1/max(c1, 1)


# ---------------------------------------------------------------- spot


def _around(x: float, k: int = 2) -> list[float]:
    """x and its k float64 neighbours on each side."""
    out, lo, hi = [x], x, x
    for _ in range(k):
        lo, hi = np.nextafter(lo, -np.inf), np.nextafter(hi, np.inf)
        out += [float(lo), float(hi)]
    return [v for v in out if v >= 0]


@pytest.mark.parametrize(("cutoff", "beam"), [
    (1e-300, 0.0), (1e-8, 5e-9), (1e-5, 0.0), (0.3, 0.2), (0.3, 0.3), (0.3, 0.5),
    (math.pi / 2, 0.0), (math.pi / 2, math.pi / 2), (float(np.float32(math.pi / 2)), 1e-300),
    (0.3, float(np.nextafter(0.3, 0.0))),   # a ramp one ulp wide
])
def test_spot_factor_against_fractions_at_its_edges(cutoff, beam):
    alphas = _around(0.0) + _around(beam) + _around(cutoff) + [
        (cutoff + beam) / 2, beam + (cutoff - beam) / 3, cutoff * 0.999, math.pi]
    for a in alphas:
        got = spot_factor(np.array(a), cutoff, beam)
        assert 0.0 <= got <= 1.0
        assert_ulps(got, exact_spot_factor(a, cutoff, beam), ulps=2)


def _direction_at(angle: float, axis: np.ndarray, rng) -> np.ndarray:
    """A float64 unit vector about `angle` radians from `axis` (the exact angle is computed
    from the float vector itself, so it need not be exactly `angle`)."""
    perp = np.cross(axis, rng.normal(size=3))
    perp /= np.linalg.norm(perp)
    return math.cos(angle) * axis + math.sin(angle) * perp


ANGLES = [0.0, 1e-300, 1e-20, 1e-12, 1e-9, 1e-7, 1e-5, 3e-4, 0.01, 0.3, 1.0, 1.5, math.pi / 2 - 1e-9]


@pytest.mark.parametrize("angle", ANGLES)
def test_spot_angle_is_accurate_at_every_angle(angle):
    rng = np.random.default_rng(int(angle * 1e6) % 2**32)
    for axis in (np.array([0.0, 0.0, -1.0]), _unit(np.array([0.35, -0.8, -0.6])),
                 _unit(rng.normal(size=3))):
        minus_l = _direction_at(angle, axis, rng)
        # the axis as the GPU holds it (float32-rounded, so not exactly unit) changes nothing
        for ax in (axis, axis.astype(np.float32).astype(np.float64), axis * (1 + 3e-8)):
            got = spot_angle(-minus_l, ax)
            assert_ulps(got, exact_spot_angle(minus_l, ax), extra=4 * 2.0 ** -53)


def test_spot_angle_keeps_the_small_angles_arccos_lost():
    """What spot_angle replaced: arccos(−L·axis) read an α of 5e-5 as 0 or 2.4e-4 with the
    float32-rounded axis, so a 0.001° cone lit a 0.02° disc, or nothing; atan2 keeps α."""
    axis = np.array([0.0, 0.0, -1.0])
    minus_l = _direction_at(1e-9, axis, np.random.default_rng(1))
    assert abs(float(spot_angle(-minus_l, axis)) - 1e-9) < 1e-15
    for t in ([0, -2e-4, -1], [0.35, -0.8, -0.6]):
        axis = _unit(np.array(t, float))
        axis32 = axis.astype(np.float32).astype(np.float64)
        minus_l = _direction_at(5e-5, axis, np.random.default_rng(2))
        assert abs(float(spot_angle(-minus_l, axis32)) - 5e-5) < 1e-7


def test_spot_term_is_dark_behind_and_for_a_light_at_the_point():
    axis = np.array([0.0, 0.0, -1.0])
    for minus_l in ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.6, 0.0, -1e-300]):
        assert spot_term(-np.array(minus_l), axis, math.pi / 2, math.pi / 2) == 0.0
    assert spot_term(np.array([0.0, 0.0, 1.0]), axis, 1e-300, 0.0) == 1.0  # exactly on the axis


# ---------------------------------------------------------------- specular


N_DOT_H = [-1.0, -1e-300, 0.0, 1e-39, FLOAT32_MIN_NORMAL, 1e-30, 1e-5, 0.5, 0.9999,
           1.0 - 2.0 ** -53, 1.0, 1.0 + 2.0 ** -52]
SHININESS = [0.0, 1e-300, 1e-30, 0.5, 1.0, 40.0, 1e4, 1e6, 1e16, 1e30, 1e300, np.inf]


@pytest.mark.parametrize("n", SHININESS)
def test_specular_factor_against_decimal(n):
    for n_dot_l in (-1.0, 0.0, 1e-300, 0.5):
        for h in N_DOT_H:
            got = specular_factor(np.array(h), np.array(n_dot_l), n)
            assert 0.0 <= got <= 1.0
            exact = exact_specular(h, n_dot_l, n)
            assert_ulps(got, exact, ulps=ULPS * (1 + _exponent(exact)))


def _exponent(s: Decimal) -> float:
    """|ln S|: exp(E) turns E's relative rounding into |E| times that in S (its condition)."""
    with _ctx():
        return float(abs(s.ln())) if s > 0 else 0.0


def test_specular_factor_documented_values_exactly():
    assert specular_factor(np.array(0.0), np.array(0.5), 0.0) == 1.0    # 0^0 = 1
    assert specular_factor(np.array(-0.3), np.array(0.5), 0.0) == 1.0   # x^0 = 1 for every x
    assert specular_factor(np.array(-1e-17), np.array(0.5), 2.0) == 0.0  # N·H rounded below 0
    assert specular_factor(np.array(1.0 + 2.0**-52), np.array(0.5), 1e300) == 1.0  # N·H above 1
    assert specular_factor(np.array(1.0), np.array(0.5), np.inf) == 1.0
    assert specular_factor(np.array(0.9), np.array(0.0), 0.0) == 0.0    # N·L = 0: no specular


# ---------------------------------------------------------------- the whole equation


def _light(kind, position=(0, 0, 0), direction=(0, 0, -1), att=(1, 0, 0), cutoff=0.5, beam=0.2):
    return EyeLight(type=kind, position=np.asarray(position, float),
                    direction=_unit(np.asarray(direction, float)),
                    ambient=np.array([0.05, 0.1, 0.2]), diffuse=np.array([0.9, 0.7, 0.5]),
                    specular=np.array([1.0, 0.8, 0.6]), attenuation=np.asarray(att, float),
                    cutoff=cutoff, beam_width=beam)


def _material(n):
    return Material(ambient=np.array([0.3, 0.2, 0.1]), diffuse=np.array([0.8, 0.5, 0.3]),
                    specular=np.array([0.7, 0.6, 0.5]), emission=np.array([0.01, 0.02, 0.03]),
                    shininess=n)


def exact_shade(p, n, lights, m) -> tuple[list[Decimal], list[Decimal]]:
    """ke + Σ terms (unclamped), exact, and ke + Σ f·(Ia·ka + Id·kd + Is·ks), the scale the
    tolerance is relative to."""
    with _ctx():
        P = [Decimal(float(x)) for x in p]
        N = exact_unit(n)
        V = exact_unit([-float(x) for x in p]) if max(abs(float(x)) for x in p) >= FLOAT32_MIN_NORMAL \
            else [Decimal(0)] * 3
        colour = [Decimal(float(x)) for x in m.emission]
        size = [abs(x) for x in colour]
        for light in lights:
            if light.type == "directional":
                L = [-Decimal(float(x)) for x in light.direction]
                f = Decimal(1)
            else:
                to = [Decimal(float(a)) - b for a, b in zip(light.position, P, strict=True)]
                d = sum(x * x for x in to).sqrt()
                L = [Decimal(0)] * 3 if d == 0 else [x / d for x in to]
                c = [Decimal(float(x)) for x in light.attenuation]
                q = c[0] + (c[1] * d if c[1] > 0 else 0) + (c[2] * d * d if c[2] > 0 else 0)
                f = 1 / max(q, Decimal(1))
            if light.type == "spot":
                ax = [Decimal(float(x)) for x in light.direction]
                cos = -sum(a * b for a, b in zip(L, ax, strict=True))
                if cos > 0:
                    alpha = exact_spot_angle([-float(x) for x in L], light.direction)
                    a, cut, beam = alpha, Decimal(light.cutoff), Decimal(light.beam_width)
                    f *= 0 if a >= cut else 1 if a <= beam else (cut - a) / (cut - beam)
                else:
                    f = Decimal(0)
            LV = [a + b for a, b in zip(L, V, strict=True)]
            lv = sum(x * x for x in LV).sqrt()
            H = [Decimal(0)] * 3 if lv == 0 else [x / lv for x in LV]
            n_dot_l = sum(a * b for a, b in zip(N, L, strict=True))
            n_dot_h = sum(a * b for a, b in zip(N, H, strict=True))
            s = exact_specular(n_dot_h, n_dot_l, m.shininess)
            for k in range(3):
                a, d, sp = (Decimal(float(x[k])) * Decimal(float(y[k])) for x, y in
                            ((light.ambient, m.ambient), (light.diffuse, m.diffuse),
                             (light.specular, m.specular)))
                colour[k] += f * (a + d * max(n_dot_l, 0) + sp * s)
                size[k] += f * (a + d + sp)
        return colour, size


S2 = math.sqrt(0.5)
SHADE_CASES = {
    "ordinary": ((0.3, -0.2, -3.0), (0.2, 0.5, 0.9),
                 [_light("directional", direction=(0.3, -0.6, -1.0)),
                  _light("point", (1.5, 2.0, 0.5), att=(0.5, 0.1, 0.05)),
                  _light("spot", (-1.0, 2.5, -1.0), (0.35, -0.8, -0.6))], 40.0),
    "tiny_scene": ((3e-21, -2e-21, -3e-20), (0.2, 0.5, 0.9),
                   [_light("point", (1.5e-20, 2e-20, 5e-21))], 40.0),
    "huge_scene": ((3e19, -2e19, -3e20), (0.2, 0.5, 0.9),
                   [_light("point", (1.5e20, 2e20, 5e19))], 40.0),
    "light_touching": ((0.0, 0.8, -3.0), (0.0, 1.0, 0.0),
                       [_light("point", (1e-12, 0.8 + 1e-9, -3.0))], 8.0),
    "light_1e-15_away": ((0.0, 0.8, -3.0), (0.0, 1.0, 0.0),
                         [_light("point", (0.0, 0.8, -3.0 + 1e-15), att=(0.5, 1e10, 1e20))], 8.0),
    "light_far": ((0.3, -0.2, -3.0), (0.2, 0.5, 0.9),
                  [_light("point", (1e17, 2e17, 3e17), att=(1, 1e-17, 1e-35))], 8.0),
    "shininess_1e4_near_highlight": ((0.0, 0.0, -3.0), (1e-3, 0.0, 1.0), [_light("directional")], 1e4),
    "shininess_0": ((0.0, 0.0, -3.0), (S2, 0.0, -S2), [_light("directional", direction=(-1, 0, 0))], 0.0),
    "shininess_tiny": ((0.0, 0.0, -3.0), (0.0, 0.6, 0.8), [_light("directional")], 1e-30),
    "spot_tiny_cone_ramp": ((3e-8, 0.0, -3.0), (0.0, 0.0, 1.0),
                            [_light("spot", (0, 0, 2), cutoff=1e-8, beam=5e-9)], 8.0),
    "spot_edge": ((0.3, -0.2, -3.0), (0.2, 0.5, 0.9),
                  [_light("spot", (0, 0, 2), (0.07, -0.03, -1.0), cutoff=0.1, beam=0.05)], 8.0),
    "normal_tiny_unnormalised": ((0.3, -0.2, -3.0), (2e-30, 5e-30, 9e-30), [_light("directional")], 40.0),
}


@pytest.mark.parametrize("name", SHADE_CASES)
def test_shade_against_decimal(name):
    p, n, lights, shininess = SHADE_CASES[name]
    m = _material(shininess)
    got = shade(np.array(p, float), np.array(n, float), lights, m, clamp=False)
    exact, size = exact_shade(p, n, lights, m)
    tol = 2.0 ** -49 * (1 + shininess)
    for g, e, s in zip(got, exact, size, strict=True):
        assert np.isfinite(g)
        assert abs(Decimal(float(g)) - e) <= Decimal(tol) * s + Decimal(FLOOR), (g, e)
