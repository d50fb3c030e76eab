"""Every valid scene renders in every mode, as the float64 reference says (issue #19).

The scene features that change which program or draw path runs (tests/support/structure.py:
lights and their count up to 16, specular off per light and per material, n = 0, emission,
two-sided, mesh sources, normals and crease angle, transforms, multisampling, specialised
or uber programs, flat's two paths, the narrow-view CPU path) are enumerated as a covering
array: every pair of values occurs, and lights x mode x two-sided x specular is complete.
Each row is rendered by the image program the user gets (not a diagnostic variant) and
compared with the mesh ray-cast oracle (tests/support/meshcast.py) at the suite's
tolerance: at least 99.5 % of the compared pixels within 2/255, no NaN, no black where
lit. A hypothesis strategy draws further random valid scenes from the same space.
"""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.render.renderer import Renderer
from app.render.request import RenderOptions
from app.scene.parse import parse_scene
from tests.support import meshcast
from tests.support import structure as ss

ROWS = ss.covering_rows()


def test_the_rows_cover_every_pair_and_the_complete_factors():
    assert ss.uncovered(ROWS) == set()
    complete = {tuple(r[f] for f in ss.COMPLETE) for r in ROWS}
    assert len(complete) == np.prod([len(ss.FACTORS[f]) for f in ss.COMPLETE])
    assert ss.covering_rows() == ROWS  # deterministic


def test_the_covering_check_finds_a_missing_pair():
    rows = [dict(r) for r in ROWS if not (r["mesh"] == "glb" and r["view"] == "narrow")]
    assert ("mesh", "glb", "view", "narrow") in ss.uncovered(rows)


@pytest.fixture(scope="module")
def mesh_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("structure-meshes")


def load(gl_ctx, row: ss.Row, folder) -> Renderer:
    """A renderer with the row's options, its scene loaded (a narrow view aimed at the
    object's vertex nearest the eye)."""
    options = RenderOptions(shaders=row["shaders"], flat_path=row["flat_path"])
    r = Renderer(gl_ctx, options=options)
    try:
        data = ss.scene_dict(row, folder)
        r.load(parse_scene(data, "<structure>", folder))
        if row["view"] == "narrow":
            data["camera"] = ss.narrow_camera(np.array(data["camera"]["eye"]), r.world_points())
            r.load(parse_scene(data, "<structure>", folder))
    except BaseException:
        r.release()
        raise
    return r


def check(renderer: Renderer, mode: str) -> str:
    """The image program's render at the rows' size against the oracle: '' or the problem."""
    return meshcast.compare(renderer, mode, ss.SIZE)


@pytest.mark.slow
@pytest.mark.parametrize("row", [r for _, r in ss.rows_by_id(ROWS)],
                         ids=[i for i, _ in ss.rows_by_id(ROWS)])
def test_a_row_of_the_structure_space_renders_as_the_reference(gl_ctx, mesh_folder, row):
    r = load(gl_ctx, row, mesh_folder)
    try:
        problem = check(r, row["mode"])
        assert not problem, f"{row}: {problem}"
        if row["view"] == "narrow":
            assert r.eye_draw.eye_faces > 0, "the narrow view did not take the exact path"
        uber = all(k.uber for k in r.active_keys)
        assert uber == (row["shaders"] == "uber")
    finally:
        r.release()


def test_flat_one_sided_directional_matte_draws(gl_ctx, mesh_folder):
    """The scene that crashed (KeyError 'in_center': the image program reads no centroid),
    in the fast loop too."""
    row = next(r for r in ROWS if (r["lights"], r["mode"], r["two_sided"], r["specular"])
               == ("directional", "flat", False, "off-material"))
    row = dict(row, flat_path="vertex", view="ordinary", samples=0)
    r = load(gl_ctx, row, mesh_folder)
    try:
        assert check(r, "flat") == ""
    finally:
        r.release()


# ---------------------------------------------------------------- random valid scenes

RANDOM = settings(max_examples=30, deadline=None, derandomize=True, database=None,
                  suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
unit = st.floats(0.0, 1.0)
rgb = st.lists(st.floats(0.0, 1.2), min_size=3, max_size=3)


@st.composite
def random_light(draw) -> dict:
    kind = draw(st.sampled_from(["directional", "point", "spot"]))
    light = {"type": kind, "ambient": draw(st.lists(st.floats(0.0, 0.2), min_size=3, max_size=3)),
             "diffuse": draw(rgb), "specular": draw(st.one_of(st.just([0.0] * 3), rgb)),
             "enabled": draw(st.booleans() | st.just(True))}
    if kind != "point":
        light["direction"] = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
            lambda v: max(map(abs, v)) > 0.05))
    if kind != "directional":
        light["position"] = draw(st.lists(st.floats(-5, 5), min_size=3, max_size=3))
        light["attenuation"] = draw(st.lists(st.floats(0.0, 0.5), min_size=3, max_size=3))
    if kind == "spot":
        light["cutoff"] = draw(st.floats(5.0, 90.0))
        light["beam_width"] = draw(st.floats(0.0, 90.0))
    return light


@st.composite
def random_row(draw) -> tuple[ss.Row, list[dict], list[float]]:
    row = {f: draw(st.sampled_from(levels)) for f, levels in ss.FACTORS.items()}
    lights = draw(st.lists(random_light(), min_size=0, max_size=16))
    rotate = draw(st.lists(st.floats(-180.0, 180.0), min_size=3, max_size=3))
    return row, lights, rotate


@pytest.mark.slow
@RANDOM
@given(drawn=random_row())
def test_random_valid_scenes_render_as_the_reference(gl_ctx, mesh_folder, drawn):
    row, lights, rotate = drawn
    data = ss.scene_dict(row, mesh_folder)
    data["light"], data["object"][0]["rotate"] = lights, rotate
    r = Renderer(gl_ctx, options=RenderOptions(shaders=row["shaders"], flat_path=row["flat_path"]))
    try:
        r.load(parse_scene(data, "<random>", mesh_folder))
        if row["view"] == "narrow":
            data["camera"] = ss.narrow_camera(np.array(data["camera"]["eye"]), r.world_points())
            r.load(parse_scene(data, "<random>", mesh_folder))
        problem = check(r, row["mode"])
        assert not problem or problem.startswith("only"), f"{row} {lights}: {problem}"
    finally:
        r.release()


def test_a_wrong_image_fails_the_check(gl_ctx, mesh_folder, monkeypatch):
    """The check can fail: a renderer whose flat image is Phong's is caught."""
    row = dict(ROWS[0], mode="flat", lights="point", view="ordinary", samples=0, mesh="sphere")
    r = load(gl_ctx, row, mesh_folder)
    try:
        real = r.render
        monkeypatch.setattr(r, "render", lambda req: real(replace(req, modes="phong")))
        assert check(r, "flat") != ""
    finally:
        r.release()
