"""Adaptive quality: the search, the cost model, the choice against an exhaustive search,
budgets, determinism, laziness.

Costs come from the cost model (app/adaptive/cost.py), arithmetic on what a frame draws,
so these tests time nothing; errors are real probes against the ray cast or the
supersampled reference.
"""

import math
import random
import threading
from pathlib import Path

import numpy as np
import pytest

from app.adaptive import decimate
from app.adaptive.choose import (
    DEFAULT_LOCAL_BUDGET,
    Candidate,
    check_budget,
    check_frame_budget,
    check_local_budget,
    lowest_within,
    most_accurate_within,
)
from app.adaptive.cost import DEFAULT, CostModel, Cover, ObjectWork
from app.adaptive.ladder import ladder
from app.adaptive.session import Session
from app.bench.auto_scenes import auto_scene
from app.errors import ShadelabError
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest
from app.scene.parse import parse_scene

SIZE = (64, 48)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


# ------------------------------------------------------------ the pure search

def _search(cands, cost, inside):
    """Drive lowest_within; the answer and the candidates it asked about."""
    asked, gen = [], lowest_within(cands, cost)
    try:
        c = next(gen)
        while True:
            asked.append(c)
            c = gen.send(inside(c))
    except StopIteration as done:
        return done.value, asked


@pytest.mark.parametrize("seed", range(40))
def test_the_bisection_finds_the_cheapest_candidate_inside_with_few_probes(seed):
    """Oracle: the cheapest inside by brute force, on random ladders whose errors fall with
    the level and whose costs rise with it."""
    rnd = random.Random(seed)
    levels = rnd.randint(1, 7)
    cands = [Candidate(m, lv, 10 * 4 ** lv) for m in ("flat", "gouraud", "phong") for lv in range(levels)]
    weight = {m: rnd.uniform(0.5, 3.0) for m in ("flat", "gouraud", "phong")}
    cost = {c: weight[c.mode] * c.faces + rnd.uniform(0, 1) for c in cands}
    first = {m: rnd.randint(0, levels) for m in weight}  # a mode's lowest level inside (levels: none)
    inside = {c: c.level >= first[c.mode] for c in cands}
    best, asked = _search(cands, cost.get, inside.get)
    feasible = [c for c in cands if inside[c]]
    if not feasible:
        assert best is None
    else:
        assert best == min(feasible, key=lambda c: (cost[c], c.mode, c.level))
    assert len(set(asked)) <= 3 * math.ceil(math.log2(levels + 1))


def test_most_accurate_within_minimises_the_worst_error_that_fits():
    a = [(Candidate("flat", 0, 1), 1.0, 0.3), (Candidate("phong", 1, 9), 5.0, 0.01)]
    b = [(Candidate("flat", 0, 1), 1.0, 0.2), (Candidate("phong", 1, 9), 5.0, 0.05)]
    assert most_accurate_within([a, b], 10.0) == [a[1][0], b[1][0]]
    assert most_accurate_within([a, b], 6.0) == [a[1][0], b[0][0]]  # worst 0.2, not 0.3
    assert most_accurate_within([a, b], 1.5) is None


@pytest.mark.parametrize("bad", [-0.1, 0.0, 1.5, math.nan, math.inf])
def test_bad_error_budgets_are_refused(bad):
    with pytest.raises(ShadelabError, match="--budget"):
        check_budget(bad)
    with pytest.raises(ShadelabError, match="--local-budget"):
        check_local_budget(bad)


@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan])
def test_bad_frame_budgets_are_refused(bad):
    with pytest.raises(ShadelabError, match="--frame-budget"):
        check_frame_budget(bad)


# ------------------------------------------------------------ the cost model

def test_a_frame_counts_its_own_cost_once_however_many_objects():
    model = CostModel({"frame": 1.0, "pixel": 1e-6, "phong:F": 1e-3, "phong:S": 2e-4})
    one = ObjectWork("phong", 100, 1, Cover(1000.0, 1.0))
    size = (100, 100)
    assert model.frame_ms(size, []) == pytest.approx(1.0 + 0.01)
    assert model.alone_ms(size, one) == pytest.approx(1.01 + 0.1 + 0.2)
    assert model.frame_ms(size, [one, one, one]) == pytest.approx(1.01 + 3 * 0.3)


def test_the_default_model_ranks_modes_and_levels_as_work_does():
    """More faces, more pixels or more lights never cost less; Phong's fragments cost more
    than Gouraud's."""
    size = (320, 240)
    base = ObjectWork("gouraud", 1000, 1, Cover(20000.0, 1.0))
    variants = [ObjectWork("gouraud", 4000, 1, base.cover), ObjectWork("gouraud", 1000, 3, base.cover),
                ObjectWork("gouraud", 1000, 1, Cover(60000.0, 1.0)), ObjectWork("phong", 1000, 1, base.cover)]
    for v in variants:
        assert DEFAULT.alone_ms(size, v) > DEFAULT.alone_ms(size, base)


def test_the_cover_is_the_area_the_faces_cover(gl_ctx):
    """Oracle: a square seen face-on covers its rendered pixels (one side, inside the view;
    the pixels on its edges count by the rasteriser's rule: 2 % at this size)."""
    from app.adaptive.cost import screen_cover

    scene = parse_scene({"camera": {"eye": [0.0, 3.0, 0.001], "target": [0.0, 0.0, 0.0], "fov_y": 60.0},
                         "object": [{"mesh": "plane", "subdivisions": 4}]})
    r = Renderer(gl_ctx)
    try:
        r.load(scene)
        shot = r.render(DrawRequest("phong", (256, 192), outputs={TARGETS}))
        cover = screen_cover(r, None, (256, 192))
    finally:
        r.release()
    assert cover.on_screen == 1.0
    assert cover.area == pytest.approx(shot.covered.sum(), rel=0.025)


def test_a_kept_calibration_is_read_back_and_a_bad_one_is_the_default(tmp_path):
    from app.adaptive import cost

    fitted = CostModel({"frame": 2.0, "phong:F": 1e-4}, "calibrated now")
    assert cost.load_model("llvmpipe") is cost.DEFAULT  # nothing kept
    cost.store_model(fitted, "llvmpipe", {"date": "today"})
    assert cost.load_model("llvmpipe").coefficients == fitted.coefficients
    assert cost.load_model("another GPU") is cost.DEFAULT  # another renderer's is not ours
    for text in ("{not json", '{"format": 1, "gl_renderer": "llvmpipe", "coefficients": {"frame": -1}}',
                 '{"format": 1, "gl_renderer": "llvmpipe", "coefficients": [1, 2]}'):
        cost.model_path().write_text(text)
        assert cost.load_model("llvmpipe") is cost.DEFAULT


# ------------------------------------------------------------ levels of detail

def test_decimation_is_cached_per_content_and_ratio(mesh_dir, tmp_path, monkeypatch):
    import fast_simplification

    src = tmp_path / "bunny.ply"
    src.write_bytes((mesh_dir / "bunny.ply").read_bytes())
    first = decimate.decimated(src, 0.25)
    from app.geometry.mesh_io import load_mesh_file

    faces = len(load_mesh_file(first).faces)
    assert 0.2 * 16301 < faces < 0.3 * 16301
    assert load_mesh_file(first).normals is None  # recomputed with the object's options
    monkeypatch.setattr(fast_simplification, "simplify", lambda *a, **k: pytest.fail("decimated twice"))
    assert decimate.decimated(src, 0.25) == first  # a second run reads the cache
    renamed = tmp_path / "other-name.ply"
    src.rename(renamed)
    assert decimate.decimated(renamed, 0.25) == first  # keyed by content, not name


def test_a_mesh_ladder_decimates_nothing_until_a_level_is_asked_for(mesh_dir):
    scene = auto_scene("fandisk.obj", 3.0, 32.0, mesh_dir)
    levels = ladder(scene.objects[0])
    assert [lv.faces for lv in levels] == sorted(lv.faces for lv in levels)
    assert not any(lv.built for lv in levels)
    assert not decimate.cache_dir().exists()
    obj = levels[1].object()
    assert levels[1].built and obj.normals == "computed"
    assert obj.crease_angle == scene.objects[0].crease_angle
    assert len(list((decimate.cache_dir() / "lod").iterdir())) == 1


def test_a_session_builds_only_the_levels_it_probes(gl_ctx, mesh_dir):
    session = Session(gl_ctx, auto_scene("bunny.ply", 3.0, 32.0, mesh_dir), SIZE)
    try:
        decision = session.decide(budget=1.0, local_budget=1.0)  # the cheapest level meets it
        built = {lv for _, lv in session.renderers}
        probed = {c.level for _, c in session.levels.probes}
        assert built == probed and len(built) < len(session.ladders[0])
        assert decision.choices[0].probes == len(session.levels.probes) < len(session.candidates(0))
    finally:
        session.release()
    assert session.renderers == {}


# ------------------------------------------------------------ auto against the exhaustive search

def _cases(mesh_dir: Path):
    scenes = [auto_scene(s, d, n, mesh_dir) for s in ("sphere", "torus") for d in (3.0, 8.0)
              for n in (8.0, 256.0)]
    return scenes + [auto_scene("suzanne.ply", 3.0, 64.0, mesh_dir)]


@pytest.mark.slow
def test_auto_is_the_cheapest_inside_both_budgets_of_an_exhaustive_search(gl_ctx, mesh_dir):
    """Oracle: every candidate probed, the cheapest (by the same cost model) inside both
    budgets; the bisection assumes a mode's error falls with its level, so it must agree in
    at least 95 % of the cases, and always be inside when something is."""
    same = feasible = 0
    for scene in _cases(mesh_dir):
        session = Session(gl_ctx, scene, SIZE)
        try:
            for budget in (0.03, 0.06, 0.12):
                choice = session.decide(budget).choices[0]
                inside = [c for c in session.candidates(0) if session.error(0, c) <= budget
                          and session.errors(0, c)["local"] <= DEFAULT_LOCAL_BUDGET]
                if not inside:
                    assert not choice.within_budget
                    continue
                feasible += 1
                best = min(inside, key=lambda c: session.predicted_ms(0, c))
                assert choice.within_budget and choice.predicted_error <= budget
                same += (choice.mode, choice.level) == (best.mode, best.level)
        finally:
            session.release()
    assert feasible >= 15 and same >= 0.95 * feasible


def test_the_same_inputs_give_the_same_choice_also_on_a_loaded_machine(gl_ctx):
    """Three decisions, one while two threads keep the cores busy: one choice and the same
    figures (nothing is timed)."""
    scene = auto_scene("sphere", 3.0, 64.0, Path.cwd())
    stop = threading.Event()

    def burn() -> None:
        x = np.random.default_rng(0).random((300, 300))
        while not stop.is_set():
            x = x @ x.T / 300.0

    got = []
    for loaded in (False, True, False):
        threads = [threading.Thread(target=burn) for _ in range(2 if loaded else 0)]
        for t in threads:
            t.start()
        session = Session(gl_ctx, scene, SIZE)
        try:
            d = session.decide(0.05)
            got.append([(c.mode, c.level, c.predicted_error, c.predicted_ms) for c in d.choices])
        finally:
            session.release()
            stop.set()
            for t in threads:
                t.join()
            stop.clear()
    assert got[0] == got[1] == got[2]


def test_the_frame_budget_is_respected_and_one_below_every_choice_is_an_error(gl_ctx):
    session = Session(gl_ctx, auto_scene("sphere", 3.0, 64.0, Path.cwd()), SIZE)
    try:
        loose = session.decide(frame_budget=1e6).choices[0]
        assert loose.predicted_error == min(session.error(0, c) for c in session.candidates(0))
        cheapest = min(session.predicted_ms(0, c) for c in session.candidates(0))
        tight = session.decide(frame_budget=cheapest * 1.05).choices[0]
        assert tight.predicted_ms <= cheapest * 1.05 and tight.predicted_error >= loose.predicted_error
        with pytest.raises(ShadelabError, match="--frame-budget 0.01: object.0. alone"):
            session.decide(frame_budget=0.01)
    finally:
        session.release()


def test_a_frame_budget_counts_the_frame_once_for_many_objects(gl_ctx):
    """Three objects each fitting alone: the frame's own cost counts once in the sum, so a
    budget the three frames alone would exceed can fit."""
    scene = parse_scene({
        "camera": {"eye": [0.0, 0.0, 6.0], "target": [0.0, 0.0, 0.0]},
        "object": [{"mesh": "icosphere", "translate": [x, 0.0, 0.0]} for x in (-1.5, 0.0, 1.5)]})
    session = Session(gl_ctx, scene, SIZE)
    try:
        cheapest = [min(session.predicted_ms(i, c) for c in session.candidates(i)) for i in range(3)]
        shared = session.model.frame_ms(SIZE, [])
        budget = sum(cheapest) - shared  # under the sum of the frames alone
        fits = session.decide(frame_budget=budget)
        assert fits.predicted_frame_ms <= budget + 1e-9
        alone = sum(c.predicted_ms for c in fits.choices)
        assert fits.predicted_frame_ms == pytest.approx(alone - 2 * shared)
    finally:
        session.release()


def test_probes_see_the_multisampling_the_image_will_have(gl_ctx, mesh_dir):
    errors = []
    for samples in (0, 4):
        scene = auto_scene("suzanne.ply", 0.0, 32.0, mesh_dir)
        scene.render.samples = samples
        session = Session(gl_ctx, scene, SIZE)
        try:  # full detail in Phong: the only error left is the silhouette's aliasing
            errors.append(session.error(0, session.levels.phong_full(0)))
        finally:
            session.release()
    assert errors[1] < 0.7 * errors[0]


# ------------------------------------------------------------ a mode per object

def test_each_object_is_drawn_in_its_own_mode(gl_ctx):
    scene = parse_scene({
        "camera": {"eye": [0.0, 0.0, 6.0], "target": [0.0, 0.0, 0.0]},
        "object": [{"mesh": "icosphere", "subdivisions": 1, "translate": [-1.2, 0.0, 0.0]},
                   {"mesh": "icosphere", "subdivisions": 1, "translate": [1.2, 0.0, 0.0]}]})
    r = Renderer(gl_ctx)
    try:
        r.load(scene)
        targets = r.render(DrawRequest(("flat", "phong"), SIZE, outputs={TARGETS}, count_fragments=True))
        faces = r.gpu_meshes[0].face_count
        right = targets.covered[:, SIZE[0] // 2:]  # the second object's pixels
        # flat lights each of the first's faces once; Phong each fragment of the second that
        # passed the depth test: its covered pixels, plus at most one earlier layer (convex)
        phong = r.stats.evaluations - faces
        assert int(right.sum()) <= phong <= 2 * int(right.sum())
        assert r.stats.per == "mixed" and r.stats.mode == "flat,phong"
        left_n = targets.normal[:, :SIZE[0] // 2][targets.covered[:, :SIZE[0] // 2]]
        assert len(np.unique(left_n[:, :3].round(5), axis=0)) <= faces
        assert len(np.unique(targets.normal[:, SIZE[0] // 2:][right][:, :3].round(5), axis=0)) > faces
        with pytest.raises(ValueError, match="1 modes for 2 objects"):
            r.render(DrawRequest(("flat",), SIZE))
    finally:
        r.release()
