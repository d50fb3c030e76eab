"""The numpy reference against values worked out by hand."""

import math

import numpy as np
import pytest

from app.reference.lighting import attenuation, shade, specular_factor, spot_factor, to_8bit
from app.scene.contract import Material
from app.scene.frame import EyeLight


def light(kind="point", position=(0, 0, 0), direction=(0, 0, -1), cutoff=30.0, beam=20.0,
          att=(1, 0, 0), ambient=(0, 0, 0), diffuse=(1, 1, 1), specular=(0, 0, 0)) -> EyeLight:
    return EyeLight(type=kind, position=np.array(position, float),
                    direction=np.array(direction, float) / np.linalg.norm(direction),
                    ambient=np.array(ambient, float), diffuse=np.array(diffuse, float),
                    specular=np.array(specular, float), attenuation=np.array(att, float),
                    cutoff=math.radians(cutoff), beam_width=math.radians(beam))


def material(ka=0.0, kd=1.0, ks=0.0, ke=0.0, n=1.0) -> Material:
    return Material(ambient=np.full(3, ka), diffuse=np.full(3, kd), specular=np.full(3, ks),
                    emission=np.full(3, ke), shininess=n)


def test_attenuation_is_the_lectures_clamped_inverse_quadratic():
    c = np.array([1.0, 0.5, 0.25])
    # d = 2: 1 + 1 + 1 = 3
    assert attenuation(c, np.array(2.0)) == pytest.approx(1 / 3)
    # denominators below 1 clamp to f = 1 (min(1/x, 1)), zero constants stay finite
    assert attenuation(np.array([0.5, 0, 0]), np.array(3.0)) == 1.0
    assert attenuation(np.zeros(3), np.array(0.0)) == 1.0
    assert attenuation(np.array([0.0, 0.0, 1.0]), np.array(4.0)) == pytest.approx(1 / 16)


@pytest.mark.parametrize(("alpha", "expected"), [
    (0.0, 1.0),     # on the axis
    (20.0, 1.0),    # at beam_width: full intensity
    (25.0, 0.5),    # half way through the ramp
    (27.5, 0.25),
    (30.0, 0.0),    # at the cutoff: dark
    (45.0, 0.0),    # outside the cone
])
def test_spot_factor_every_branch(alpha, expected):
    got = spot_factor(np.radians(alpha), math.radians(30), math.radians(20))
    assert got == pytest.approx(expected, abs=1e-12)


def test_spot_factor_hard_cone_when_beam_not_inside_cutoff():
    for beam in (30.0, 40.0):
        assert spot_factor(np.radians(29.9), math.radians(30), math.radians(beam)) == 1.0
        assert spot_factor(np.radians(30.0), math.radians(30), math.radians(beam)) == 0.0


def test_specular_gated_by_n_dot_l_and_zero_to_the_zero_is_one():
    assert specular_factor(np.array(0.5), np.array(0.2), 2.0) == pytest.approx(0.25)
    assert specular_factor(np.array(0.9), np.array(-0.1), 2.0) == 0.0  # light behind
    assert specular_factor(np.array(0.9), np.array(0.0), 2.0) == 0.0   # grazing: N·L = 0
    assert specular_factor(np.array(0.0), np.array(0.5), 0.0) == 1.0   # 0^0 = 1
    assert specular_factor(np.array(-0.3), np.array(0.5), 0.0) == 1.0  # max(N·H,0)^0
    assert specular_factor(np.array(-0.3), np.array(0.5), 3.0) == 0.0


def test_directional_diffuse_is_cosine_law():
    # light travelling along -y hits a surface tilted 60° from +y: N·L = cos 60° = 0.5
    n = np.array([math.sin(math.radians(60)), math.cos(math.radians(60)), 0.0])
    c = shade(np.array([0.0, 0.0, -5.0]), n, [light("directional", direction=(0, -1, 0))],
              material(kd=0.8))
    np.testing.assert_allclose(c, 0.4, atol=1e-12)


def test_point_light_full_equation_by_hand():
    # P at (0,0,-4), N facing the eye (+z); light at (0,3,0): d = 5, L = (0,3,4)/5.
    # V = (0,0,1); H = normalize(L + V) = normalize(0, .6, 1.8); N·H = 1.8/|…|
    lt = light(position=(0, 3, 0), att=(0.0, 0.0, 0.04), ambient=(0.5, 0.5, 0.5),
               diffuse=(1, 0.5, 0), specular=(1, 1, 1))
    m = Material(ambient=np.array([0.2, 0.2, 0.2]), diffuse=np.array([0.5, 0.5, 0.5]),
                 specular=np.array([0.4, 0.4, 0.4]), emission=np.array([0.1, 0.0, 0.0]),
                 shininess=4.0)
    f_att = 1 / max(0.04 * 25, 1)  # = 1
    n_dot_l = 0.8
    n_dot_h = 1.8 / math.hypot(0.6, 1.8)
    s = n_dot_h**4
    expected = [ke + f_att * (0.5 * 0.2 + k * 0.5 * n_dot_l + 0.4 * s)
                for ke, k in ((0.1, 1), (0.0, 0.5), (0.0, 0))]
    got = shade(np.array([0, 0, -4.0]), np.array([0, 0, 1.0]), [lt], m, clamp=False)
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_attenuation_and_spot_multiply_the_ambient_term_too():
    # P straight below a spot at distance 2, off-axis by 25° → spot 0.5, att 1/(1+2) = 1/3
    alpha = math.radians(25)
    axis = (math.sin(alpha), -math.cos(alpha), 0)
    lt = light("spot", position=(0, 2, -5), direction=axis, att=(1, 1, 0), ambient=(1, 1, 1),
               diffuse=(0, 0, 0))
    got = shade(np.array([0, 0, -5.0]), np.array([0, 1.0, 0]), [lt], material(ka=0.6))
    np.testing.assert_allclose(got, 0.6 * 0.5 / 3, atol=1e-12)


def test_lights_add_and_the_sum_clamps():
    lts = [light("directional", direction=(0, 0, -1)) for _ in range(3)]
    one = shade(np.array([0, 0, -1.0]), np.array([0, 0, 1.0]), lts[:1], material(kd=0.4))
    three = shade(np.array([0, 0, -1.0]), np.array([0, 0, 1.0]), lts, material(kd=0.4))
    np.testing.assert_allclose(one, 0.4)
    np.testing.assert_allclose(three, 1.0)  # 1.2 clamped


def test_vectorised_shapes_and_8bit_encoding():
    p = np.zeros((4, 5, 3))
    p[..., 2] = -3
    n = np.broadcast_to([0, 0, 1.0], p.shape)
    c = shade(p, n, [light("directional")], material(kd=0.5))
    assert c.shape == (4, 5, 3)
    assert to_8bit(c)[0, 0, 0] == 128  # round(0.5 · 255) = round(127.5) = 128
    assert to_8bit(np.array([-1.0, 2.0, 0.2]))[1] == 255
