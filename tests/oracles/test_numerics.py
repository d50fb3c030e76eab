"""Numerical stability at the extremes (issue #5): every edge of the model is defined,
the same in numpy and in all three shading modes, and never NaN, Inf or a black pixel.

Three levels, each against the float64 reference (app/reference/lighting.py):

1. lighting.glsl's own functions evaluated on exact float32 inputs (GlslEquation):
   the cases no rasteriser hits on purpose (N·L exactly 0, L = -V, a light exactly
   at the point, N·H rounded just below 0, -L·axis rounded above 1), with the value
   worked out by hand where docs/numerics.md documents one.
2. Whole renders of each case in each mode into float targets, colour included
   (tests/support/numerics.py): no NaN/Inf in colour, position or normal, the
   pixels within the suite's tolerance of the reference, no black pixel where the
   reference is lit, and the documented value.
3. Scene validation: the inputs with no defined image are rejected at load.

docs/numerics.md lists the behaviours.
"""

import math

import numpy as np
import pytest

from app.errors import MeshError, SceneError, ShadelabError
from app.reference.lighting import FLOAT32_MIN_NORMAL, shade, to_8bit
from app.render.request import DrawRequest
from app.scene.contract import MAX_COORDINATE, MAX_INTENSITY, Material
from app.scene.frame import EyeLight
from app.scene.parse import parse_scene
from tests.support import meshcast
from tests.support import numerics as ns

MODES = ("flat", "gouraud", "phong")
SIZE = (64, 48)
F32_MAX = float(np.finfo(np.float32).max)


# ================================================================ 1. the equation, exact inputs

def eye_light(kind="directional", position=(0, 0, 0), direction=(0, 0, -1), att=(1, 0, 0),
              cutoff=30.0, beam=20.0, ambient=0.3, diffuse=0.8, specular=0.6) -> EyeLight:
    d = np.asarray(direction, float)
    return EyeLight(type=kind, position=np.asarray(position, float),
                    direction=d / np.linalg.norm(d) if np.any(d) else d,
                    ambient=np.full(3, ambient), diffuse=np.full(3, diffuse),
                    specular=np.full(3, specular), attenuation=np.asarray(att, float),
                    cutoff=math.radians(cutoff), beam_width=math.radians(beam))


def material(n=8.0, ka=0.2, kd=0.5, ks=0.4, ke=0.05) -> Material:
    return Material(ambient=np.full(3, ka), diffuse=np.full(3, kd), specular=np.full(3, ks),
                    emission=np.full(3, ke), shininess=n)


S2 = math.sqrt(0.5)
P0 = (0.0, 0.0, -3.0)   # on the view axis: V = (0, 0, 1)
KE, AMB = 0.05, 0.3 * 0.2   # ke, Ia·ka of material() and eye_light()
DIFF, SPEC = 0.8 * 0.5, 0.6 * 0.4   # Id·kd, Is·ks

# name: (P, N, light, material, documented colour (grey) or None)
POINT_CASES = {
    # N·L exactly 0 (grazing): no diffuse, no specular even at n = 0
    "n_dot_l_zero": (P0, (0, 0, 1), eye_light(direction=(1, 0, 0)), material(n=0.0), KE + AMB),
    # N·L < 0 while N·H > 0: the specular must not leak round the terminator
    "n_dot_l_negative_n_dot_h_positive": (P0, (0, 0, 1), eye_light(direction=(-1, 0, 0.2)),
                                          material(n=1.0), KE + AMB),
    # L = -V: H = normalize(0) = 0, so N·H = 0: S = 0 for n > 0 ...
    "l_equals_minus_v": (P0, (0, 0, -1), eye_light(direction=(0, 0, 1)), material(n=8.0),
                         KE + AMB + DIFF),
    # ... and 0^0 = 1 for n = 0
    "l_equals_minus_v_n0": (P0, (0, 0, -1), eye_light(direction=(0, 0, 1)), material(n=0.0),
                            KE + AMB + DIFF + SPEC),
    # n = 0 with N·H exactly 0 and N·L > 0: S = 0^0 = 1
    "n0_n_dot_h_zero": (P0, (S2, 0, -S2), eye_light(direction=(-1, 0, 0)), material(n=0.0),
                        KE + AMB + DIFF * S2 + SPEC),
    "n2_n_dot_h_zero": (P0, (S2, 0, -S2), eye_light(direction=(-1, 0, 0)), material(n=2.0),
                        KE + AMB + DIFF * S2),
    # N·H one ulp below 0 from rounding: S = 0, not pow(negative) = NaN
    "n_dot_h_rounded_negative": (P0, (0.70710677, 0.0, -0.70710683), eye_light(direction=(-1, 0, 0)),
                                 material(n=2.0), KE + AMB + DIFF * S2),
    # n = 0 with N·H > 0: the constant specular Is·ks where N·L > 0
    "n0_n_dot_h_positive": (P0, (0, 0.6, 0.8), eye_light(direction=(0, 0, -1)), material(n=0.0),
                            KE + AMB + DIFF * 0.8 + SPEC),
    "n_tiny": (P0, (0, 0.6, 0.8), eye_light(direction=(0, 0, -1)), material(n=1e-30),
               KE + AMB + DIFF * 0.8 + SPEC),
    "n_1e4_on_the_highlight": (P0, (0, 0, 1), eye_light(direction=(0, 0, -1)), material(n=1e4),
                               KE + AMB + DIFF + SPEC),
    "n_1e4_off_the_highlight": (P0, (0, 0.6, 0.8), eye_light(direction=(0, 0, -1)),
                                material(n=1e4), KE + AMB + DIFF * 0.8),
    "n_1e30": (P0, (0, 0, 1), eye_light(direction=(0, 0, -1)), material(n=1e30),
               KE + AMB + DIFF + SPEC),
    "n_beyond_float32": (P0, (0, 0.6, 0.8), eye_light(direction=(0, 0, -1)), material(n=1e300),
                         KE + AMB + DIFF * 0.8),
    # a point light exactly at the shaded point: L = 0 -> no diffuse or specular; f_att(0) = 1/max(c1, 1)
    "point_light_at_the_point": ((0.25, 0.5, -3.0), (0, 0, 1),
                                 eye_light("point", position=(0.25, 0.5, -3.0), att=(2, 1, 1)),
                                 material(n=0.0), KE + AMB / 2),
    # a spot there: L = 0, so -L·axis = 0 <= 0: outside every cone, dark, ambient included
    "spot_light_at_the_point": ((0.25, 0.5, -3.0), (0, 0, 1),
                                eye_light("spot", position=(0.25, 0.5, -3.0), cutoff=90.0, beam=10.0),
                                material(), KE),
    # one float32 ulp away (d = 2.4e-7) along N: a well-defined L = N, full light
    "point_light_one_ulp_away": (P0, (0, 0, 1),
                                 eye_light("point", position=(0.0, 0.0, np.nextafter(np.float32(-3.0),
                                                                                      np.float32(0.0)))),
                                 material(), KE + AMB + DIFF + SPEC),
    # d = 1e25: d² overflows float32 (d = length() = inf on the GPU): c3 > 0 gives f_att = 0 ...
    "far_light_attenuated": (P0, (0, 0, 1), eye_light("point", position=(0, 0, 1e25), att=(1, 0, 1e-3)),
                             material(), KE),
    # ... c2 = c3 = 0 gives f_att = 1/max(c1, 1) (0·inf is never formed)
    "far_light_unattenuated": (P0, (0, 0, 1), eye_light("point", position=(0, 0, 1e25), att=(0.5, 0, 0)),
                               material(), KE + AMB + DIFF + SPEC),
    # 1e18 (where app/scene/frame.py moves farther lights in): d is finite, c2·d = 10
    "far_light_linear": (P0, (0, 0, 1), eye_light("point", position=(0, 0, 1e18), att=(1, 1e-17, 0)),
                         material(), KE + (AMB + DIFF + SPEC) / 11),
    "attenuation_zero": (P0, (0, 0, 1), eye_light("point", position=(0, 0, 2), att=(0, 0, 0)), material(),
                         KE + AMB + DIFF + SPEC),
    "attenuation_huge": (P0, (0, 0, 1), eye_light("point", position=(0, 0, 2), att=(1e18, 1e18, 1e18)),
                         material(), KE),
    # a spot exactly on its axis: -L·axis can round above 1 (no acos, so no clamp needed): full beam
    "spot_on_axis": ((1.0, 2.0, -3.0), (0, 0, 1),
                     eye_light("spot", position=(1.0 + 0.1 * 3, 2.0 + 0.2 * 3, -3.0 + 0.3 * 3),
                               direction=(-0.1, -0.2, -0.3), cutoff=0.5, beam=0.2, specular=0.0),
                     material(), None),
    "spot_cutoff_equals_beam": (P0, (0, 0, 1), eye_light("spot", position=(0, 0, 2), cutoff=10, beam=10),
                                material(), KE + AMB + DIFF + SPEC),
    "spot_beam_above_cutoff": (P0, (0, 0, 1), eye_light("spot", position=(0, 0, 2), cutoff=10, beam=40),
                               material(), KE + AMB + DIFF + SPEC),
    "spot_tiny_cutoff_off_axis": (P0, (0, 0, 1),
                                  eye_light("spot", position=(0, 0, 2), direction=(1e-3, 0, -1),
                                            cutoff=1e-6, beam=0), material(), KE),
    # a cone of 1e-5 rad: 2e-5 rad off the axis is dark, 3e-6 rad off it (inside the beam of
    # 5e-6) is full light; acos(-L·axis) in float32 read both as 0 (full light)
    "spot_tiny_cone_just_outside": ((5 * math.tan(2e-5), 0.0, -3.0), (0, 0, 1),
                                    eye_light("spot", position=(0, 0, 2), direction=(0, 0, -1),
                                              cutoff=math.degrees(1e-5), beam=math.degrees(5e-6)),
                                    material(), KE),
    "spot_tiny_cone_inside": ((5 * math.tan(3e-6), 0.0, -3.0), (0, 0, 1),
                              eye_light("spot", position=(0, 0, 2), direction=(0, 0, -1),
                                        cutoff=math.degrees(1e-5), beam=math.degrees(5e-6)),
                              material(), KE + AMB + DIFF + SPEC),
    # the sum far above 1 clamps to 1
    "sum_far_above_one": (P0, (0, 0, 1), eye_light(direction=(0, 0, -1), diffuse=1e6, specular=1e9),
                          material(), 1.0),
}


@pytest.mark.parametrize("name", POINT_CASES)
def test_glsl_equation_matches_the_reference_and_the_documented_value(glsl, name):
    p, n, light, mat, expected = POINT_CASES[name]
    gpu = glsl.run("shade", [p], [n], lights=[light], material=mat)[0, :3]
    assert np.isfinite(gpu).all(), gpu
    ref = shade(ns.f32(p), ns.f32(n), [ns.f32_light(light)], ns.f32_material(mat))
    np.testing.assert_allclose(gpu, ref, atol=2e-6)
    if expected is not None:
        np.testing.assert_allclose(ref, min(expected, 1.0), atol=1e-7)


def test_glsl_equation_with_a_light_at_infinity(glsl):
    """A position that overflowed float32 (inf): L is the direction of the infinite part."""
    light = eye_light("point", position=(0, 0, 1e25), att=(1, 0, 0))
    gpu = glsl.run("shade", [P0], [(0, 0, 1)], lights=[light], material=material())
    light.position = np.array([0.0, 0.0, np.inf])
    at_inf = glsl.run("shade", [P0], [(0, 0, 1)], lights=[light], material=material())
    np.testing.assert_array_equal(gpu, at_inf)


def _grid(*axes) -> np.ndarray:
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T


def test_safe_normalize_at_every_magnitude(glsl):
    mags = [0.0, 1e-45, 1e-39, FLOAT32_MIN_NORMAL, 1e-30, 1e-20, 1e-8, 1.0, 1e19, 1e20, 3e38, np.inf]
    g = _grid(mags, [-1.0, 0.0, 0.5], [0.0, 1.0])  # x's magnitude, y and z relative to it
    with np.errstate(invalid="ignore"):
        v = ns.f32(np.nan_to_num(g[:, :1] * np.c_[np.ones(len(g)), g[:, 1:]], nan=0.0, posinf=np.inf))
    gpu = glsl.run("safe_normalize", v)[:, :3].astype(float)
    assert np.isfinite(gpu).all()
    from app.reference.lighting import _unit

    ref = _unit(v)
    np.testing.assert_allclose(gpu, ref, atol=1e-6)
    length = np.linalg.norm(gpu, axis=1)
    big = np.abs(v).max(axis=1) >= FLOAT32_MIN_NORMAL
    np.testing.assert_allclose(length[big], 1.0, atol=1e-6)   # unit wherever defined ...
    assert (length[~big] == 0).all()                          # ... else exactly zero


def test_attenuation_guard_over_extreme_constants_and_distances(glsl):
    cs = [0.0, 0.5, 1.0, 1e18, 1e30, np.inf]
    ds = [0.0, 1e-39, 1e-30, 1.0, 1e19, 1e20, 3e38, np.inf]
    grid = _grid(cs, cs, cs, ds)
    gpu = glsl.run("attenuation", grid[:, :3], np.c_[grid[:, 3], np.zeros((len(grid), 3))])[:, 0]
    assert np.isfinite(gpu).all() and (gpu >= 0).all() and (gpu <= 1).all()
    from app.reference.lighting import attenuation

    # the GPU flushes d = 1e-39 to 0, as the reference's FLOAT32_MIN_NORMAL rule does for vectors
    d = np.where(grid[:, 3] < FLOAT32_MIN_NORMAL, 0.0, grid[:, 3])
    ref = np.array([attenuation(c, dd) for c, dd in zip(grid[:, :3], d, strict=True)])
    np.testing.assert_allclose(gpu, ref, rtol=1e-6, atol=1e-30)
    assert attenuation(np.zeros(3), np.array(0.0)) == 1.0                  # (0, 0, 0): 1
    assert attenuation(np.array([0.5, 0, 0]), np.array(7.0)) == 1.0        # c1 < 1 clamps to 1
    assert attenuation(np.array([1.0, 0, 0]), np.array(np.inf)) == 1.0     # no 0·inf
    assert attenuation(np.array([1.0, 0, 1e-3]), np.array(np.inf)) == 0.0  # d² = inf: 0


def test_spot_factor_guard_over_degenerate_cones(glsl):
    angles = [0.0, 1e-8, 1e-3, 0.2, 0.3, 0.5, math.pi / 2, float(np.float32(math.pi / 2)), math.pi]
    cones = [1e-8, 0.2, 0.3, float(np.float32(math.pi / 2))]
    beams = [0.0, 0.2, 0.3, 1.0]
    grid = ns.f32(_grid(angles, cones, beams))
    gpu = glsl.run("spot_factor", grid)[:, 0]
    assert np.isfinite(gpu).all() and (gpu >= 0).all() and (gpu <= 1).all()
    from app.reference.lighting import spot_factor

    ref = np.array([spot_factor(a, c, b) for a, c, b in grid])
    np.testing.assert_allclose(gpu, ref, atol=1e-6)
    hard = grid[:, 2] >= grid[:, 1]  # beam_width >= cutoff: a hard cone, 1 inside, 0 outside
    assert set(np.unique(gpu[hard])) <= {0.0, 1.0}


def test_specular_factor_guard_over_extreme_exponents(glsl):
    n_dot_h = [-1.0, -1e-8, 0.0, 1e-39, 1e-30, 0.5, 0.9, 0.9999, 1.0 - 2**-24, 1.0, 1.0 + 2**-23]
    n_dot_l = [-0.5, 0.0, 0.5]
    shininess = [0.0, 1e-30, 0.5, 1.0, 40.0, 1e4, 1e6, 1e30, np.inf]
    grid = ns.f32(_grid(n_dot_h, n_dot_l, shininess))
    x = 1.0 - grid[:, 0]   # 1 - N.H, exact in float32 for N.H in [0.5, 1] (where it is used)
    gpu = glsl.run("specular_factor", np.c_[grid, ns.f32(x)])[:, 0]
    assert np.isfinite(gpu).all() and (gpu >= 0).all() and (gpu <= 1).all()
    from app.reference.lighting import specular_factor

    h = np.where(np.abs(grid[:, 0]) < FLOAT32_MIN_NORMAL, 0.0, grid[:, 0])
    ref = np.array([specular_factor(a, b, n, xx) for a, b, n, xx in
                    zip(h, grid[:, 1], grid[:, 2], ns.f32(x), strict=True)])
    # exp(n log(1 - x)) carries no n-fold rounding of N.H (pow(N.H, n) had 4 % at n = 1e6)
    np.testing.assert_allclose(gpu, ref, rtol=1e-5, atol=1e-30)
    lit = grid[:, 1] > 0
    assert (gpu[~lit] == 0).all()                       # N·L <= 0: no specular
    assert (gpu[lit & (grid[:, 2] == 0)] == 1).all()    # n = 0: 1 wherever N·L > 0
    assert (gpu[lit & (grid[:, 0] >= 1) & (grid[:, 2] > 0)] == 1).all()  # 1^n = 1, n = inf too


# ================================================================ 2. whole renders, each mode

PT = {"type": "point", "position": [1.5, 2.0, 2.5], "attenuation": [0.5, 0.1, 0.05],
      "ambient": [0.05] * 3, "diffuse": [1.0, 0.9, 0.8], "specular": [1.0] * 3}
DIR = {"type": "directional", "direction": [0.3, -0.6, -1.0], "ambient": [0.1] * 3,
       "diffuse": [0.8, 0.7, 0.6], "specular": [0.9] * 3}
SPOT = {"type": "spot", "position": [-1.0, 2.5, 2.0], "direction": [0.35, -0.8, -0.6],
        "cutoff": 25.0, "beam_width": 12.0, "attenuation": [1.0, 0.05, 0.0], "ambient": [0.1] * 3,
        "diffuse": [0.9, 0.8, 0.5], "specular": [1.0] * 3}
KE_RGB = [0.02, 0.0, 0.05]
CAMERA = {"eye": [0.0, 1.2, 4.5], "target": [0.0, 0.0, 0.0]}


def make_scene(lights, obj=None, material=None, camera=None, two_sided=True, size=SIZE,
               base_dir=None):
    o = {"mesh": "sphere", "rotate": [20.0, 35.0, 10.0], "scale": [1.3, 0.8, 1.0]}
    o.update(obj or {})
    if o["mesh"] == "sphere":
        o = {"segments": 24, "rings": 12, **o}
    o["material"] = {"ambient": [0.3, 0.2, 0.2], "diffuse": [0.8, 0.3, 0.25],
                     "specular": [0.7, 0.7, 0.7], "emission": KE_RGB, "shininess": 40.0,
                     **(material or {})}
    return parse_scene({"camera": camera or CAMERA, "render": {"size": list(size), "two_sided": two_sided},
                        "light": lights, "object": [o]}, "<numerics>", base_dir)


def scaled_scene(s: float):
    """Objects, lights, camera, near and far all scaled by s (attenuation-free lights)."""
    return make_scene([DIR, dict(PT, position=[1.5 * s, 2 * s, 2.5 * s], attenuation=[1, 0, 0])],
                      obj={"scale": [1.3 * s, 0.8 * s, s]},
                      camera={"eye": [0, 1.2 * s, 4.5 * s], "target": [0, 0, 0], "near": 0.1 * s,
                              "far": 50 * s})


def shifted_scene(offset: float, size=(160, 120)):
    """Objects, lights and camera translated by offset along (1, 0.7, -0.4)."""
    o = np.array([1.0, 0.7, -0.4]) * offset

    def add(v):
        return (np.asarray(v, float) + o).tolist()

    lights = [DIR, dict(PT, position=add(PT["position"])), dict(SPOT, position=add(SPOT["position"]))]
    return make_scene(lights,
                      obj={"translate": add([0, 0, 0]), "segments": 40, "rings": 20},
                      camera={"eye": add(CAMERA["eye"]), "target": add(CAMERA["target"])}, size=size)


POLE = np.array([0.0, 0.8, 0.0])  # the top of the scaled sphere, before rotation

RENDER_CASES = {
    "reference_scene": lambda: make_scene([DIR, PT, SPOT]),
    "shininess_0": lambda: make_scene([DIR, PT], material={"shininess": 0.0}),
    "shininess_tiny": lambda: make_scene([DIR, PT], material={"shininess": 1e-30}),
    "shininess_1e4": lambda: make_scene([DIR, PT], material={"shininess": 1e4}),
    "shininess_1e6": lambda: make_scene([DIR, PT], material={"shininess": 1e6}),
    "shininess_beyond_float32": lambda: make_scene([DIR, PT], material={"shininess": 1e300}),
    "light_touching_the_surface": lambda: make_scene(
        [dict(PT, position=[0.0, 0.8 + 1e-4, 0.0], attenuation=[1, 0, 0])],
        obj={"rotate": [0, 0, 0]}),
    "far_light_attenuated": lambda: make_scene([dict(PT, position=[1e25, 2e25, 2.5e25],
                                                     attenuation=[1, 0, 1e-3])]),
    "far_light_unattenuated": lambda: make_scene([dict(PT, position=[1e25, 2e25, 2.5e25],
                                                       attenuation=[1, 0, 0])]),
    "far_light_linear": lambda: make_scene([dict(PT, position=[1e25, 2e25, 2.5e25],
                                                 attenuation=[1, 1e-25, 0])]),
    "attenuation_zero": lambda: make_scene([dict(PT, attenuation=[0, 0, 0])]),
    "attenuation_half": lambda: make_scene([dict(PT, attenuation=[0.5, 0, 0])]),
    "attenuation_huge": lambda: make_scene([dict(PT, attenuation=[MAX_INTENSITY] * 3)]),
    "spot_cutoff_equals_beam": lambda: make_scene([dict(SPOT, cutoff=20.0, beam_width=20.0)]),
    "spot_beam_above_cutoff": lambda: make_scene([dict(SPOT, cutoff=20.0, beam_width=40.0)]),
    "spot_cutoff_90": lambda: make_scene([dict(SPOT, position=[0, 5, 0], direction=[0, -1, 0],
                                               cutoff=90.0, beam_width=90.0)]),
    "spot_cutoff_tiny": lambda: make_scene([dict(SPOT, cutoff=1e-6, beam_width=0.0)]),
    "scale_tiny_axis": lambda: make_scene([DIR, PT], obj={"scale": [1, 1e-6, 1]}),
    "scale_singular": lambda: make_scene([DIR, PT], obj={"scale": [1, 0, 1], "rotate": [60, 0, 0]}),
    "mirror": lambda: make_scene([DIR, PT], obj={"scale": [-1.3, 0.8, 1]}),
    "mirror_singular": lambda: make_scene([DIR, PT], obj={"scale": [-1.3, 0, 1], "rotate": [60, 0, 0]}),
    "scale_1e-20": lambda: scaled_scene(1e-20),
    "scale_1e20": lambda: scaled_scene(1e20),
    "scale_1e-300": lambda: scaled_scene(1e-300),
    "far_from_origin_1e12": lambda: shifted_scene(1e12, SIZE),
    "near_tiny_far_huge": lambda: make_scene([DIR, PT], camera=dict(CAMERA, near=1e-6, far=1e30)),
    "near_beyond_depth_precision": lambda: make_scene([DIR, PT], camera=dict(CAMERA, near=1e-30,
                                                                             far=1e30)),
    "colour_sum_far_above_one": lambda: make_scene([dict(DIR, diffuse=[50.0] * 3),
                                                    dict(PT, specular=[1e6] * 3)]),
    "one_pixel_image": lambda: make_scene([DIR, PT], size=(1, 1)),
}


MESHCAST_MIN = 50  # pixels the ray-cast oracle must have to compare (not a 1 x 1 image)


def render_and_check(renderer, scene, mode, size=None):
    """Render `scene` in `mode` into float targets and assert the issue's three things."""
    size = size or scene.render.size
    renderer.load(scene)
    t = ns.render_float(renderer, mode, size)
    assert t.all_finite(), "NaN or Inf in the colour, position or normal target"
    assert t.covered.any(), "nothing was drawn"
    ref, mask = ns.reference_for(renderer, mode, t, size)
    if mode == "gouraud":  # the nearest surface, ray-cast: where depth precision is lost
        cast, steady = meshcast.reference(renderer, mode, size)  # the rasterised oracle
        if steady.sum() >= MESHCAST_MIN:  # shows the draw order's surface, culled or not
            ref, mask = cast, steady & t.covered
    share, worst = ns.agreement(t.color, ref, mask)
    assert share >= ns.SHARE, f"{share:.2%} of covered pixels within {ns.TOL}/255 (max {worst})"
    assert ns.black_where_lit(t.color, ref, mask) == 0, "black pixels where the reference is lit"
    return t


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("case", RENDER_CASES)
def test_every_case_renders_finite_and_as_the_reference(renderer, case, mode):
    scene = RENDER_CASES[case]()
    t = render_and_check(renderer, scene, mode)
    if case == "one_pixel_image":
        assert t.covered.all()


def images(renderer, scene, size=SIZE) -> dict[str, np.ndarray]:
    renderer.load(scene)
    return {m: to_8bit(ns.render_float(renderer, m, size).color).astype(int) for m in MODES}


def assert_same_images(a: dict, b: dict, max_diff: int = ns.TOL, share: float = ns.SHARE) -> None:
    for mode in MODES:
        diff = np.abs(a[mode] - b[mode]).max(axis=-1)
        assert np.mean(diff <= max_diff) >= share, f"{mode}: max diff {diff.max()}"


# ---------------------------------------------------------------- documented values


def test_shininess_0_gives_the_constant_specular_where_n_dot_l_is_positive(renderer):
    """n = 0: S = 1 exactly where N·L > 0 (0^0 = 1 included): colour = the ks = 0 image
    plus Is·ks there, written out here without specular_factor."""
    scene = make_scene([DIR], material={"shininess": 0.0})
    renderer.load(scene)
    t = ns.render_float(renderer, "phong", SIZE)
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    light = ns.f32_light(frame.lights[0])
    mat = ns.f32_material(scene.objects[0].material)
    no_spec = Material(ambient=mat.ambient, diffuse=mat.diffuse, specular=np.zeros(3),
                       emission=mat.emission, shininess=0.0)
    p, n = t.position[..., :3].astype(float), t.normal[..., :3].astype(float)
    n_dot_l = np.sum(n * -light.direction, axis=-1)
    expected = shade(p, n, [light], no_spec, clamp=False) \
        + (n_dot_l > 0)[..., None] * light.specular * mat.specular
    share, worst = ns.agreement(t.color, np.clip(expected, 0, 1), t.covered)
    assert share >= ns.SHARE, worst


@pytest.mark.parametrize("case", ["far_light_attenuated", "attenuation_huge"])
def test_attenuation_to_zero_leaves_only_the_emission(renderer, case):
    """A light ~1e25 away with c3 > 0, or constants of 1e18: f_att -> 0, never NaN."""
    got = images(renderer, RENDER_CASES[case]())
    for mode in MODES:
        covered = got[mode].max(axis=-1) > 0
        assert (got[mode][covered] == to_8bit(np.array(KE_RGB))).all(), mode


def test_far_unattenuated_light_is_the_directional_light_it_tends_to(renderer):
    position = np.array([1e25, 2e25, 2.5e25])
    far = images(renderer, RENDER_CASES["far_light_unattenuated"]())
    directional = dict(PT, type="directional", direction=(-position / 1e25).tolist())
    del directional["position"]
    assert_same_images(far, images(renderer, make_scene([directional])))


def test_attenuation_below_one_is_no_attenuation(renderer):
    """c = (0, 0, 0) and (0.5, 0, 0): 1/max(c1, 1) = 1, the same image as c = (1, 0, 0)."""
    unattenuated = images(renderer, make_scene([dict(PT, attenuation=[1, 0, 0])]))
    for case in ("attenuation_zero", "attenuation_half"):
        assert_same_images(images(renderer, RENDER_CASES[case]()), unattenuated, max_diff=0, share=1.0)


def test_beam_width_at_or_above_cutoff_is_one_hard_cone(renderer):
    hard = images(renderer, RENDER_CASES["spot_cutoff_equals_beam"]())
    wider = images(renderer, RENDER_CASES["spot_beam_above_cutoff"]())
    assert_same_images(hard, wider, max_diff=0, share=1.0)


def test_spot_of_90_degrees_lights_its_whole_front_half_space_like_a_point_light(renderer):
    spot = images(renderer, RENDER_CASES["spot_cutoff_90"]())
    point = {k: v for k, v in SPOT.items() if k not in ("direction", "cutoff", "beam_width")}
    point = images(renderer, make_scene([dict(point, type="point", position=[0, 5, 0])]))
    assert_same_images(spot, point)


@pytest.mark.parametrize("cutoff", [1e-1, 1e-3, 1e-5])
def test_a_tiny_spot_cone_lights_its_own_disc(renderer, cutoff):
    """A spot 10 above a plane, straight down, beam_width = cutoff / 2, seen through a camera
    framing 4 disc radii: the lit share is the disc's (π/16), in every mode that resolves it.
    With acos(-L·axis) every α below ~3e-4 rad read as 0 on the GPU (float32) and the
    uploaded axis's rounding did the same in the reference: 0.001° lit the whole image."""
    radius = 10 * math.tan(math.radians(cutoff))
    scene = parse_scene({
        "camera": {"eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1], "near": 1.0, "far": 10.0,
                   "fov_y": math.degrees(2 * math.atan(2 * radius / 5))},
        "render": {"size": [64, 64]},
        "light": [{"type": "spot", "position": [0, 10, 0], "direction": [0, -1, 0], "cutoff": cutoff,
                   "beam_width": cutoff / 2, "ambient": [0] * 3, "diffuse": [1] * 3, "specular": [0] * 3}],
        "object": [{"mesh": "plane", "scale": [10, 1, 10],
                    "material": {"ambient": [0] * 3, "diffuse": [1] * 3, "specular": [0] * 3}}]})
    t = render_and_check(renderer, scene, "phong", (64, 64))
    assert t.covered.all()
    assert abs(np.mean(t.color[..., 0] > 0.01) - math.pi / 16) < 0.01


def test_spot_of_tiny_cutoff_lights_nothing_visible(renderer):
    spot = images(renderer, RENDER_CASES["spot_cutoff_tiny"]())
    for mode in MODES:
        covered = spot[mode].max(axis=-1) > 0
        assert np.mean(np.all(spot[mode][covered] == to_8bit(np.array(KE_RGB)), axis=-1)) >= ns.SHARE


@pytest.mark.parametrize("case", ["scale_tiny_axis", "scale_singular"])
def test_a_squashed_model_is_lit_as_the_flat_sheet_it_is(renderer, case):
    """Normals become ±(the squashed axis), through the cofactor normal matrix (flat: the
    face normals, Phong: the interpolated ones); a singular scale maps the equator's
    normals to 0 (lit by ambient alone). Gouraud blends the rim's normals per vertex."""
    scene = RENDER_CASES[case]()
    renderer.load(scene)
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    axis = frame.objects[0].normal_matrix @ np.array([0.0, 1.0, 0.0])
    axis /= np.linalg.norm(axis)
    for mode in ("flat", "phong"):
        t = ns.render_float(renderer, mode, SIZE)
        n = t.normal[..., :3][t.covered].astype(float)
        length = np.linalg.norm(n, axis=1)
        along = np.abs(n @ axis)
        assert np.mean((along > 0.999) | (length == 0)) >= 0.95, mode


@pytest.mark.parametrize("mode", MODES)
def test_mirror_keeps_the_lit_side_and_the_front_face_together(renderer, mode):
    """One-sided lighting: a mirrored sphere in an x-symmetric setup looks like the plain one."""
    lights = [dict(PT, position=[0.0, 2.0, 2.5])]
    plain = make_scene(lights, obj={"scale": [1, 1, 1], "rotate": [0, 0, 0]}, two_sided=False)
    mirrored = make_scene(lights, obj={"scale": [-1, 1, 1], "rotate": [0, 0, 0]}, two_sided=False)
    renderer.load(plain)
    a = to_8bit(ns.render_float(renderer, mode, SIZE).color).astype(int)
    renderer.load(mirrored)
    t = ns.render_float(renderer, mode, SIZE)
    b = to_8bit(t.color).astype(int)
    assert abs(a.mean() - b.mean()) < 1.0
    if mode != "flat":  # the shaded normals face the eye (V = -P)
        n, p = t.normal[..., :3][t.covered], t.position[..., :3][t.covered]
        assert np.mean(np.sum(n * -p, axis=1) > 0) >= 0.99


@pytest.mark.parametrize("s", [1e-20, 1e20, 1e-300])
def test_a_uniformly_scaled_scene_renders_the_scale_1_image(renderer, s):
    assert_same_images(images(renderer, scaled_scene(s)), images(renderer, scaled_scene(1.0)),
                       max_diff=1, share=1.0)


def test_a_scene_far_from_the_origin_renders_the_image_at_the_origin(renderer):
    """The limits docs/numerics.md states (measured by tests/oracles/measure_numerics.py far, on
    llvmpipe): every pixel within 1/255 up to an offset of 1e11; the suite's tolerance up
    to 1e14 (silhouettes move by float64's rounding of the coordinates, ulp(1e14) = 0.016);
    beyond (2e14: 99.3 %, 1e15: 76 %) it fails, and from 1e16 the camera is rejected."""
    size = (160, 120)
    origin = images(renderer, shifted_scene(0.0, size), size)
    assert_same_images(images(renderer, shifted_scene(1e11, size), size), origin, max_diff=1, share=1.0)
    assert_same_images(images(renderer, shifted_scene(1e14, size), size), origin)


def test_colour_sums_clamp_and_gouraud_clamps_per_vertex(renderer, gl_ctx):
    """Above 1 every mode gives 1; Gouraud interpolates colours clamped at the vertices
    (as OpenGL's fixed pipeline did), not clamped after interpolation."""
    scene = make_scene([dict(DIR, diffuse=[3.0, 0.4, 0.1], ambient=[0.0] * 3, specular=[0.0] * 3)],
                       obj={"segments": 10, "rings": 6})
    renderer.load(scene)
    t = ns.render_float(renderer, "gouraud", SIZE)
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    of, mesh = frame.objects[0], renderer.meshes[0]
    p = mesh.positions @ of.model_view[:3, :3].T + of.model_view[:3, 3]
    n = mesh.normals @ of.normal_matrix.T
    lights = [ns.f32_light(x) for x in frame.lights]
    mat = ns.f32_material(scene.objects[0].material)
    per_vertex, mask = ns.rasterise_vertex_colours(gl_ctx, mesh, of, shade(p, n, lights, mat),
                                                   shade(p, -n, lights, mat), SIZE)
    unclamped, _ = ns.rasterise_vertex_colours(gl_ctx, mesh, of, shade(p, n, lights, mat, clamp=False),
                                               shade(p, -n, lights, mat, clamp=False), SIZE)
    mask &= t.covered
    assert ns.agreement(t.color, per_vertex, mask)[0] >= ns.SHARE
    assert ns.agreement(t.color, np.clip(unclamped, 0, 1), mask)[0] < 0.9
    assert t.color.max() <= 1.0


def depth_planes(delta: float, order: int, near: float = 1e-4, far: float = 1e6):
    """A red plane through the origin and a blue one delta behind it, 5 from the eye, drawn
    red first (order 1) or blue first (-1); emission only."""
    def plane(z, colour):
        return {"mesh": "plane", "rotate": [90, 50, 0], "translate": [0, 0, z], "scale": [0.6, 1, 0.6],
                "material": {"ambient": [0] * 3, "diffuse": [0] * 3, "specular": [0] * 3,
                             "emission": colour}}
    objects = [plane(-delta, [0, 0, 1]), plane(0.0, [1, 0, 0])][::order]
    return parse_scene({"camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "near": near, "far": far},
                        "render": {"size": list(SIZE)}, "object": objects})


def red_wins(renderer, scene) -> float:
    """Share of covered pixels where the nearer (red) plane is seen."""
    renderer.load(scene)
    t = ns.render_float(renderer, "flat", SIZE)
    assert t.covered.sum() > 100
    return float(np.mean(t.color[t.covered][:, 0] > 0.9))


def test_depth_precision_with_a_tiny_near_and_a_huge_far(renderer):
    """near 1e-4, far 1e6: surfaces 5 units away one 24-bit depth step z²/(near·2^24) = 0.015
    apart are told apart, whichever is drawn first (tests/oracles/measure_numerics.py depth: from
    half a step on llvmpipe)."""
    for order in (1, -1):
        assert red_wins(renderer, depth_planes(25 * 2.0**-24 / 1e-4, order)) >= 0.99


@pytest.mark.parametrize("mode", MODES)
def test_the_largest_image_the_driver_allows(renderer, mode):
    """GL_MAX_RENDERBUFFER_SIZE / GL_MAX_VIEWPORT_DIMS wide (16384 on llvmpipe) by 2 rows:
    a full 16384² float render would need ~4 GB."""
    max_w, max_h = renderer.max_size()
    scene = make_scene([DIR, PT], camera=dict(CAMERA, fov_y=0.05))
    t = render_and_check(renderer, scene, mode, (max_w, 2))
    assert t.covered.sum() > 1000
    assert renderer.render(DrawRequest(mode, (max_w, 2))).color.shape == (2, max_w, 3)
    tall = make_scene([DIR, PT])
    renderer.load(tall)
    assert renderer.render(DrawRequest(mode, (1, max_h))).color.shape == (max_h, 1, 3)


def test_sizes_outside_the_driver_limits_are_one_line_errors(renderer):
    renderer.load(make_scene([DIR]))
    max_w, max_h = renderer.max_size()
    for bad in ((0, 10), (10, 0), (max_w + 1, 1), (1, max_h + 1)):
        with pytest.raises(ShadelabError, match=r"^image size .* outside what this OpenGL driver") as e:
            renderer.render(DrawRequest("phong", bad))
        assert "\n" not in str(e.value)


# ---------------------------------------------------------------- meshes


def write_bad_ply(path) -> None:
    """A height field whose file normals are zero, NaN, Inf and unnormalised, plus zero-area,
    collinear, sliver and duplicate (and reversed duplicate) triangles."""
    n = 6
    xs = np.linspace(-1, 1, n + 1)
    verts = [(x, 0.15 * np.sin(2 * x) * np.cos(2 * z), z) for z in xs for x in xs]
    normals = np.tile([0.0, 1.0, 0.0], (len(verts), 1))
    normals[3] = 0.0
    normals[10] = np.nan
    normals[17] = [0.0, np.inf, 0.0]
    normals[24] = [0.0, 7.0, 0.0]
    normals[30] = [0.3, 2.0, -0.1]
    faces = []
    for i in range(n):
        for j in range(n):
            a, b = i * (n + 1) + j, (i + 1) * (n + 1) + j
            c, d = b + 1, a + 1
            faces += [(a, b, c), (a, c, d)]
    faces += [(0, 0, 1), (2, 3, 3), (0, 1, 2)]          # zero-area: repeated vertices, collinear
    k = len(verts)
    verts += [(-1.0, 0.3, 0.0), (1.0, 0.3, 0.0), (0.0, 0.3, 1e-4)]
    normals = np.vstack([normals, np.tile([0.0, 1.0, 0.0], (3, 1))])
    faces += [(k, k + 2, k + 1)]                          # a sliver 2 long, 1e-4 wide
    faces += [faces[5], faces[5], faces[7][::-1]]         # duplicates, one reversed
    write_ply(path, np.array(verts), np.array(faces), normals)


def write_ply(path, positions, faces, normals) -> None:
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(positions)}\n"
            "property float x\nproperty float y\nproperty float z\n"
            "property float nx\nproperty float ny\nproperty float nz\n"
            f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    vertex = np.hstack([positions, normals]).astype("<f4")
    face = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<i4", 3)])
    face["n"], face["i"] = 3, faces
    with np.errstate(invalid="ignore"):
        path.write_bytes(head.encode() + vertex.tobytes() + face.tobytes())


@pytest.mark.parametrize("mode", MODES)
def test_a_mesh_with_bad_normals_and_degenerate_faces(renderer, tmp_path, mode):
    write_bad_ply(tmp_path / "bad.ply")
    scene = make_scene([DIR, PT], obj={"mesh": "bad.ply", "rotate": [35, 20, 0], "scale": [1.2, 1.2, 1.2]},
                       base_dir=tmp_path)
    render_and_check(renderer, scene, mode)
    normals = renderer.meshes[0].normals
    assert np.isfinite(normals).all()
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)


def test_a_mesh_where_every_face_is_degenerate_is_rejected_at_load(renderer, tmp_path):
    positions = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 0, 0]], float)
    write_ply(tmp_path / "flat.ply", positions, np.array([[0, 1, 2], [0, 3, 1], [1, 1, 1]]),
              np.tile([0.0, 1.0, 0.0], (4, 1)))
    scene = make_scene([DIR], obj={"mesh": "flat.ply"}, base_dir=tmp_path)
    with pytest.raises(MeshError, match="no non-degenerate triangles") as e:
        renderer.load(scene)
    assert "\n" not in str(e.value)


# ================================================================ 3. rejected at load


def scene_error(data: dict) -> SceneError:
    base = {"object": [{"mesh": "sphere"}]}
    with pytest.raises(SceneError) as e:
        parse_scene({**base, **data})
    assert "\n" not in str(e.value)
    return e.value


@pytest.mark.parametrize(("data", "key", "message"), [
    ({"light": [{"attenuation": [1.0, -0.1, 0.0]}]}, "light[0].attenuation", ">= 0 in every component"),
    ({"light": [{"type": "spot", "direction": [0, 0, 0]}]}, "light[0].direction", "zero vector"),
    ({"light": [{"type": "directional", "direction": [0, 0, 0]}]}, "light[0].direction", "zero vector"),
    ({"camera": {"eye": [1, 2, 3], "target": [1, 2, 3]}}, "camera.target", "equals camera.eye"),
    ({"camera": {"eye": [1e17, 0, 0], "target": [1e17 + 32, 0, 0]}}, "camera.target", "rounding"),
    ({"camera": {"eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, 1, 0]}}, "camera.up", "parallel"),
    ({"camera": {"eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, -3, 0]}}, "camera.up", "parallel"),
    ({"camera": {"up": [0, 0, 0]}}, "camera.up", "zero vector"),
    ({"object": [{"mesh": "sphere", "translate": [2e30, 0, 0]}]}, "object[0].translate", "at most 1e+30"),
    ({"camera": {"far": 1e31}}, "camera.far", "<= 1e+30"),
    ({"light": [{"diffuse": [1e19, 0, 0]}]}, "light[0].diffuse", "<= 1e+18"),
    ({"object": [{"mesh": "sphere", "material": {"shininess": -1.0}}]}, "object[0].material.shininess",
     ">= 0"),
])
def test_inputs_without_a_defined_image_are_rejected_with_the_key(data, key, message):
    err = scene_error(data)
    assert err.key == key
    assert message in err.message


def test_the_limits_themselves_are_accepted():
    scene = parse_scene({
        "camera": {"eye": [0, 0, MAX_COORDINATE], "target": [0, 0, 0], "near": 1e-300,
                   "far": MAX_COORDINATE},
        "light": [{"type": "spot", "direction": [0, 0, 1e-300], "cutoff": 90.0, "beam_width": 90.0,
                   "attenuation": [MAX_INTENSITY] * 3, "diffuse": [MAX_INTENSITY] * 3}],
        "object": [{"mesh": "sphere", "scale": [0, -MAX_COORDINATE, 1e-300],
                    "material": {"shininess": 1e300}}],
    })
    assert scene.objects[0].material.shininess == 1e300
