"""The analytic ray-cast reference (app/reference/raycast.py).

- At hand-placed pixels its hit point and normal are the ones worked out here
  from the camera's field of view and the shape's implicit equation, and its
  colour is `shade()` of exactly those.
- On the GPU, Phong at high tessellation converges to it, and its error falls
  as the tessellation grows.
"""

import math

import numpy as np
import pytest

from app.bench.metrics import interior
from app.reference.lighting import shade, to_8bit
from app.reference.raycast import raycast
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest
from app.scene.frame import prepare_frame
from app.scene.parse import parse_scene

LIGHTS = [
    {"type": "point", "position": [2.0, 3.0, 4.0], "ambient": [0.05, 0.05, 0.05],
     "diffuse": [0.7, 0.7, 0.8], "specular": [1.0, 1.0, 1.0], "attenuation": [1.0, 0.05, 0.0]},
    {"type": "spot", "position": [-2.0, 2.0, 3.0], "direction": [0.5, -0.5, -0.7], "cutoff": 25.0,
     "beam_width": 12.0, "diffuse": [0.8, 0.6, 0.4], "specular": [0.9, 0.8, 0.6]},
]
MATERIAL = {"ambient": [0.3, 0.2, 0.2], "diffuse": [0.8, 0.3, 0.25], "specular": [0.8, 0.8, 0.8],
            "shininess": 64.0}
FOV = 40.0


def scene(obj: dict, eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0),
          two_sided: bool = True):
    return parse_scene({
        "camera": {"eye": list(eye), "target": list(target), "up": list(up), "fov_y": FOV,
                   "near": 0.5, "far": 20.0},
        "render": {"two_sided": two_sided, "background": [0.1, 0.2, 0.3]},
        "light": LIGHTS, "object": [dict(obj, material=MATERIAL)],
    })


def eye_ray(x: int, y: int, size: tuple[int, int]) -> np.ndarray:
    """gluPerspective's ray through pixel centre (x + 0.5, y + 0.5), row 0 at the top, by hand."""
    w, h = size
    t = math.tan(math.radians(FOV) / 2)
    return np.array([(2 * (x + 0.5) / w - 1) * t * w / h, (1 - 2 * (y + 0.5) / h) * t, -1.0])


def expected_colour(sc, size, p, n):
    frame = prepare_frame(sc, sc.camera, size[0] / size[1])
    return shade(p, n, frame.lights, sc.objects[0].material)


def test_centre_pixel_hits_the_spheres_nearest_point():
    size = (101, 81)  # odd: pixel (50, 40)'s centre is on the view axis
    sc = scene({"mesh": "sphere"})
    ref = raycast(sc, size)
    p, n = np.array([0.0, 0.0, -4.0]), np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(ref.position[40, 50], p, atol=1e-12)
    np.testing.assert_allclose(ref.normal[40, 50], n, atol=1e-12)
    colour = expected_colour(sc, size, p, n)
    np.testing.assert_allclose(ref.colour[40, 50], colour, atol=1e-12)
    assert (ref.color[40, 50] == to_8bit(colour)).all()
    # a corner ray misses: background, not covered
    assert not ref.covered[0, 0] and (ref.color[0, 0] == to_8bit(np.array([0.1, 0.2, 0.3]))).all()


@pytest.mark.parametrize("pixel", [(64, 40), (84, 28), (44, 52), (88, 22)])
def test_rotated_ellipsoid_pixels_match_the_implicit_equation_solved_by_hand(pixel):
    size = (128, 80)
    centre, radii, angle = np.array([0.2, -0.1, 0.0]), np.array([1.5, 0.8, 0.6]), math.radians(30)
    sc = scene({"mesh": "sphere", "translate": centre.tolist(), "rotate": [0.0, 0.0, 30.0],
                "scale": radii.tolist()})
    ref = raycast(sc, size)
    # the view is a translation by -5 along z: the ellipsoid's centre is at c - (0, 0, 5)
    c = centre - np.array([0.0, 0.0, 5.0])
    rot = np.array([[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0],
                    [0, 0, 1]])
    d = eye_ray(*pixel, size)
    # |S^-1 R^T (t d - c)|^2 = 1, a quadratic in t; nearest root
    a_vec, b_vec = (rot.T @ d) / radii, (rot.T @ -c) / radii
    a, b, k = a_vec @ a_vec, 2 * a_vec @ b_vec, b_vec @ b_vec - 1
    t = (-b - math.sqrt(b * b - 4 * a * k)) / (2 * a)
    p = t * d
    n = rot @ ((rot.T @ (p - c)) / radii**2)  # the gradient of the implicit function
    n /= np.linalg.norm(n)
    x, y = pixel
    assert ref.covered[y, x]
    np.testing.assert_allclose(ref.position[y, x], p, atol=1e-10)
    np.testing.assert_allclose(ref.normal[y, x], n, atol=1e-10)
    np.testing.assert_allclose(ref.colour[y, x], expected_colour(sc, size, p, n), atol=1e-10)


def test_torus_top_of_the_tube_and_the_hole():
    size = (81, 81)
    major, minor = 1.0, 0.35
    # straight above the tube's top point (R, r, 0), looking down -y
    sc = scene({"mesh": "torus", "major_radius": major, "minor_radius": minor},
               eye=(major, 5.0, 0.0), target=(major, 0.0, 0.0), up=(0.0, 0.0, -1.0))
    ref = raycast(sc, size)
    p, n = np.array([0.0, 0.0, -(5.0 - minor)]), np.array([0.0, 0.0, 1.0])  # world +y is eye +z
    np.testing.assert_allclose(ref.position[40, 40], p, atol=1e-9)
    np.testing.assert_allclose(ref.normal[40, 40], n, atol=1e-9)
    np.testing.assert_allclose(ref.colour[40, 40], expected_colour(sc, size, p, n), atol=1e-9)
    # the hole's centre (world origin) is at eye x = -R, depth 5: no hit there
    ndc_x = -major / (5.0 * math.tan(math.radians(FOV) / 2))
    assert not ref.covered[40, int((ndc_x + 1) / 2 * size[0])]


def test_torus_hits_lie_on_the_surface_along_each_ray():
    size = (96, 72)
    sc = scene({"mesh": "torus", "rotate": [60.0, 20.0, 0.0]}, eye=(0.0, 1.0, 4.0))
    ref = raycast(sc, size)
    frame = prepare_frame(sc, sc.camera, size[0] / size[1])
    to_object = np.linalg.inv(frame.objects[0].model_view)
    q = ref.position[ref.covered] @ to_object[:3, :3].T + to_object[:3, 3]
    major, minor = 1.0, 0.35  # BUILTIN_PARAMS defaults
    residual = (q**2).sum(1) + major**2 - minor**2
    residual = residual**2 - 4 * major**2 * (q[:, 0] ** 2 + q[:, 2] ** 2)
    assert ref.covered.sum() > 1000 and np.abs(residual).max() < 1e-9
    # each hit is on its pixel's ray: the position is parallel to the ray direction
    ys, xs = np.nonzero(ref.covered)
    rays = np.array([eye_ray(x, y, size) for x, y in zip(xs[::50], ys[::50], strict=True)])
    cross = np.cross(rays, ref.position[ys[::50], xs[::50]])
    assert np.abs(cross).max() < 1e-9


@pytest.mark.parametrize("two_sided", [True, False])
def test_from_inside_an_ellipsoid_two_sided_lighting_uses_minus_n(two_sided):
    sc = scene({"mesh": "sphere", "scale": [8.0, 6.0, 9.0]}, two_sided=two_sided)
    ref = raycast(sc, (40, 30))
    facing = np.einsum("...i,...i->...", ref.normal, -ref.position)
    assert ref.covered.all()  # every ray leaves the solid
    assert (facing > 0).all() if two_sided else (facing < 0).all()


def test_shapes_without_an_analytic_form_are_refused():
    with pytest.raises(ValueError, match="no analytic form for shape 'cube'"):
        raycast(scene({"mesh": "cube"}), (8, 8))


SIZE = (192, 144)
ELLIPSOID = {"mesh": "sphere", "rotate": [20.0, 35.0, 10.0], "scale": [1.3, 0.8, 1.0]}


def gpu_against_reference(renderer: Renderer, obj: dict, mode: str = "phong") -> dict:
    sc = scene(obj, eye=(0.0, 1.0, 4.5))
    ref = raycast(sc, SIZE)
    renderer.load(sc)
    t = renderer.render(DrawRequest(mode, SIZE, outputs={TARGETS}, count_fragments=True))
    inside = interior(ref.covered, t.covered)
    diff = np.abs(ref.color.astype(int) - t.color.astype(int))[inside].max(axis=1)
    return {"mean": diff.mean(), "within2": np.mean(diff <= 2), "max": diff.max(),
            "position": np.abs(ref.position - t.position[..., :3])[inside].max(),
            "mismatch": int(np.sum(ref.covered ^ t.covered)), "interior": int(inside.sum())}


@pytest.fixture
def renderer(gl_ctx):
    r = Renderer(gl_ctx)
    yield r
    r.release()


@pytest.mark.parametrize("obj", [
    dict(ELLIPSOID, segments=512, rings=256),
    {"mesh": "torus", "rotate": [60.0, 20.0, 0.0], "segments": 512, "rings": 256},
], ids=["ellipsoid", "torus"])
def test_gpu_phong_at_high_tessellation_matches_the_reference(renderer, obj):
    e = gpu_against_reference(renderer, obj)
    # float32 on the GPU, a 260k-face mesh against the exact surface: within
    # one 8-bit step almost everywhere, never more than 3
    assert e["interior"] > 5000
    assert e["mean"] < 0.05 and e["within2"] > 0.999 and e["max"] <= 3
    assert e["position"] < 2e-3  # eye-space units; the object is ~2 across
    assert e["mismatch"] <= 10  # silhouette pixels only: same pixel centres, same camera


def test_phong_error_falls_with_tessellation(renderer):
    errors = [gpu_against_reference(renderer, dict(ELLIPSOID, segments=2 * r, rings=r))
              for r in (6, 16, 48, 144)]
    means = [e["mean"] for e in errors]
    assert all(a > b for a, b in zip(means, means[1:], strict=False)), means
    mismatches = [e["mismatch"] for e in errors]
    assert mismatches[0] > mismatches[-1], mismatches


def test_a_band_of_pixel_rays_is_those_rows_of_the_whole_bit_for_bit():
    """The viewer casts a reference in bands of rows: each band's rays (only its rows are
    made) must be the whole image's, so the banded reference is the whole one."""
    from app.reference.raycast import pixel_rays

    projection = np.array([[1.31, 0, 0.02, 0], [0, 1.74, -0.01, 0], [0, 0, -1.0004, -0.02],
                           [0, 0, -1.0, 0]])
    size = (97, 61)
    whole = pixel_rays(projection, size)
    for rows in (slice(0, 1), slice(5, 12), slice(55, 61), slice(60, 70)):
        assert np.array_equal(pixel_rays(projection, size, rows), whole[rows])
