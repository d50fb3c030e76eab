"""What the CPU hoists out of the lighting equation per frame (float64), and the guards it
proves unreachable: the products, the base colour, the fast normalisations' conditions."""

import numpy as np

from app.reference.lighting import shade
from app.scene.contract import Material
from app.scene.frame import EyeLight, light_products


def _light(kind: str, ambient: float) -> EyeLight:
    return EyeLight(type=kind, position=np.array([0.0, 0.0, 2.0]), direction=np.array([0.0, 0.0, -1.0]),
                    ambient=np.full(3, ambient), diffuse=np.array([0.5, 0.25, 1.0]),
                    specular=np.array([1e18, 1.0, 0.0]), attenuation=np.array([1.0, 0.0, 0.0]),
                    cutoff=0.5, beam_width=0.25)


def test_products_are_float64_and_the_directional_ambient_joins_the_emission():
    m = Material(ambient=np.array([0.1, 0.2, 0.3]), diffuse=np.array([0.3, 0.3, 0.3]),
                 specular=np.array([1e18, 0.5, 1.0]), emission=np.array([0.01, 0.0, 0.02]), shininess=8.0)
    lights = [_light("directional", 0.5), _light("directional", 0.25), _light("point", 0.125)]
    base, products = light_products(lights, m)
    np.testing.assert_allclose(base, [0.01 + 0.75 * 0.1, 0.75 * 0.2, 0.02 + 0.75 * 0.3], rtol=1e-15)
    assert [p.ambient.tolist() for p in products[:2]] == [[0.0] * 3] * 2  # in the base
    np.testing.assert_array_equal(products[2].ambient, 0.125 * m.ambient)
    np.testing.assert_array_equal(products[0].diffuse, lights[0].diffuse * m.diffuse)
    assert products[0].specular[0] == 1e36  # float64: fits float32 (3.4e38) once rounded


def test_the_reference_lit_only_by_ambient_and_emission_is_the_base_plus_the_point_ambient():
    """An oracle for the base: the numpy twin, facing away from every light, is ke + Σ Ia·ka."""
    m = Material(ambient=np.array([0.1, 0.2, 0.3]), emission=np.array([0.01, 0.0, 0.02]))
    lights = [_light("directional", 0.5), _light("point", 0.125)]
    base, products = light_products(lights, m)
    colour = shade(np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, -1.0]), lights, m)
    np.testing.assert_allclose(colour, base + products[1].ambient, rtol=1e-15)
