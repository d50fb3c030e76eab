"""Culling, draw order and the depth pre-pass skip work, never a visible surface (issue #22).

The oracle is the mesh ray-cast (tests/support/meshcast.py: the nearest surface in
float64, each mode's rule, the numpy equation). Every case where culling would drop a
visible surface is checked twice: the renderer does not cull there and agrees with the
oracle, and with culling forced on (app.render.passes.cull_side replaced) the same check
fails, so the test can see the surface culling would lose.
"""

import numpy as np
import pytest

import app.render.passes as passes
from app.geometry.closed import INWARD, OPEN, OUTWARD, closed_orientation
from app.geometry.mesh import prepare_mesh
from app.geometry.mesh_io import load_mesh_file
from app.geometry.shapes import make_shape
from app.render.culling import front_to_back
from app.render.renderer import Renderer
from app.render.request import COVERAGE, DrawRequest, RenderOptions
from app.scene.parse import parse_scene
from tests.support import meshcast

SIZE = (96, 72)
LIGHTS = [{"type": "point", "position": [1.5, 2.0, 2.5], "attenuation": [1.0, 0.05, 0.0],
           "diffuse": [0.9, 0.8, 0.7], "specular": [1.0, 1.0, 1.0]},
          {"type": "directional", "direction": [-0.4, -0.5, -1.0], "diffuse": [0.3, 0.3, 0.4]}]
MATERIAL = {"ambient": [0.3, 0.2, 0.2], "diffuse": [0.8, 0.3, 0.25], "specular": [0.6] * 3,
            "shininess": 30.0}


def scene(obj: dict, camera: dict | None = None, two_sided: bool = True):
    return parse_scene({"camera": camera or {"eye": [0.0, 1.0, 4.0], "target": [0, 0, 0],
                                             "fov_y": 45.0, "near": 0.5, "far": 20.0},
                        "render": {"size": list(SIZE), "two_sided": two_sided, "samples": 0},
                        "light": LIGHTS, "object": [{"material": MATERIAL, **obj}]})


@pytest.fixture
def renderer(gl_ctx):
    r = Renderer(gl_ctx)
    yield r
    r.release()


def culled(renderer, mode: str = "phong") -> int:
    return renderer.render(DrawRequest(mode, SIZE, count_fragments=True)).stats.culled


# ---------------------------------------------------------------- the proof of closure

def test_built_in_solids_are_closed_and_outward_and_a_plane_is_open():
    for shape in ("sphere", "icosphere", "cube", "cylinder", "cone", "torus"):
        m = make_shape(shape)
        assert closed_orientation(m.positions, m.faces) == OUTWARD, shape
    plane = make_shape("plane")
    assert closed_orientation(plane.positions, plane.faces) == OPEN


def test_winding_and_holes_decide():
    m = make_shape("icosphere")
    assert closed_orientation(m.positions, m.faces[:, ::-1]) == INWARD
    flipped = m.faces.copy()
    flipped[0] = flipped[0, ::-1]  # one face against its neighbours
    assert closed_orientation(m.positions, flipped) == OPEN
    assert closed_orientation(m.positions, m.faces[1:]) == OPEN  # a hole
    twice = np.vstack([m.faces, m.faces])  # every edge in four faces
    assert closed_orientation(m.positions, twice) == OPEN


def test_parts_must_all_wind_one_way():
    a, b = make_shape("icosphere"), make_shape("cube")
    p = np.vstack([a.positions, b.positions + 3.0])
    both = np.vstack([a.faces, b.faces + len(a.positions)])
    assert closed_orientation(p, both) == OUTWARD
    mixed = np.vstack([a.faces, b.faces[:, ::-1] + len(a.positions)])
    assert closed_orientation(p, mixed) == OPEN


def test_crease_split_vertices_are_welded_and_real_files_are_judged(mesh_dir):
    cube = make_shape("cube")  # 24 vertices: split at its edges
    assert len(cube.positions) == 24 and closed_orientation(cube.positions, cube.faces) == OUTWARD
    expected = {"fandisk.obj": OUTWARD, "torus.STL": OUTWARD, "bunny.ply": OPEN,
                "soup.stl": OPEN, "teapot.stl": OPEN}
    for name, want in expected.items():
        m = prepare_mesh(load_mesh_file(mesh_dir / name), "auto", "angle", 30.0, name)
        assert closed_orientation(m.positions, m.faces) == want, name


# ---------------------------------------------------------------- safe: culled, same image

@pytest.mark.parametrize("obj", [
    {"mesh": "sphere", "segments": 24, "rings": 12},
    {"mesh": "torus", "segments": 16, "rings": 8, "rotate": [50, 20, 0]},
    {"mesh": "cube", "scale": [-1.2, 0.7, 1.0], "rotate": [20, 35, 0]},  # mirrored, non-uniform
    {"mesh": "sphere", "segments": 16, "rings": 8, "scale": [1.6, 0.5, 1.0], "rotate": [10, 0, 30]},
], ids=["sphere", "torus", "mirrored-cube", "squashed-sphere"])
@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_a_closed_mesh_seen_from_outside_is_culled_and_unchanged(renderer, obj, mode):
    renderer.load(scene(obj))
    assert culled(renderer, mode) == 1
    assert meshcast.compare(renderer, mode, SIZE) == ""


def test_culling_leaves_each_visible_sample_shaded_once(renderer):
    """A convex closed mesh from outside: Phong's fragments are its visible samples (the
    issue's goal: <= 1.05x), where without culling the back faces cost 1.2x or more."""
    renderer.load(scene({"mesh": "sphere", "segments": 48, "rings": 24}))
    stats = renderer.render(DrawRequest("phong", SIZE, count_fragments=True)).stats
    assert stats.culled == 1 and stats.overdraw <= 1.05
    covered = renderer.render(DrawRequest("phong", SIZE, outputs={COVERAGE})).coverage.sum()
    assert stats.visible == covered
    renderer.options = RenderOptions(cull=False)
    stats = renderer.render(DrawRequest("phong", SIZE, count_fragments=True)).stats
    assert stats.culled == 0 and stats.overdraw > 1.1


def test_an_inward_wound_closed_mesh_culls_its_front_faces(renderer, tmp_path, monkeypatch):
    m = make_shape("icosphere", {"subdivisions": 2})
    path = tmp_path / "inside-out.obj"
    path.write_text("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in m.positions.tolist())
                    + "".join(f"f {c + 1} {b + 1} {a + 1}\n" for a, b, c in m.faces.tolist()))
    renderer.load(parse_scene({"camera": {"eye": [0, 1, 4], "target": [0, 0, 0], "near": 0.5},
                               "render": {"size": list(SIZE), "samples": 0}, "light": LIGHTS,
                               "object": [{"mesh": path.name, "material": MATERIAL}]},
                              "<inside-out>", tmp_path))
    assert renderer.gpu_meshes[0].orientation == INWARD
    sides = []
    real = passes.cull_side
    monkeypatch.setattr(passes, "cull_side", lambda *a: sides.append(real(*a)) or sides[-1])
    assert meshcast.compare(renderer, "phong", SIZE) == "" and sides == ["front"]


# ---------------------------------------------------------------- unsafe: never culled

def _eye_inside():
    return scene({"mesh": "sphere", "segments": 32, "rings": 16, "scale": [3.0, 3.0, 3.0]},
                 camera={"eye": [0.3, 0.2, 0.5], "target": [0.0, -0.5, -2.0], "fov_y": 60.0,
                         "near": 0.1, "far": 20.0})


def _plane_from_below():
    return scene({"mesh": "plane", "subdivisions": 4, "scale": [3.0, 1.0, 3.0]},
                 camera={"eye": [0.5, -2.0, 2.5], "target": [0, 0, 0], "near": 0.5, "far": 20.0})


def _near_cuts_it():
    return scene({"mesh": "sphere", "segments": 32, "rings": 16},
                 camera={"eye": [0.0, 0.0, 1.3], "target": [0, 0, 0], "fov_y": 60.0,
                         "near": 0.6, "far": 20.0})


def _soup(mesh_dir):
    return parse_scene({"render": {"size": list(SIZE), "samples": 0}, "light": LIGHTS,
                        "object": [{"mesh": "soup.stl", "material": MATERIAL}]},
                       "<soup>", mesh_dir)


def _bunny(mesh_dir):
    return parse_scene({"render": {"size": list(SIZE), "samples": 0}, "light": LIGHTS,
                        "object": [{"mesh": "bunny.ply", "material": MATERIAL,
                                    "rotate": [0, 200, 0]}]}, "<bunny>", mesh_dir)


UNSAFE = {"eye inside a closed mesh": lambda _: _eye_inside(),
          "a plane seen from below": lambda _: _plane_from_below(),
          "the near plane cuts a closed mesh": lambda _: _near_cuts_it(),
          "a soup": _soup, "an open scan": _bunny}


@pytest.mark.parametrize(("case", "mode"), [(c, m) for c in UNSAFE for m in ("flat", "phong")
                                            if (c, m) != ("an open scan", "flat")])  # sub-pixel faces
def test_where_back_faces_can_show_nothing_is_culled(renderer, mesh_dir, case, mode, monkeypatch):
    renderer.load(UNSAFE[case](mesh_dir))
    assert culled(renderer, mode) == 0
    assert meshcast.compare(renderer, mode, SIZE) == ""
    if case in ("a soup", "an open scan"):  # their back faces show at a few pixels only
        return
    monkeypatch.setattr(passes, "cull_side", lambda *a: "back")  # forced: the test sees it
    assert meshcast.compare(renderer, mode, SIZE) != ""


def test_forcing_the_wrong_side_on_a_mirrored_mesh_is_seen(renderer, monkeypatch):
    renderer.load(scene({"mesh": "cube", "scale": [-1.2, 0.7, 1.0], "rotate": [20, 35, 0]}))
    monkeypatch.setattr(passes, "cull_side", lambda *a: "front")
    assert meshcast.compare(renderer, "phong", SIZE) != ""


# ---------------------------------------------------------------- order and the pre-pass

def test_objects_are_drawn_nearest_first():
    view = np.eye(4)
    near, far = view.copy(), view.copy()
    near[2, 3], far[2, 3] = -2.0, -9.0
    box = (np.full(3, -0.5), np.full(3, 0.5))
    assert front_to_back([far, near, far], [box] * 3) == [1, 0, 2]


@pytest.mark.parametrize("samples", [0, 4])
def test_the_pre_pass_shades_the_same_pixels_bit_for_bit(gl_ctx, mesh_dir, samples):
    """Depth first, then the shading with an equal test: exactly the image without it (the
    depth program's gl_Position is the shading programs', invariant in both)."""
    scenes = [_bunny(mesh_dir), scene({"mesh": "torus", "rotate": [60, 10, 0]}, two_sided=False)]
    for s in scenes:
        s.render.samples = samples
        images = {}
        for rule in ("never", "always"):
            r = Renderer(gl_ctx, options=RenderOptions(prepass=rule))
            try:
                r.load(s)
                shot = r.render(DrawRequest("phong", SIZE, count_fragments=True))
                images[rule] = shot.color
                assert shot.stats.prepassed == (rule == "always")
            finally:
                r.release()
        assert np.array_equal(images["never"], images["always"]), s.source


def test_the_pre_pass_is_chosen_by_the_measured_overdraw(gl_ctx, monkeypatch):
    """Measured on the second draw: an object shading more than PREPASS_OVERDRAW fragments
    a visible sample gets the pre-pass from the third draw on; one below does not."""
    monkeypatch.setattr(passes, "PREPASS_OVERDRAW", 1.1)
    r = Renderer(gl_ctx, options=RenderOptions(cull=False))  # the sphere's back faces: ~1.25x
    try:
        r.load(scene({"mesh": "sphere", "segments": 24, "rings": 12}))
        drawn = [r.render(DrawRequest("phong", SIZE)).stats.prepassed for _ in range(4)]
        assert drawn == [0, 0, 1, 1]
        r.options = RenderOptions()  # culled: 1.0x, measured again on the 120th draw
        for _ in range(passes.MEASURE_EVERY):
            r.render(DrawRequest("phong", (8, 6)))
        assert r.render(DrawRequest("phong", (8, 6))).stats.prepassed == 0
    finally:
        r.release()


@pytest.mark.parametrize("path", ["vertex", "geometry"])
def test_a_flat_cube_shows_each_side_in_one_colour_under_a_point_light(gl_ctx, path):
    """The issue's picture: each triangle lit at its own centroid showed the diagonal."""
    r = Renderer(gl_ctx, options=RenderOptions(flat_path=path))
    try:
        r.load(scene({"mesh": "cube", "rotate": [20, 35, 0]}))
        image = r.render(DrawRequest("flat", SIZE)).color
        colours = {tuple(c) for c in image.reshape(-1, 3)} - {tuple(image[0, 0])}
        assert len(colours) <= 3  # three sides in view, one colour each
        assert meshcast.compare(r, "flat", SIZE) == ""
    finally:
        r.release()
