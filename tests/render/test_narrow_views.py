"""Views the float32 pipeline cannot carry, drawn exactly (app/render/clip.py): narrow
fov_y and a ground plane across a small near plane.

Oracles are analytic: each pixel's ray in eye space, written here from fov_y and the
aspect ratio, hits the cube face z = 1 or the plane y = 0 at a point computed in
float64; coverage is where that point lies on the surface, colours are the numpy
lighting equation at that point (Phong), at the face centroid (flat) or interpolated
there from the corners' colours (Gouraud: barycentric in the face's own plane, as a
perspective-correct rasteriser interpolates).
"""

import numpy as np
import pytest

from app.reference.lighting import shade, to_8bit
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest, RenderOptions
from app.scene.parse import parse_scene
from tests.support.numerics import TOL, f32_light, f32_material

SIZE = (64, 48)
EYE = np.array([0.3, 0.2, 4.0])  # looking down -z at the cube's face z = 1, 3 units away
POINT_LIGHT = {"type": "point", "position": [0.3, 0.2, 1.02], "attenuation": [1.0, 0.0, 0.0],
               "ambient": [0.05, 0.05, 0.05], "diffuse": [0.8, 0.7, 0.6],
               "specular": [1.0, 1.0, 1.0]}
MATERIAL = {"ambient": [0.2, 0.2, 0.2], "diffuse": [0.6, 0.5, 0.4], "specular": [0.8, 0.8, 0.8],
            "shininess": 30.0}


@pytest.fixture(params=["vertex", "geometry"])
def renderer(gl_ctx, request):
    r = Renderer(gl_ctx, options=RenderOptions(flat_path=request.param))
    yield r
    r.release()


def rays(fov_y: float, size=SIZE) -> np.ndarray:
    """(H, W, 3) eye-space directions through pixel centres, z = -1 (row 0 at the top)."""
    w, h = size
    t = np.tan(np.radians(fov_y) / 2)
    x = ((np.arange(w) + 0.5) / w * 2 - 1) * t * w / h
    y = (1 - (np.arange(h) + 0.5) / h * 2) * t
    return np.stack(np.broadcast_arrays(x[None, :], y[:, None], -1.0), axis=-1)


def cube_scene(fov_y: float, target=(0.3, 0.2), lights=(), near=1.0):
    return parse_scene({"camera": {"eye": [target[0], target[1], 4.0],
                                   "target": [target[0], target[1], 0.0],
                                   "fov_y": fov_y, "near": near, "far": 10.0},
                        "light": list(lights),
                        "object": [{"mesh": "cube", "material": MATERIAL}]})


def pixel_width(fov_y: float, depth: float, size=SIZE) -> float:
    return 2 * depth * np.tan(np.radians(fov_y) / 2) / size[1]


@pytest.mark.parametrize("fov_y", [1e-5, 1e-7, 1e-10])
@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_a_face_filling_a_narrow_view_covers_every_pixel_where_the_rays_hit_it(renderer, fov_y,
                                                                             mode):
    renderer.load(cube_scene(fov_y))
    t = renderer.render(DrawRequest(mode, SIZE, outputs={TARGETS}, count_fragments=True))
    assert t.covered.all()
    if mode != "flat":  # flat's position target holds the face centroid
        hit = rays(fov_y) * 3.0  # eye space; the face z = 1 is 3 units in front of the eye
        err = np.abs(t.position[..., :2].astype(np.float64) - hit[..., :2]).max()
        assert err < 0.05 * pixel_width(fov_y, 3.0), err
    assert renderer.eye_draw.clipped_faces > 0  # it took the exact path


@pytest.mark.parametrize("fov_y", [1e-7, 1e-10])
def test_a_cube_corner_in_a_narrow_view_is_covered_exactly_up_to_its_edges(renderer, fov_y):
    """The face's corner (1, 1, 1) a few pixels from the centre: covered iff the ray hits
    x < 1 and y < 1 on the face (pixels within 1 % of a pixel of an edge not compared)."""
    px = pixel_width(fov_y, 3.0)
    target = (1 - 6.3 * px, 1 - 4.6 * px)
    renderer.load(cube_scene(fov_y, target))
    hit = rays(fov_y) * 3.0 + np.array([*target, 4.0])  # world space, on z = 1
    inside = (hit[..., 0] < 1) & (hit[..., 1] < 1)
    margin = np.minimum(np.abs(hit[..., 0] - 1), np.abs(hit[..., 1] - 1)) > 0.01 * px
    for mode in ("flat", "gouraud", "phong"):
        covered = renderer.render(DrawRequest(mode, SIZE, outputs={TARGETS}, count_fragments=True)).covered
        assert np.array_equal(covered[margin], inside[margin]), mode
        assert 0 < inside.sum() < inside.size


@pytest.mark.parametrize("subdivisions, height", [(1, 1.0), (64, 0.02)])
def test_a_ground_plane_across_a_small_near_plane_covers_what_the_rays_hit(renderer, subdivisions,
                                                                           height):
    """A 2e4-unit plane under the eye, near = 1e-4: two triangles whose far corners are ~1e8
    view widths out once the near plane cuts them; or a 64x64 grid seen from 0.02 up, whose
    cells at the eye's feet cross the near plane in view, beside cells drawn as usual
    (no crack where the two meet)."""
    size = (160, 120)
    renderer.load(parse_scene({
        "camera": {"eye": [0.1, height, 0.2], "target": [0.1, height * 0.6, -10.0],
                   "fov_y": 50.0, "near": 1e-4, "far": 1e3},
        "object": [{"mesh": "plane", "subdivisions": subdivisions, "scale": [1e4, 1.0, 1e4]}]}))
    frame = renderer.frame(None, size[0] / size[1])
    d = rays(50.0, size) @ frame.view[:3, :3]  # world-space directions (rows times R = R^T d)
    down = d[..., 1] < 0
    depth = np.where(down, height / -np.where(down, d[..., 1], -1.0), np.inf)  # eye z = -1 rays
    expect = depth < 1e3
    steady = np.abs(depth - 1e3) > 50.0  # the far plane's row is left out
    for mode in ("flat", "gouraud", "phong"):
        covered = renderer.render(DrawRequest(mode, size, outputs={TARGETS}, count_fragments=True)).covered
        assert np.array_equal(covered[steady], expect[steady]), (mode, (covered != expect).sum())
    assert 0 < expect.sum() < expect.size
    assert renderer.eye_draw.eye_faces > 0


def _face_hits(fov_y: float) -> tuple[np.ndarray, np.ndarray]:
    """Eye-space hit points on the face z = 1 and its eye-space normal."""
    return rays(fov_y) * 3.0, np.broadcast_to([0.0, 0.0, 1.0], (*SIZE[::-1], 3))


def _agree(image: np.ndarray, reference: np.ndarray) -> None:
    diff = np.abs(image.astype(int) - to_8bit(reference).astype(int)).max(axis=-1)
    assert np.mean(diff <= TOL) >= 0.995, diff.max()


@pytest.mark.parametrize("fov_y", [1e-6, 1e-9])
def test_phong_and_flat_in_a_narrow_view_match_the_reference(renderer, fov_y):
    renderer.load(cube_scene(fov_y, lights=[POINT_LIGHT]))
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    lights = [f32_light(light) for light in frame.lights]
    material = f32_material(renderer.scene.objects[0].material)
    p, n = _face_hits(fov_y)
    _agree(renderer.render(DrawRequest("phong", SIZE)).color, shade(p, n, lights, material))
    # flat: each triangle of the face lit once at its centroid (eye space), same normal
    mesh, mv = renderer.meshes[0], frame.objects[0].model_view
    face = next(f for f in mesh.faces if np.allclose(mesh.positions[f][:, 2], 1.0)
                and _contains(mesh.positions[f], EYE[:2]))
    centroid = mesh.positions[face].mean(axis=0) @ mv[:3, :3].T + mv[:3, 3]
    flat = shade(centroid[None], np.array([[0.0, 0.0, 1.0]]), lights, material)[0]
    _agree(renderer.render(DrawRequest("flat", SIZE)).color, np.broadcast_to(flat, p.shape))


def test_gouraud_in_a_narrow_view_interpolates_the_corners_colours_never_relit(renderer):
    """A point light 0.02 above the view's centre: relit there (as new clip vertices would
    be) the view is the highlight; Gouraud must show the corners' colours interpolated."""
    fov_y = 1e-6
    renderer.load(cube_scene(fov_y, lights=[POINT_LIGHT]))
    frame = renderer.frame(None, SIZE[0] / SIZE[1])
    lights = [f32_light(light) for light in frame.lights]
    material = f32_material(renderer.scene.objects[0].material)
    mesh, mv = renderer.meshes[0], frame.objects[0].model_view
    face = next(f for f in mesh.faces if np.allclose(mesh.positions[f][:, 2], 1.0)
                and _contains(mesh.positions[f], EYE[:2]))
    corners = mesh.positions[face]
    colours = shade(corners @ mv[:3, :3].T + mv[:3, 3], np.tile([0.0, 0.0, 1.0], (3, 1)),
                    lights, material)
    p, n = _face_hits(fov_y)
    b = _barycentric(corners[:, :2], p[..., :2] + EYE[:2])
    reference = b @ colours
    relit = shade(p, n, lights, material)
    assert np.abs(to_8bit(relit).astype(int) - to_8bit(reference).astype(int)).max() > 20
    _agree(renderer.render(DrawRequest("gouraud", SIZE)).color, reference)


def test_the_common_case_draws_without_cpu_clipping(renderer):
    """A framed scene in every mode: the float64 bound passes, nothing runs on the CPU."""
    renderer.load(parse_scene({"object": [{"mesh": "sphere"}, {"mesh": "cube",
                                                              "translate": [2.5, 0, 0]}]}))
    for mode in ("flat", "gouraud", "phong"):
        renderer.render(DrawRequest(mode, SIZE))
        renderer.render(DrawRequest(mode, SIZE, outputs={TARGETS}, count_fragments=True))
    assert renderer.eye_draw.draws == 0 and renderer.eye_draw.clipped_faces == 0


def _contains(tri: np.ndarray, xy: np.ndarray) -> bool:
    return bool((_barycentric(tri[:, :2], xy) >= -1e-12).all())


def _barycentric(tri: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(..., 3) barycentric coordinates of 2-D points in a 2-D triangle, float64."""
    a, b, c = tri
    m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
    uv = np.linalg.solve(m, (np.asarray(xy) - a)[..., None].reshape(-1, 2).T).T
    uv = uv.reshape(*np.shape(xy)[:-1], 2)
    return np.concatenate([1 - uv.sum(axis=-1, keepdims=True), uv], axis=-1)


def test_a_mirrored_object_in_a_narrow_view_is_covered_in_every_mode(renderer):
    scene = cube_scene(1e-8)
    scene.objects[0].scale = np.array([-1.0, 1.0, 1.0])  # the face z = 1 stays where it was
    renderer.load(scene)
    for mode in ("flat", "gouraud", "phong"):
        shot = renderer.render(DrawRequest(mode, SIZE, outputs={TARGETS}))
        assert shot.covered.all(), mode


def test_clipping_cuts_a_shared_edge_at_the_same_point_for_both_its_triangles():
    """Oracle: the two triangles' new vertices on their shared edge, compared bit for bit."""
    from app.geometry.transforms import perspective
    from app.render.clip import GUARD, clip_mesh

    projection = perspective(1e-6, 1.0, 1.0, 10.0)
    half = np.tan(np.radians(1e-6) / 2) * 3.0  # half the view at depth 3
    a, b = [-1e5 * half, -0.3 * half, -3.0], [1e5 * half, 0.7 * half, -3.0]  # far past the band
    rows = np.array([a, b, [0.0, 5 * half, -3.0], [0.0, -5 * half, -3.0]])
    rows, tris, cut = clip_mesh(rows, np.array([[0, 1, 2], [1, 0, 3]]), projection, False)
    assert cut == 2

    def on_edge(points):  # points of the line ab, keyed by their exact bytes
        u, v = points[:, :2] - np.array(a[:2]), np.array(b[:2]) - np.array(a[:2])
        d = u[:, 0] * v[1] - u[:, 1] * v[0]
        return {p.tobytes() for p in points[np.abs(d) < 1e-12 * half * half * 1e5]}
    first, second = rows[np.unique(tris[:len(tris) // 2])], rows[np.unique(tris[len(tris) // 2:])]
    shared = on_edge(first) & on_edge(second)
    assert len(shared) == 2  # the edge's two cuts at the guard band, bit-identical
    x_over_w = [np.frombuffer(p)[0] / 3.0 / (np.tan(np.radians(1e-6) / 2)) for p in shared]
    assert np.allclose(np.abs(x_over_w), GUARD)
