"""A decision in small pieces: each piece against an independent whole.

Oracles: the one-shot ray cast and supersampled render; `decide()` drawing every probe
whole and on this thread.
"""

import math
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from app.adaptive import reference as ref_module
from app.adaptive.cost import screen_rows
from app.adaptive.reference import raycast_object, reference_pieces, supersampled, with_camera
from app.adaptive.session import Session
from app.bench.auto_scenes import auto_scene
from app.reference.raycast import raycast
from app.render.renderer import Renderer

SIZE = (200, 150)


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


def test_the_banded_supersampled_reference_is_the_whole_up_to_rasterisation_ties(
        gl_ctx, mesh_dir, monkeypatch):
    """Bands of the 2x image drawn through a shifted viewport against the one 2x render:
    at most 0.1 % of pixels differ, by at most 2/255 (a tie on an edge), same coverage
    but for 0.1 % of pixels."""
    monkeypatch.setattr(ref_module, "RENDER_PIECE", 2 * SIZE[0] * 2 * 8)  # 8 output rows
    scene = with_camera(gl_ctx, auto_scene("bunny.ply", 0.0, 64.0, mesh_dir))
    whole = supersampled(gl_ctx, scene, SIZE, 2)
    r = loaded(gl_ctx, scene)
    try:
        banded, pieces = drain(reference_pieces(r, SIZE, 2, piece=ref_module.RENDER_PIECE))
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


@pytest.mark.parametrize("mesh, distance", [("sphere", 14.0), ("torus", 12.0), ("icosphere", 14.0)])
def test_the_ray_cast_of_the_rows_an_object_reaches_is_the_whole(gl_ctx, mesh, distance):
    scene = with_camera(gl_ctx, auto_scene(mesh, distance, 64.0, Path.cwd()))
    r = loaded(gl_ctx, scene)
    try:
        rows = screen_rows(r, scene.camera, SIZE)
    finally:
        r.release()
    whole = raycast(scene, SIZE)
    assert rows.stop - rows.start < SIZE[1] // 2  # small on screen: few rows cast
    part = raycast_object(scene, SIZE, rows)
    assert whole.covered.any()
    assert np.array_equal(part.color, whole.color) and np.array_equal(part.covered, whole.covered)


def test_a_decision_in_parts_with_a_worker_is_the_whole_decision(gl_ctx, mesh_dir):
    """The viewer's plan: probes in parts, references in bands, CPU units on an executor
    (never a GL one there); the same decision as decide()'s."""
    scene = auto_scene("suzanne.ply", 0.0, 64.0, mesh_dir)
    whole = Session(gl_ctx, scene, (64, 48))
    parts = Session(gl_ctx, scene, (64, 48), parts=True)
    ran_on = {}
    executor = ThreadPoolExecutor(max_workers=1)

    class Watch:
        def submit(self, fn, *args):
            def job():
                ran_on.setdefault(threading.current_thread().name, 0)
                return fn(*args)
            return executor.submit(job)

    try:
        expected = whole.decide(0.2)
        work, steps = parts.steps(0.2, executor=Watch()), []
        while True:
            while not work.ready():
                time.sleep(0.001)
            try:
                steps.append(next(work))
            except StopIteration as done:
                got = done.value
                break
        assert [(c.mode, c.level) for c in got.choices] == [(c.mode, c.level) for c in expected.choices]
        queued = {s.kind for s in steps if s.queued}
        here = {s.kind for s in steps if not s.queued}
        assert queued == {"errors", "reference"} and "probe" in here and "build" in here
        assert threading.current_thread().name not in ran_on and len(ran_on) == 1
        assert sum(s.kind == "errors" for s in steps) == got.choices[0].probes
    finally:
        whole.release()
        parts.release()
        executor.shutdown()


def test_a_heavy_probe_drawn_in_parts_measures_what_one_draw_does(gl_ctx):
    from app.adaptive.plan import PART_MS

    scene = auto_scene("sphere", 3.0, 64.0, Path.cwd())  # its top level: 65k faces
    # big enough that the default cost model predicts the draw over PART_MS
    whole = Session(gl_ctx, scene, (160, 120))
    parts = Session(gl_ctx, scene, (160, 120), parts=True)
    try:
        c = parts.levels.phong_full(0)
        n = parts._parts(0, c)
        assert parts.predicted_ms(0, c) > PART_MS and n == math.ceil(parts.predicted_ms(0, c) / PART_MS)
        kinds = [u.kind for u in _run(parts._probe(0, c))]
        assert kinds.count("probe") == n
        assert parts.errors(0, c) == whole.errors(0, c)
    finally:
        whole.release()
        parts.release()


def _run(units):
    done = []
    for unit in units:  # each run before the plan goes on
        unit.run()
        done.append(unit)
    return done


@pytest.mark.parametrize("moving", [False, True])
def test_bench_auto_reports_how_a_viewer_decision_is_spread(gl_ctx, moving):
    """`bench auto`'s viewer section on a small scene: its counts add up (figures are the
    bench's, not asserted)."""
    from app.bench.auto_spread import spread, spread_lines

    row = spread(gl_ctx, auto_scene("sphere", 3.0, 64.0, Path.cwd()), (64, 48), moving)
    assert row["camera"] == ("moving" if moving else "still") and row["message"] == ""
    assert row["units"] == sum(k["units"] for k in row["kinds"].values()) > 0
    assert {"build", "probe", "errors"} <= set(row["kinds"]) and row["worker_units"] > 0
    assert row["frames"] >= 2 and row["seconds"] > 0 and row["fps_ratio"] > 0
    assert row["frame_ms_max"] >= row["deciding_ms_max"]
    assert row["drawn"] and len(spread_lines([row])) == 3  # a small scene decides in time
    assert "(not drawn)" in spread_lines([{**row, "drawn": False}])[2]  # else the table says so
