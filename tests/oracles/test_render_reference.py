"""Every shading mode against the float64 numpy reference, pixel by pixel.

- Phong: the float targets hold the eye-space position and normal each
  fragment was shaded with; the reference shades the same inputs in float64,
  and the inputs themselves are checked against the geometry.
- Gouraud: the reference lights every vertex in float64 on the CPU; a tiny
  test-only program lets GL interpolate those colours over the same triangles.
- Flat: the float target holds the face index; the reference lights each
  face's centroid with its face normal, computed on the CPU from the vertices.

Tolerance: at least 99.5 % of covered pixels within 2/255 (float32 on the GPU
against float64 here; pow() at high exponents and the spot's edge are where
the last bits differ).
"""

import dataclasses

import numpy as np
import pytest

from app.reference.lighting import shade, to_8bit
from app.render.renderer import Renderer
from app.render.request import FLAT_PATHS, TARGETS, DrawRequest, RenderOptions
from app.scene.parse import parse_scene
from tests.support.numerics import eye_positions, flat_faces, rasterise_vertex_colours

SIZE = (160, 120)
TOL, SHARE = 2, 0.995

LIGHTS = {
    "directional": [{"type": "directional", "direction": [0.3, -0.6, -1.0],
                     "ambient": [0.1, 0.1, 0.1], "diffuse": [0.8, 0.7, 0.6],
                     "specular": [0.9, 0.9, 0.9]}],
    "point": [{"type": "point", "position": [1.5, 2.0, 2.5], "attenuation": [0.5, 0.1, 0.05],
               "ambient": [0.05, 0.05, 0.05], "diffuse": [1.0, 0.9, 0.8],
               "specular": [1.0, 1.0, 1.0]}],
    "spot": [{"type": "spot", "position": [-1.0, 2.5, 2.0], "direction": [0.35, -0.8, -0.6],
              "cutoff": 25.0, "beam_width": 12.0, "attenuation": [1.0, 0.05, 0.0],
              "ambient": [0.1, 0.1, 0.1], "diffuse": [0.9, 0.8, 0.5],
              "specular": [1.0, 1.0, 1.0]}],
}
# f_att's clamp at 1 matters here: c1 + c3·d² crosses 1 across the object
LIGHTS["point_clamped"] = [dict(LIGHTS["point"][0], attenuation=[0.2, 0.0, 0.045])]
LIGHTS["mixed"] = LIGHTS["directional"] + LIGHTS["point"] + LIGHTS["spot"]
# Structures the specialised programs strip code for: no specular (Is = 0), no attenuation
# (c = (1, 0, 0)), the headlight (no lights at all), a disabled light (not drawn).
LIGHTS["matte_unattenuated"] = [dict(LIGHTS["directional"][0], specular=[0, 0, 0]),
                                dict(LIGHTS["point"][0], attenuation=[1, 0, 0], specular=[0, 0, 0])]
LIGHTS["headlight"] = []
LIGHTS["one_disabled"] = LIGHTS["point"] + [dict(LIGHTS["spot"][0], enabled=False)]

SHAPES = {
    "sphere": {"mesh": "sphere", "segments": 40, "rings": 20},
    "torus": {"mesh": "torus", "segments": 40, "rings": 16},
}


def make_scene(lights: list, shape: str = "sphere", scale=(1.4, 0.8, 1.0),
               rotate=(20.0, 35.0, 10.0), shininess: float = 40.0, two_sided: bool = True):
    obj = dict(SHAPES[shape], rotate=list(rotate), scale=list(scale),
               material={"ambient": [0.3, 0.2, 0.2], "diffuse": [0.8, 0.3, 0.25],
                         "specular": [0.7, 0.7, 0.7], "emission": [0.02, 0.0, 0.05],
                         "shininess": shininess})
    return parse_scene({
        "camera": {"eye": [0.0, 1.2, 4.5], "target": [0, 0, 0], "fov_y": 40.0},
        "render": {"size": list(SIZE), "two_sided": two_sided},
        "light": lights, "object": [obj],
    })


@pytest.fixture(params=["specialised", "uber"])
def renderer(gl_ctx, request):
    """Every comparison runs with the scene's generated programs and with the uber program."""
    r = Renderer(gl_ctx, options=RenderOptions(shaders=request.param))
    yield r
    r.release()


def assert_matches(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> None:
    assert mask.sum() > 1500, "the object covers too few pixels for a meaningful test"
    diff = np.abs(image.astype(int) - to_8bit(reference).astype(int)).max(axis=-1)[mask]
    share = float(np.mean(diff <= TOL))
    assert share >= SHARE, f"only {share:.4%} of covered pixels within {TOL}/255 (max {diff.max()})"


def inverse_transpose(model_view: np.ndarray) -> np.ndarray:
    """The textbook normal matrix, written independently of app.geometry.transforms."""
    return np.linalg.inv(model_view[:3, :3]).T


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("lights", LIGHTS)
def test_phong_matches_reference(renderer, lights, shape):
    scene = make_scene(LIGHTS[lights], shape)
    renderer.load(scene)
    t = renderer.render(DrawRequest("phong", outputs={TARGETS}, count_fragments=True))
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    mask = t.covered
    p, n = t.position[..., :3].astype(np.float64), t.normal[..., :3].astype(np.float64)
    reference = shade(p, n, frame.lights, scene.objects[0].material)
    assert_matches(t.color, reference, mask)
    # The shaded inputs are the geometry's: unit normals, points on the tessellated surface
    # (every covered point maps back inside the object's bounding box).
    np.testing.assert_allclose(np.linalg.norm(n[mask], axis=-1), 1.0, atol=1e-5)
    obj = np.linalg.inv(frame.objects[0].model_view) @ np.c_[p[mask], np.ones(mask.sum())].T
    lo, hi = renderer.meshes[0].positions.min(0), renderer.meshes[0].positions.max(0)
    assert ((obj[:3].T >= lo - 1e-3) & (obj[:3].T <= hi + 1e-3)).all()


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("lights", LIGHTS)
def test_gouraud_matches_reference(renderer, gl_ctx, lights, shape):
    scene = make_scene(LIGHTS[lights], shape)
    renderer.load(scene)
    # single-sampled, as the oracle rasterises (multisampling blends silhouette pixels)
    image = renderer.render(DrawRequest("gouraud", samples=0)).color
    of = renderer.frame(None, SIZE[0] / SIZE[1]).objects[0]
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    mesh, material = renderer.meshes[0], scene.objects[0].material
    p = mesh.positions @ of.model_view[:3, :3].T + of.model_view[:3, 3]
    n = mesh.normals @ inverse_transpose(of.model_view).T
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    front = shade(p, n, frame.lights, material)
    back = shade(p, -n, frame.lights, material)
    # GL interpolates the CPU's vertex colours over the same triangles (a test-only program)
    oracle, mask = rasterise_vertex_colours(gl_ctx, mesh, of, front, back, SIZE)
    diff = np.abs(image.astype(int) - to_8bit(oracle).astype(int)).max(axis=-1)[mask]
    assert mask.sum() > 1500
    assert np.mean(diff <= TOL) >= SHARE, f"max diff {diff.max()}"


def flat_reference(renderer, scene) -> np.ndarray:
    """Per-face colour by the suite's flat-mode rule (tests/support/numerics.py: flat_faces),
    in float64 eye space."""
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    of, mesh = frame.objects[0], renderer.meshes[0]
    centroid, n = flat_faces(eye_positions(mesh, of), mesh.faces, of.mirrored, scene.render.two_sided,
                             mesh.positions)
    return shade(centroid, n, frame.lights, scene.objects[0].material)


@pytest.fixture
def on_flat_path(renderer, flat_path):
    """The module's renderer drawing flat by `flat_path`, set back to the default after."""
    default = renderer.options
    renderer.options = dataclasses.replace(default, flat_path=flat_path)
    yield renderer
    renderer.options = default


@pytest.mark.parametrize("flat_path", FLAT_PATHS)
@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("lights", LIGHTS)
def test_flat_matches_reference_and_has_one_colour_per_face(on_flat_path, lights, shape):
    assert_flat_matches(on_flat_path, make_scene(LIGHTS[lights], shape))


def _plane_from_behind(two_sided: bool):
    """An open plane tilted away from the eye: only its back is seen."""
    scene = make_scene(LIGHTS["mixed"], rotate=(-110.0, 0.0, 0.0), two_sided=two_sided)
    scene.objects[0].mesh, scene.objects[0].params = "plane", {"subdivisions": 8}
    return scene


# The cases where the sign of the face normal shows: a closed mesh seen from outside
# looks the same one- or two-sided, so the mirror flip shows only one-sided, and the
# two-sided flip only on an open mesh seen from behind.
FLAT_RULE_SCENES = {
    "mirrored one-sided": lambda: make_scene(LIGHTS["mixed"], scale=(-1.4, 0.8, 1.0), two_sided=False),
    "plane from behind two-sided": lambda: _plane_from_behind(True),
    "plane from behind one-sided": lambda: _plane_from_behind(False),
}


@pytest.mark.parametrize("flat_path", FLAT_PATHS)
@pytest.mark.parametrize("case", FLAT_RULE_SCENES)
def test_flat_follows_the_mirror_and_two_sided_rules(on_flat_path, case):
    assert_flat_matches(on_flat_path, FLAT_RULE_SCENES[case]())


def assert_flat_matches(renderer, scene) -> None:
    """Flat against `flat_reference` through the face index, and one colour per face."""
    renderer.load(scene)
    t = renderer.render(DrawRequest("flat", outputs={TARGETS}, count_fragments=True))
    mask = t.covered
    face = t.normal[..., 3][mask].astype(np.int64)
    colours = t.color[mask]
    reference = flat_reference(renderer, scene)[face]
    diff = np.abs(colours.astype(int) - to_8bit(reference).astype(int)).max(axis=-1)
    assert np.mean(diff <= TOL) >= SHARE, f"max diff {diff.max()}"
    # every pixel of a face has exactly that face's colour
    packed = colours.astype(np.int64) @ np.array([1 << 16, 1 << 8, 1])
    order = np.argsort(face, kind="stable")
    face_sorted, packed_sorted = face[order], packed[order]
    starts = np.r_[0, np.flatnonzero(np.diff(face_sorted)) + 1]
    lo = np.minimum.reduceat(packed_sorted, starts)
    hi = np.maximum.reduceat(packed_sorted, starts)
    assert (lo == hi).all()
    assert len(starts) > 100  # many faces visible


def test_the_three_modes_differ_where_the_lecture_says(renderer):
    """Gouraud misses a small sharp highlight that Phong shows; flat shows facets."""
    scene = make_scene(LIGHTS["point"], scale=(1, 1, 1), rotate=(0, 0, 0), shininess=400.0)
    scene.objects[0].params = {"segments": 12, "rings": 6}
    renderer.load(scene)
    images = {m: renderer.render(DrawRequest(m)).color.astype(int) for m in ("flat", "gouraud", "phong")}
    assert images["phong"].max() - images["gouraud"].max() > 40
    assert np.abs(images["flat"] - images["phong"]).mean() > 1.0


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_mirror_transform_keeps_the_lit_side_outside(renderer, mode):
    """A mirroring scale (det < 0) must light the outside, like the unmirrored sphere."""
    lights = LIGHTS["directional"]
    plain = make_scene(lights, scale=(1, 1, 1), rotate=(0, 0, 0), two_sided=False)
    mirrored = make_scene(lights, scale=(-1, 1, 1), rotate=(0, 0, 0), two_sided=False)
    renderer.load(plain)
    a = renderer.render(DrawRequest(mode)).color.astype(int)
    renderer.load(mirrored)
    b = renderer.render(DrawRequest(mode)).color.astype(int)
    # the sphere is symmetric in x, so the mirrored image is the plain one up to facet placement
    assert np.abs(a.mean() - b.mean()) < 2.0
    if mode == "phong":
        assert np.mean(np.abs(a - b) <= 2) > 0.99
