"""Adaptive quality: the choice against an exhaustive search, budgets, determinism, laziness.

Frame times here come from a deterministic work-count oracle (no timed tests):
a frame costs its faces plus its lighting evaluations, each counted by a real
draw. Auto sees that cost only at its two timed levels, as it would real
times, and the exhaustive search sees it at every candidate.
"""

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from app.adaptive import decimate
from app.adaptive import session as session_module
from app.adaptive.choose import (
    Candidate,
    CostModel,
    cheapest_within,
    check_budget,
    check_frame_budget,
    most_accurate_within,
)
from app.adaptive.ladder import ladder
from app.adaptive.session import Session
from app.bench.auto_bench import auto_scene
from app.errors import ShadelabError
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest
from app.scene.parse import parse_scene
from tests.support import cli

SIZE = (64, 48)
MODE_WEIGHT = {"flat": 1.0, "gouraud": 1.5, "phong": 4.0}  # per evaluation


def work_ms(renderer: Renderer, mode, size=SIZE) -> float:
    renderer.render(DrawRequest(mode, size))
    s = renderer.stats
    return 1e-3 * (s.faces + MODE_WEIGHT.get(s.mode, 1.0) * s.evaluations) + 0.2


def work_timer(renderers, modes, camera=None):
    return {k: {m: work_ms(r, m) for m in modes} for k, r in renderers.items()}


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


# ------------------------------------------------------------ the pure decision

def test_cheapest_within_probes_in_cost_order_and_stops_at_the_first_within():
    cands = [Candidate(m, lv, 100 * (lv + 1)) for lv in range(3) for m in ("flat", "phong")]
    cost = {c: c.faces * (1 if c.mode == "flat" else 3) for c in cands}
    errors = {c: 0.3 / (c.level + 1) / (3 if c.mode == "phong" else 1) for c in cands}
    probed = []

    def error(c):
        probed.append(c)
        return errors[c]

    choice, within = cheapest_within(cands, cost.get, error, 0.06)
    assert within and errors[choice] <= 0.06
    assert choice == min((c for c in cands if errors[c] <= 0.06), key=cost.get)
    assert len(probed) < len(cands) and probed[-1] == choice


def test_no_candidate_within_the_budget_gives_the_most_accurate_and_says_so():
    cands = [Candidate("flat", 0, 10), Candidate("phong", 1, 50)]
    choice, within = cheapest_within(cands, lambda c: c.faces, lambda c: 0.5 / c.faces, 0.001)
    assert not within and choice == cands[1]


def test_most_accurate_within_minimises_the_worst_error_that_fits():
    a = [(Candidate("flat", 0, 1), 1.0, 0.3), (Candidate("phong", 1, 9), 5.0, 0.01)]
    b = [(Candidate("flat", 0, 1), 1.0, 0.2), (Candidate("phong", 1, 9), 5.0, 0.05)]
    assert most_accurate_within([a, b], 10.0) == [a[1][0], b[1][0]]
    assert most_accurate_within([a, b], 6.0) == [a[1][0], b[0][0]]  # worst 0.2, not 0.3
    assert most_accurate_within([a, b], 1.5) is None


def test_the_cost_line_passes_through_its_samples_and_never_falls_with_faces():
    model = CostModel.through({"phong": [(100, 2.0), (1100, 4.0)], "flat": [(100, 3.0), (1100, 1.0)]})
    assert model.predict(Candidate("phong", 0, 600)) == pytest.approx(3.0)
    assert model.predict(Candidate("flat", 0, 5000)) == pytest.approx(2.0)  # noise: flat line


@pytest.mark.parametrize("bad", [-0.1, 0.0, 1.5, math.nan, math.inf])
def test_bad_error_budgets_are_refused(bad):
    with pytest.raises(ShadelabError, match="--budget"):
        check_budget(bad)


@pytest.mark.parametrize("bad", [-1.0, 0.0, math.nan])
def test_bad_frame_budgets_are_refused(bad):
    with pytest.raises(ShadelabError, match="--frame-budget"):
        check_frame_budget(bad)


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


def test_a_session_builds_only_the_levels_it_times_or_probes(gl_ctx, mesh_dir):
    session = Session(gl_ctx, auto_scene("bunny.ply", 3.0, 32.0, mesh_dir), SIZE, work_timer)
    try:
        decision = session.decide(budget=1.0)  # the cheapest candidate already meets it
        last = len(session.ladders[0]) - 1
        assert set(session.renderers) == {(0, 0), (0, last)}
        # the cheapest, and (refinement) each other mode's level 0: nothing above is probed
        assert 1 <= decision.choices[0].probes <= 3
        assert {c.level for _, c in session._errors} == {0}
        assert sum(lv.built for lv in session.ladders[0]) == 2
    finally:
        session.release()
    assert session.renderers == {}


# ------------------------------------------------------------ auto against the exhaustive search

def _cases(mesh_dir: Path):
    scenes = [auto_scene(s, d, n, mesh_dir) for s in ("sphere", "torus") for d in (3.0, 8.0)
              for n in (8.0, 256.0)]
    return scenes + [auto_scene("suzanne.ply", 3.0, 64.0, mesh_dir)]


@pytest.mark.slow
def test_auto_meets_the_budget_and_the_exhaustive_cost_in_95_percent_of_cases(gl_ctx, mesh_dir):
    within = cheap = feasible = 0
    for scene in _cases(mesh_dir):
        session = Session(gl_ctx, scene, SIZE, work_timer)
        try:
            costs = {c: work_ms(session.renderer(0, c.level), c.mode) for c in session.candidates(0)}
            for budget in (0.03, 0.06, 0.12):
                choice = session.decide(budget).choices[0]
                c = Candidate(choice.mode, choice.level, choice.faces)
                ok = [k for k in costs if session.error(0, k) <= budget]
                if not ok:
                    continue
                feasible += 1
                within += session.error(0, c) <= budget
                cheap += costs[c] <= 1.1 * min(costs[k] for k in ok)
        finally:
            session.release()
    assert feasible >= 15
    assert within >= 0.95 * feasible
    assert cheap >= 0.95 * feasible


@pytest.mark.parametrize("refine", [1.0, session_module.REFINE])
def test_candidates_the_cost_line_misorders_are_timed_directly(gl_ctx, monkeypatch, refine):
    """Gouraud's ladder ends are slow, so its two-point line over-predicts the middle: at
    level 2 it is predicted above Phong (within REFINE) but is cheaper. Without refinement
    (REFINE 1) auto takes Phong; with it, the truly cheaper Gouraud. Errors are given:
    this is the choosing, not the probing."""
    monkeypatch.setattr(session_module, "REFINE", refine)
    session = Session(gl_ctx, auto_scene("sphere", 3.0, 64.0, Path.cwd()), SIZE, None)
    faces = [lv.faces for lv in session.ladders[0]]
    ends = (0, len(faces) - 1)

    def true_ms(lv: int, mode: str) -> float:
        if mode == "gouraud":
            return 1.0 + 2e-4 * faces[lv] + (1.5 if lv in ends else 0.0)
        return {"flat": 3.0, "phong": 2.0}[mode] + 3e-4 * faces[lv]

    session.timer = lambda rs, modes, camera=None: {lv: {m: true_ms(lv, m) for m in modes} for lv in rs}
    monkeypatch.setattr(session, "error", lambda i, c: 0.01 if c.level >= 2 else 0.5)
    monkeypatch.setattr(session, "_probe_units", lambda i, c: iter(()))
    try:
        choice = session.decide(budget=0.05).choices[0]
    finally:
        session.release()
    assert (choice.mode, choice.level) == (("phong", 2) if refine == 1.0 else ("gouraud", 2))
    if refine > 1.0:  # the choice carries its measured ms, not the line's prediction (2.69)
        assert choice.predicted_ms == pytest.approx(true_ms(2, "gouraud"))


def test_the_same_inputs_give_the_same_choice(gl_ctx):
    scene = auto_scene("sphere", 3.0, 64.0, Path.cwd())
    choices = []
    for _ in range(2):
        session = Session(gl_ctx, scene, SIZE, work_timer)
        try:
            choices.append([(c.mode, c.level) for c in session.decide(0.05).choices])
        finally:
            session.release()
    assert choices[0] == choices[1]


def test_the_frame_budget_is_respected_and_one_below_every_choice_is_an_error(gl_ctx):
    session = Session(gl_ctx, auto_scene("sphere", 3.0, 64.0, Path.cwd()), SIZE, work_timer)
    try:
        loose = session.decide(frame_budget=1e6).choices[0]
        assert loose.predicted_error == min(session.error(0, c) for c in session.candidates(0))
        tight = session.decide(frame_budget=3.0).choices[0]
        assert tight.predicted_ms <= 3.0 and tight.predicted_error >= loose.predicted_error
        with pytest.raises(ShadelabError, match="--frame-budget 0.01: object.0. alone"):
            session.decide(frame_budget=0.01)
    finally:
        session.release()


def test_verify_measures_the_final_image_within_the_budget(gl_ctx):
    session = Session(gl_ctx, auto_scene("sphere", 5.0, 64.0, Path.cwd()), SIZE, work_timer)
    try:
        decision = session.decide(0.05)
        checked = session.verify(decision)
        assert checked["reference"] == "raycast"
        assert checked["objects"][0] == pytest.approx(decision.choices[0].predicted_error)
        assert checked["objects"][0] <= 0.05
    finally:
        session.release()


def test_probes_see_the_multisampling_the_image_will_have(gl_ctx, mesh_dir):
    errors = []
    for samples in (0, 4):
        scene = auto_scene("suzanne.ply", 0.0, 32.0, mesh_dir)
        scene.render.samples = samples
        session = Session(gl_ctx, scene, SIZE, work_timer)
        try:  # full detail in Phong: the only error left is the silhouette's aliasing
            errors.append(session.error(0, Candidate("phong", len(session.ladders[0]) - 1, 0)))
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
        # flat: the face index in the normal's w is constant per face; Phong's normals vary
        left_n = targets.normal[:, :SIZE[0] // 2][targets.covered[:, :SIZE[0] // 2]]
        assert len(np.unique(left_n[:, :3].round(5), axis=0)) <= faces
        assert len(np.unique(targets.normal[:, SIZE[0] // 2:][right][:, :3].round(5), axis=0)) > faces
        with pytest.raises(ValueError, match="1 modes for 2 objects"):
            r.render(DrawRequest(("flat",), SIZE))
    finally:
        r.release()


# ------------------------------------------------------------ the command line

def _scene_file(tmp_path: Path) -> Path:
    path = tmp_path / "ball.toml"
    path.write_text('[camera]\neye = [0.0, 1.0, 4.0]\n[render]\nsize = [48, 36]\n'
                    '[[object]]\nmesh = "sphere"\nmaterial = { shininess = 64.0 }\n')
    return path


def shadelab(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """As a user runs it (in-process runs would leave the API's shared context behind)."""
    return cli.shadelab(*args, cwd=cwd, env=cli.cli_env(SHADELAB_CACHE=str(cwd / "cache")))


@pytest.mark.slow
def test_render_auto_writes_the_image_and_its_sidecar(tmp_path):
    import json

    done = shadelab("render", "ball.toml", "--mode", "auto", "--budget", "0.08", "--verify",
                    "--out", "auto.png", cwd=_scene_file(tmp_path).parent)
    assert done.returncode == 0, done.stderr
    side = json.loads((tmp_path / "auto.json").read_text())
    assert (tmp_path / "auto.png").is_file() and side["budget"] == {"kind": "error", "flip": 0.08}
    obj = side["objects"][0]
    assert obj["mode"] in ("flat", "gouraud", "phong") and obj["measured_error"] <= 0.08
    assert side["measured_frame_ms"] > 0 and side["decision_ms"]["total"] > 0
    said = [x for x in done.stdout.splitlines() if x.startswith("object[0] sphere: ")]
    assert len(said) == 1 and said[0].startswith(f"object[0] sphere: {obj['mode']}, {obj['lod']} ")
    assert f"measured {obj['measured_error']:.4f}" in said[0] and "frame: " in done.stdout


@pytest.mark.parametrize("args, message", [
    (["--mode", "auto", "--budget", "nan"], "--budget nan"),
    (["--mode", "auto", "--budget", "-0.1"], "--budget -0.1"),
    (["--mode", "auto", "--budget", "1.5"], "--budget 1.5"),
    (["--mode", "auto", "--frame-budget", "0"], "--frame-budget 0: must be finite"),
    (["--mode", "auto", "--frame-budget", "inf"], "--frame-budget inf: must be finite"),
    (["--mode", "auto", "--frame-budget", "1e-9"], "--frame-budget 1e-09: object[0] alone"),
    (["--mode", "phong", "--budget", "0.05"], "go with --mode auto (not --mode phong)"),
    (["--mode", "auto", "--budget", "0.05", "--frame-budget", "9"], "give one budget"),
])
@pytest.mark.slow
def test_bad_budgets_are_one_line_and_exit_2(tmp_path, args, message):
    done = shadelab("render", "ball.toml", *args, "--out", "x.png", cwd=_scene_file(tmp_path).parent)
    err = done.stderr.strip()
    assert done.returncode == 2 and message in err and "\n" not in err, err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.slow
def test_bench_scene_writes_every_mode_and_level_per_object_and_image(tmp_path, mesh_dir):
    import csv
    import json

    from app.bench import main as bench_main

    scene = tmp_path / "two.toml"
    scene.write_text('[camera]\neye = [0.0, 0.5, 5.0]\n[render]\nsize = [48, 36]\n'
                     '[[object]]\nmesh = "sphere"\ntranslate = [-1.0, 0.0, 0.0]\n'
                     f'[[object]]\nmesh = "{mesh_dir / "suzanne.ply"}"\ntranslate = [1.0, 0.0, 0.0]\n')
    out = tmp_path / "out"
    assert bench_main([str(scene), "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "scene.csv").open()))
    loaded = parse_scene({"object": [{"mesh": "sphere"}, {"mesh": str(mesh_dir / "suzanne.ply")}]})
    sphere, suzanne = (len(ladder(o)) for o in loaded.objects)
    assert len(rows) == 3 * (sphere + suzanne + max(sphere, suzanne))  # 3 modes per level
    by = {(r["scope"], r["mode"], int(r["level"])): float(r["object_flip"]) for r in rows}
    assert by[("object[0]", "phong", sphere - 1)] < by[("object[0]", "flat", 0)]
    notes = json.loads((out / "scene.json").read_text())["meta"]["references"]["48x36"]
    assert notes["object[0]"] == {"kind": "raycast"}
    assert notes["object[1]"]["kind"] == "supersampled 2x2"
    assert notes["object[1]"]["convergence"]["against"] == 4
    assert 0 <= notes["object[1]"]["convergence"]["flip"] < 0.5
    assert all((out / f).is_file() for f in ("scene.md", "pareto-object0.png", "pareto-image.png"))
    # the summary picks, per scope, the cheapest measured row within the budget (0.05)
    md = (out / "scene.md").read_text()
    for scope in ("object[0]", "object[1]", "image"):
        within = [r for r in rows if r["scope"] == scope and float(r["object_flip"]) <= 0.05]
        line = next(x for x in md.splitlines() if x.startswith(f"- 48x36 {scope}: "))
        if within:
            best = min(within, key=lambda r: float(r["ms_median"]))
            assert line.startswith(f"- 48x36 {scope}: {best['mode']}, {best['lod']}: "), line
        else:
            assert line.endswith("no mode or level meets it"), line


@pytest.mark.slow
def test_bench_takes_a_mesh_file_as_its_scene(tmp_path, mesh_dir):
    import csv

    from app.bench import main as bench_main

    out = tmp_path / "out"
    assert bench_main([str(mesh_dir / "suzanne.ply"), "--sizes", "48x36", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "scene.csv").open()))
    assert {r["scope"] for r in rows} == {"object[0]", "image"}
    assert {r["mode"] for r in rows} == {"flat", "gouraud", "phong"}


@pytest.mark.parametrize("phong_extra, chosen", [(0.03, "phong"), (0.2, "gouraud")])
def test_of_candidates_timed_within_tie_the_most_accurate_is_chosen(gl_ctx, monkeypatch,
                                                                   phong_extra, chosen):
    """Gouraud and Phong at level 2 are both inside the budget and timed directly: Phong
    3 % dearer is a tie (TIE 5 %), and its lower error wins; 20 % dearer, Gouraud does."""
    session = Session(gl_ctx, auto_scene("sphere", 3.0, 64.0, Path.cwd()), SIZE, None)
    faces = [lv.faces for lv in session.ladders[0]]

    def true_ms(lv: int, mode: str) -> float:
        base = {"flat": 5.0, "gouraud": 1.0, "phong": 1.0 + phong_extra}[mode]
        return base * (1.0 + faces[lv] / faces[2]) / 2

    session.timer = lambda rs, modes, camera=None: {lv: {m: true_ms(lv, m) for m in modes} for lv in rs}
    errors = {"gouraud": 0.03, "phong": 0.01, "flat": 0.5}
    monkeypatch.setattr(session, "error", lambda i, c: errors[c.mode] if c.level >= 2 else 0.5)
    monkeypatch.setattr(session, "_probe_units", lambda i, c: iter(()))
    try:
        choice = session.decide(budget=0.05).choices[0]
    finally:
        session.release()
    assert session_module.TIE == 0.05
    assert (choice.mode, choice.level) == (chosen, 2)


def test_a_frame_budget_counts_the_frame_overhead_once_not_per_object(gl_ctx):
    """Each object's frame alone counts what any frame costs (the timer's `overhead`): the
    whole frame counts it once, so with 3 objects a frame budget fits 2 overheads more than
    the sum of the objects' frames alone."""
    scene = parse_scene({
        "camera": {"eye": [0.0, 0.0, 6.0], "target": [0.0, 0.0, 0.0]},
        "object": [{"mesh": "icosphere", "translate": [x, 0.0, 0.0]} for x in (-1.5, 0.0, 1.5)]})

    class Timer:
        def __call__(self, renderers, modes, camera=None):
            return work_timer(renderers, modes)

        def overhead(self, renderer, camera=None):
            assert renderer is session.renderers[(0, 0)]
            return 0.2  # work_timer's own constant per frame

    plain = Session(gl_ctx, scene, SIZE, work_timer)
    session = Session(gl_ctx, scene, SIZE, Timer())
    try:
        loose = plain.decide(frame_budget=1e6)
        got = session.decide(frame_budget=1e6)
        assert got.predicted_frame_ms == pytest.approx(loose.predicted_frame_ms - 2 * 0.2)
        cheapest = sum(min(plain.cost_model(i).predict(c) for c in plain.candidates(i))
                       for i in range(3))
        with pytest.raises(ShadelabError):  # the sum alone does not fit ...
            plain.decide(frame_budget=cheapest - 0.3)
        fits = session.decide(frame_budget=cheapest - 0.3)  # ... less the 2 shared overheads
        assert fits.predicted_frame_ms <= cheapest - 0.3
    finally:
        plain.release()
        session.release()
