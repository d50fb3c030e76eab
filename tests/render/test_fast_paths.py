"""What the CPU hoists out of the lighting equation per frame (float64), and the guards it
proves unreachable: the products, the base colour, the fast normalisations' conditions."""

import numpy as np
import pytest

from app.geometry.normals import interpolation_floor
from app.reference.lighting import _unit, shade
from app.render import renderer as renderer_module
from app.render.request import DrawRequest
from app.render.variants import fast_normalizations
from app.scene.contract import Camera, Material
from app.scene.frame import FAST_NORMALIZE_RANGE, EyeLight, light_products
from app.scene.parse import parse_scene
from tests.support.numerics import f32

POINT = {"type": "point", "position": [1.5, 2.0, 2.5], "attenuation": [0.5, 0.1, 0.05],
         "diffuse": [0.9, 0.8, 0.7], "specular": [1.0, 1.0, 1.0]}


def make_scene(lights: list[dict]):
    """A lit sphere, a little rotated and squashed, single-sampled (the fast forms are
    proved for inputs interpolated at pixel centres; multisampling keeps the safe ones)."""
    return parse_scene({"camera": {"eye": [0.0, 1.2, 4.0], "target": [0, 0, 0]},
                        "render": {"two_sided": True, "samples": 0}, "light": lights,
                        "object": [{"mesh": "sphere", "segments": 32, "rings": 16,
                                    "rotate": [20.0, 35.0, 10.0], "scale": [1.2, 0.9, 1.0],
                                    "material": {"specular": [0.6] * 3, "shininess": 30.0}}]})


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


# ------------------------------------------------------------ the fast normalisations

def test_fast_normalize_is_safe_normalize_in_its_proved_range(glsl):
    """Against the float64 reference (_unit) and the GPU's own safe form: lengths 1e-14 … 1e18
    in every direction (components of very different sizes included), and 0."""
    rng = np.random.default_rng(12)
    directions = rng.normal(size=(400, 3)) * 10.0 ** rng.uniform(-12, 0, size=(400, 3))
    lengths = 10.0 ** rng.uniform(np.log10(FAST_NORMALIZE_RANGE[0]), np.log10(FAST_NORMALIZE_RANGE[1]), 400)
    v = f32(directions / np.linalg.norm(directions, axis=1, keepdims=True) * lengths[:, None])
    v = np.vstack([v, np.zeros(3), [[1e-14, 0, 0], [0, 1e18, 0], [3e-15, -4e-15, 0]]])
    fast = glsl.run("fast_normalize", v)[:, :3]
    safe = glsl.run("safe_normalize", v)[:, :3]
    exact = _unit(v)
    assert np.abs(fast - exact).max() < 4e-7
    assert np.abs(fast - safe).max() < 4e-7
    np.testing.assert_array_equal(fast[-4], 0.0)  # 0 stays 0


def test_outside_its_range_the_fast_form_would_be_wrong_so_it_needs_the_proof(glsl):
    """Why the CPU must prove the range: a vector of length 1e-25 (its square flushes)."""
    v = np.array([[1e-25, 0.0, 0.0]])
    assert glsl.run("fast_normalize", v)[0, 0] < 0.5 and glsl.run("safe_normalize", v)[0, 0] == 1.0


def _keys(renderer, scene, mode):
    renderer.load(scene)
    renderer.render(DrawRequest(mode, (24, 16)))
    return renderer.active_keys[0]


def test_a_plain_scene_is_proved_in_range_and_drawn_with_the_fast_forms(renderer):
    scene = make_scene([POINT])
    assert _keys(renderer, scene, "phong").fast == {"view", "normal"}
    assert _keys(renderer, scene, "gouraud").fast == {"normal"}  # vertices: anywhere
    assert _keys(renderer, scene, "flat").fast == {"normal"}
    key = _keys(renderer, scene, "phong")
    assert key.defines()["FAST_VIEW"] and key.defines()["FAST_NORMAL"]
    assert "fast" not in key.label and key.slug.endswith("fast-normal-fast-view")


def test_multisampling_keeps_phong_safe_its_fragments_may_lie_off_the_triangle(renderer):
    scene = make_scene([POINT])
    scene.render.samples = 4
    assert _keys(renderer, scene, "phong").fast == frozenset()
    assert _keys(renderer, scene, "gouraud").fast == {"normal"}  # per vertex: no interpolation


def test_a_tiny_near_plane_keeps_the_safe_view_vector(renderer):
    scene = make_scene([POINT])
    scene.camera = Camera(eye=np.array([0.0, 0.0, 3.0]), target=np.zeros(3), near=1e-30, far=10.0)
    assert _keys(renderer, scene, "phong").fast == {"normal"}


@pytest.mark.parametrize("scale", [[1.0, 0.0, 1.0], [1.0, 1e-6, 1.0]])
def test_a_singular_or_near_singular_scale_keeps_the_safe_normal(renderer, scale):
    scene = make_scene([POINT])
    scene.objects[0].scale = np.array(scale)
    for mode in ("phong", "gouraud", "flat"):
        assert "normal" not in _keys(renderer, scene, mode).fast


def test_the_geometry_shader_path_keeps_the_safe_normal():
    assert fast_normalizations("flat", "geometry", (1.0, 10.0), 1.0, 1.0) == frozenset()


def test_faces_whose_vertex_normals_can_cancel_keep_the_safe_normal_in_phong():
    faces = np.array([[0, 1, 2]])
    opposite = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    assert interpolation_floor(opposite, faces) == 0.0
    close = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8], [0.6, 0.0, 0.8]])
    bound = interpolation_floor(close, faces)
    b = np.random.default_rng(3).dirichlet(np.ones(3), 20000)  # barycentrics: the oracle
    assert 0.85 < bound <= np.linalg.norm(b @ close, axis=1).min()
    assert "normal" not in fast_normalizations("phong", "vertex", (1.0, 10.0), 1.0, 0.0)
    assert "normal" in fast_normalizations("phong", "vertex", (1.0, 10.0), 1.0, 0.9)


def test_fast_and_safe_programs_draw_the_same_image(renderer, monkeypatch):
    """The fast forms change no pixel of a plain scene (safe forced by denying the proof)."""
    scene = make_scene([POINT])
    renderer.load(scene)
    fast = {m: renderer.render(DrawRequest(m, (64, 48))).color.astype(int)
            for m in ("flat", "gouraud", "phong")}
    monkeypatch.setattr(renderer_module, "fast_normalizations", lambda *a: frozenset())
    for mode, image in fast.items():
        safe = renderer.render(DrawRequest(mode, (64, 48))).color.astype(int)
        assert not renderer.active_keys[0].fast
        assert np.abs(safe - image).max() <= 1, mode
        assert image.std() > 1
