"""A decision in small pieces (issue 14: re-deciding never stalls a frame by more than the
budget): each piece against an independent whole.

Oracles: ꟻLIP of the whole, uncropped image (flip_evaluator itself); the one-shot
ray cast and supersampled render; `decide()` with one timing block per object.
"""

from pathlib import Path

import flip_evaluator
import numpy as np
import pytest

from app.adaptive import reference as ref_module
from app.adaptive.error import flip_map_tiled, flip_tiles
from app.adaptive.reference import reference_pieces, supersampled, with_camera
from app.adaptive.session import Session
from app.bench.auto_bench import auto_scene
from app.reference.raycast import raycast
from app.render.renderer import Renderer
from app.render.request import DrawRequest

SIZE = (200, 150)
MODE_WEIGHT = {"flat": 1.0, "gouraud": 1.5, "phong": 4.0}


def work_timer(renderers, modes, camera=None):
    """Deterministic: 1e-3 (faces + weight x evaluations) of a real draw (no timed tests)."""
    out = {}
    for key, r in renderers.items():
        out[key] = {}
        for m in modes:
            r.render(DrawRequest(m, (64, 48)))
            out[key][m] = 1e-3 * (r.stats.faces + MODE_WEIGHT[m] * r.stats.evaluations) + 0.2
    return out


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


def loaded(ctx, scene) -> Renderer:
    r = Renderer(ctx)
    r.load(with_camera(ctx, scene))
    return r


def drain(gen):
    pieces = 0
    while True:
        try:
            next(gen)
            pieces += 1
        except StopIteration as done:
            return done.value, pieces + 1


@pytest.mark.parametrize("mesh", ["sphere", "bunny.ply"])
def test_tiled_flip_equals_the_whole_images_flip(gl_ctx, mesh_dir, mesh):
    """Phong against Gouraud of the same object: tiles with a 16-px margin (> ꟻLIP's
    ~14-px filter reach at 67 ppd) give the whole image's map to float rounding (1e-6)."""
    r = loaded(gl_ctx, auto_scene(mesh, 3.0, 64.0, mesh_dir))
    try:
        phong = r.render(DrawRequest("phong", SIZE)).color
        gouraud = r.render(DrawRequest("gouraud", SIZE)).color
    finally:
        r.release()
    whole, _, _ = flip_evaluator.evaluate(phong.astype(np.float32) / 255,
                                          gouraud.astype(np.float32) / 255, "LDR",
                                          applyMagma=False)
    assert len(flip_tiles(phong, gouraud, 48)) >= 6  # many tiles, margins crossing them
    tiled = flip_map_tiled(phong, gouraud, 48)
    assert whole[..., 0].max() > 0.1  # the two modes differ visibly
    assert np.abs(tiled - whole[..., 0]).max() <= 1e-6
    assert abs(float(tiled.mean()) - float(whole[..., 0].mean())) <= 1e-7


def test_the_banded_supersampled_reference_is_todays_up_to_rasterisation_ties(
        gl_ctx, mesh_dir, monkeypatch):
    """Bands of the 2x image drawn through a shifted viewport against the one 2x render:
    at most 0.1 % of pixels differ, by at most 2/255 (a tie on an edge), same coverage
    but for 0.1 % of pixels."""
    monkeypatch.setattr(ref_module, "RENDER_PIECE", 2 * SIZE[0] * 2 * 8)  # 8 output rows
    scene = with_camera(gl_ctx, auto_scene("bunny.ply", 0.0, 64.0, mesh_dir))
    whole = supersampled(gl_ctx, scene, SIZE, 2)
    r = loaded(gl_ctx, scene)
    try:
        banded, pieces = drain(reference_pieces(r, SIZE, 2))
    finally:
        r.release()
    assert pieces == -(-SIZE[1] // 8) and banded.kind == whole.kind
    diff = np.abs(banded.color.astype(int) - whole.color.astype(int)).max(axis=-1)
    assert whole.covered.mean() > 0.1
    assert (diff > 0).mean() <= 1e-3 and diff.max() <= 2
    assert (banded.covered != whole.covered).mean() <= 1e-3


@pytest.mark.parametrize("mesh", ["sphere", "torus"])
def test_the_banded_ray_cast_is_the_whole_ray_cast(gl_ctx, mesh, monkeypatch):
    monkeypatch.setattr(ref_module, "RAY_PIECE", SIZE[0] * 7)  # 7 rows a band, a short last
    scene = with_camera(gl_ctx, auto_scene(mesh, 3.0, 64.0, Path.cwd()))
    whole = raycast(scene, SIZE)
    r = loaded(gl_ctx, scene)
    try:
        banded, pieces = drain(reference_pieces(r, SIZE))
    finally:
        r.release()
    assert pieces == -(-SIZE[1] // 7) and banded.kind == "raycast"
    assert whole.covered.any()
    assert np.array_equal(banded.color, whole.color)
    assert np.array_equal(banded.covered, whole.covered)


def test_frame_by_frame_timing_decides_as_one_block_per_object(gl_ctx, mesh_dir):
    """The viewer times one frame per unit (`timing_frames`); with a deterministic timer
    its decision is decide()'s, and the units are 2 levels x 3 modes x frames per object."""
    scene = auto_scene("suzanne.ply", 0.0, 64.0, mesh_dir)
    block = Session(gl_ctx, scene, (64, 48), work_timer)
    framed = Session(gl_ctx, scene, (64, 48), work_timer, timing_frames=3)
    try:
        expected = block.decide(0.2)
        work, steps = framed.steps(0.2), []
        while work.peek() == "warm-up":  # numpy's and FLIP's first calls, once a session
            steps.append(next(work))
        assert work.peek() == "build" and not framed.renderers  # named before it runs
        while True:
            try:
                steps.append(next(work))
            except StopIteration as done:
                got = done.value
                break
        assert [(c.mode, c.level) for c in got.choices] == \
            [(c.mode, c.level) for c in expected.choices]
        # the cost line's 2 levels x 3 modes x 3 frames, then the refinement's 3 x 3 frames
        # (REFINE_REPEATS) of each candidate it times directly, if any
        timed = sum(s.kind == "timing" for s in steps)
        assert timed >= 2 * 3 * 3 and (timed - 2 * 3 * 3) % (3 * 3) == 0 and timed != 27
        assert sum(s.kind == "probe" for s in steps) == got.choices[0].probes
        assert got.cost_ms["total"] >= sum(s.ms for s in steps)
    finally:
        block.release()
        framed.release()


@pytest.mark.parametrize("moving", [False, True])
def test_bench_auto_reports_how_a_viewer_decision_is_spread(gl_ctx, moving):
    """`bench auto`'s viewer section on a small scene: its counts add up (figures are the
    bench's, not asserted)."""
    from app.bench.auto_spread import spread, spread_lines

    row = spread(gl_ctx, auto_scene("sphere", 3.0, 64.0, Path.cwd()), (64, 48), moving)
    assert row["camera"] == ("moving" if moving else "still") and row["message"] == ""
    assert row["units"] == sum(k["units"] for k in row["kinds"].values()) > 0
    assert {"timing", "reference", "probe"} <= set(row["kinds"])
    assert 2 <= row["frames"] <= row["units"] + 2  # the session's frame, then >= 1 unit a frame
    assert row["deciding_ms_max"] >= row["deciding_ms_median"] > 0
    # the slice: its share of what drawing the view leaves of the budget, floored
    budget = row["frame_budget_ms"]
    assert 0.25 * budget <= row["slice_ms"] < (0.5 if moving else 0.75) * budget
    assert row["frame_ms_median"] > row["deciding_ms_median"]  # the view is drawn too
    assert row["frame_ms_max"] >= row["deciding_ms_max"]
    assert len(spread_lines([row])) == 3


def test_a_heavy_probe_drawn_in_parts_measures_what_one_draw_does(gl_ctx):
    """The viewer draws a probe of a heavy level in parts (one unit each); its errors are a
    single draw's (the block session's)."""
    from app.adaptive.choose import Candidate
    from app.adaptive.session import FACES_PER_PART

    scene = auto_scene("sphere", 3.0, 64.0, Path.cwd())  # its top level: 65k faces
    block = Session(gl_ctx, scene, (96, 72), work_timer)
    framed = Session(gl_ctx, scene, (96, 72), work_timer, timing_frames=1)
    try:
        top = framed.ladders[0][-1]
        assert top.faces > 2 * FACES_PER_PART
        c = Candidate("phong", top.index, top.faces)
        n = framed._parts(0, c)
        assert n >= 3 and block._parts(0, c) == 1
        kinds = []
        for unit in framed._probe_units(0, c):  # each run before the plan goes on
            unit.run()
            kinds.append(unit.kind)
        assert kinds.count("probe") == n
        assert framed.errors(0, c) == block.errors(0, c)
    finally:
        block.release()
        framed.release()
