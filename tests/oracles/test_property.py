"""Property-based tests (issue #5): random lights, materials, normals and matrices within
the documented ranges; the GPU and the float64 reference agree and stay finite.

Two levels, as in oracles/test_numerics.py:

1. lighting.glsl's `shade` on random eye-space points and normals (any length,
   zero and tiny included) with random lights and materials, evaluated on the GPU
   into a float target, against app/reference/lighting.py on the same float32 inputs.
2. Whole random scenes (light types, positions, attenuation, cones, materials,
   shininess, rotation, non-uniform, mirrored and tiny scales, one- or two-sided)
   rendered by the real Renderer in every mode into float targets, against the
   references of tests/support/numerics.py with the suite's tolerance (99.5 % of
   covered pixels within 2/255), no NaN/Inf and no black pixel where lit.

Reproducible: derandomize=True (the examples follow from the test's code, not from
a seed or an example database) and database=None; max_examples is small so the
module runs in seconds on llvmpipe.
"""

import math

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from app.reference.lighting import _unit, shade
from app.scene.contract import Material
from app.scene.frame import EyeLight
from app.scene.parse import parse_scene
from tests.support import numerics as ns

MODES = ("flat", "gouraud", "phong")
SIZE = (48, 36)

# the autouse fixture in conftest.py (make the context current, collect GL garbage) is
# function-scoped; running it once around all examples is what it is for
PROPERTY = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# ---------------------------------------------------------------- strategies

unit_interval = st.floats(0.0, 1.0)
intensity = st.floats(0.0, 2.0)
rgb = st.lists(intensity, min_size=3, max_size=3)
coefficient = st.lists(unit_interval, min_size=3, max_size=3)
# the exponent over its documented range: 0, tiny, ordinary, large
shininess = st.one_of(st.just(0.0), st.floats(1e-6, 1.0), st.floats(1.0, 200.0), st.floats(200.0, 1e4))


@st.composite
def direction(draw, scale: float = 1.0) -> list[float]:
    """A non-zero vector (rejected at load otherwise), of any length up to `scale`."""
    v = draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
        lambda v: max(abs(x) for x in v) > 1e-3))
    return [x * scale for x in v]


@st.composite
def light(draw) -> dict:
    kind = draw(st.sampled_from(["directional", "point", "spot"]))
    out = {"type": kind, "ambient": draw(st.lists(st.floats(0.0, 0.3), min_size=3, max_size=3)),
           "diffuse": draw(rgb), "specular": draw(rgb)}
    if kind != "point":
        out["direction"] = draw(direction())
    if kind != "directional":
        out["position"] = draw(st.lists(st.floats(-6.0, 6.0), min_size=3, max_size=3))
        out["attenuation"] = draw(st.lists(st.one_of(st.just(0.0), st.floats(0.0, 1.0)), min_size=3,
                                           max_size=3))
    if kind == "spot":
        out["cutoff"] = draw(st.floats(0.5, 90.0))
        out["beam_width"] = draw(st.floats(0.0, 90.0))
    return out


@st.composite
def material(draw) -> dict:
    return {"ambient": draw(coefficient), "diffuse": draw(coefficient), "specular": draw(coefficient),
            "emission": draw(st.lists(st.floats(0.0, 0.2), min_size=3, max_size=3)),
            "shininess": draw(shininess)}


# an axis scale: either sign (mirrors), from 1e-4 (nearly squashed) to 3
axis_scale = st.builds(lambda sign, mag: sign * mag, st.sampled_from([-1.0, 1.0]),
                       st.one_of(st.floats(0.3, 3.0), st.floats(1e-4, 0.3)))


@st.composite
def scene(draw):
    shape = draw(st.sampled_from(["sphere", "torus", "cube", "icosphere"]))
    obj = {"mesh": shape, "rotate": draw(st.lists(st.floats(-180.0, 180.0), min_size=3, max_size=3)),
           "scale": draw(st.lists(axis_scale, min_size=3, max_size=3)),
           "translate": draw(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3)),
           "material": draw(material())}
    if shape == "sphere":
        obj |= {"segments": 20, "rings": 10}
    if shape == "torus":
        obj |= {"segments": 20, "rings": 10}
    return parse_scene({"render": {"size": list(SIZE), "two_sided": draw(st.booleans())},
                        "light": draw(st.lists(light(), min_size=0, max_size=3)),
                        "object": [obj]}, "<property>")  # no camera: framed


# ---------------------------------------------------------------- 1. the equation


def _eye_light(d: dict) -> EyeLight:
    kind = d["type"]
    return EyeLight(type=kind, position=np.array(d.get("position", [0.0, 0.0, 0.0])),
                    direction=_unit(np.array(d.get("direction", [0.0, 0.0, -1.0]))),
                    ambient=np.array(d["ambient"]), diffuse=np.array(d["diffuse"]),
                    specular=np.array(d["specular"]),
                    attenuation=np.array(d.get("attenuation", [1.0, 0.0, 0.0])),
                    cutoff=math.radians(d.get("cutoff", 30.0)),
                    beam_width=math.radians(d.get("beam_width", 20.0)))


# points in front of the eye; normals of any length from 0 to 1e20 (the shader renormalises)
normal_scale = st.one_of(st.just(0.0), st.sampled_from([1e-30, 1e-6, 1.0, 1e6, 1e20]))


@PROPERTY
@given(lights=st.lists(light(), min_size=1, max_size=4), mat=material(), seed=st.integers(0, 2**32 - 1),
       n_scale=normal_scale)
def test_glsl_equation_agrees_with_the_reference_on_random_inputs(glsl, lights, mat, seed, n_scale):
    rng = np.random.default_rng(seed)
    k = 64
    p = ns.f32(np.c_[rng.uniform(-3, 3, (k, 2)), rng.uniform(-8, -0.5, k)])
    n = ns.f32(rng.normal(size=(k, 3)) * n_scale)
    eye_lights = [ns.f32_light(_eye_light(d)) for d in lights]
    m = ns.f32_material(Material(**{key: np.array(v) if key != "shininess" else v for key, v in mat.items()}))
    # as phong.frag: N = safe_normalize(interpolated normal), then shade(P, N)
    unit_n = glsl.run("safe_normalize", n)[:, :3].astype(np.float64)
    gpu = glsl.run("shade", p, unit_n, lights=eye_lights, material=m)[:, :3].astype(np.float64)
    assert np.isfinite(gpu).all()
    assert ((gpu >= 0) & (gpu <= 1)).all()
    ref = shade(p, n, eye_lights, m)  # renormalises the raw normals itself, in float64
    share, worst = ns.agreement(gpu, ref, np.ones(k, bool))
    # per point, not per image: allow one point of 64 (a hard cone's edge, a float32 pow)
    assert share >= 63 / 64, f"{share:.1%} within {ns.TOL}/255, worst {worst}"


# ---------------------------------------------------------------- 2. whole renders


# Found by this test: a thin mirrored box, culled, whose silhouette pixel GL's snapped
# vertices cover by both a facing face and one facing away (the oracle's silhouette rule,
# tests/support/numerics.py gouraud_reference).
SILHOUETTE_TIE = parse_scene({
    "render": {"size": list(SIZE), "two_sided": False}, "light": [],
    "object": [{"mesh": "cube", "rotate": [-139.95507812, -98.5, -58.09960938],
                "scale": [-0.5, -1.46610947, -0.13418362],
                "material": {"ambient": [0, 0, 0], "diffuse": [0, 0, 1], "specular": [0, 0, 0],
                             "emission": [0, 0, 0], "shininess": 0.0}}]}, "<property>")


@PROPERTY
@given(s=scene())
@example(s=SILHOUETTE_TIE)
def test_random_scenes_render_finite_and_as_the_reference_in_every_mode(renderer, s):
    renderer.load(s)
    for mode in MODES:
        t = ns.render_float(renderer, mode, SIZE)
        assert t.all_finite(), f"{mode}: NaN or Inf in the colour, position or normal target"
        ref, mask = ns.reference_for(renderer, mode, t, SIZE)
        assert np.isfinite(ref).all()
        share, worst = ns.agreement(t.color, ref, mask)
        assert share >= ns.SHARE, f"{mode}: {share:.2%} of covered pixels within {ns.TOL}/255 (max {worst})"
        assert ns.black_where_lit(t.color, ref, mask) == 0, f"{mode}: black pixels where the reference is lit"
