"""Auto quality in the viewer (key A, issue 14): headless window, real GL, real probes.

Frame times come from a deterministic work-count timer (no timed tests): a
frame costs its faces plus its weighted lighting evaluations, counted by a real
draw, as in tests/adaptive/test_decisions.py. The oracle for a still camera is the
non-interactive `Session.decide` at the same view and size, on a Session of its
own; for the spreading, the counts of units of work each frame did.
"""

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.adaptive.error import object_errors
from app.adaptive.reference import reference
from app.adaptive.session import Session
from app.geometry.shapes import make_shape
from app.platforms.headless import HeadlessContext
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.parse import load_scene
from app.viewer import main as viewer_main
from app.viewer.auto import STILL_AFTER
from app.viewer.commands import ChangeShininess
from app.viewer.layout import Box
from app.viewer.options import ViewerOptions
from app.viewer.status import status_lines
from tests.support.viewer import LOW_POLY_SCENE, HeadlessViewer, write_scene

SIZE = (64, 48)
MODE_WEIGHT = {"flat": 1.0, "gouraud": 1.5, "phong": 4.0}
FRAMES = 400  # enough for any decision here, one unit of work a frame


class WorkTimer:
    """Timer: ms = 1e-3 (faces + weight x evaluations) + 0.2 of a real draw; counts its calls."""

    def __init__(self, size=SIZE) -> None:
        self.size, self.calls = size, 0

    def __call__(self, renderers, modes, camera=None, part=(0, 1)):
        """A part (k, n) of a frame (a heavy one is timed in parts) counts 1/n of its work."""
        self.calls += part[0] == 0
        out = {}
        for key, r in renderers.items():
            out[key] = {}
            for m in modes:
                r.render(DrawRequest(m, self.size))
                s = r.stats
                out[key][m] = (1e-3 * (s.faces + MODE_WEIGHT[m] * s.evaluations) + 0.2) / part[1]
        return out


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


def open_viewer(gl_headless, scene: Path, tmp_path: Path, size=SIZE, **options):
    v = HeadlessViewer(gl_headless, scene, size, ViewerOptions(screenshot_dir=tmp_path, **options))
    v.timer = WorkTimer(size)
    v.controller.auto.timer = v.timer
    return v


@pytest.fixture
def viewer(gl_headless: HeadlessContext, tmp_path: Path):
    v = open_viewer(gl_headless, write_scene(tmp_path, shininess=40.0), tmp_path)
    yield v
    v.close()


def settle(v: HeadlessViewer, kind: str, frames: int = FRAMES) -> list[int]:
    """Frames until a complete `kind` decision is drawn and none is in progress; the units
    of work each frame did."""
    auto, work = v.controller.auto, []
    for _ in range(frames):
        v.frame()
        work.append(auto.frame_steps)
        if auto.decision is not None and auto.decision.budget["kind"] == kind and \
                auto.deciding is None:
            return work
    raise AssertionError(f"no {kind} decision in {frames} frames")


def oracle(v: HeadlessViewer, **budget):
    """`decide` on a Session of its own, at the viewer's camera and size now."""
    c = v.controller
    scene = replace(c.renderer.scene, camera=copy.deepcopy(c.orbit.camera))
    session = Session(c.ctx, scene, c.size, WorkTimer(c.size))
    try:
        return session.decide(**budget)
    finally:
        session.release()


def picks(decision) -> list[tuple[str, int]]:
    return [(ch.mode, ch.level) for ch in decision.choices]


def test_a_toggles_auto_and_off_releases_its_levels(viewer):
    c = viewer.controller
    viewer.key("A")
    assert c.state.auto and c.auto.session is not None
    settle(viewer, "error")
    session = c.auto.session
    assert session.renderers and c.status.panels[0].mode == ",".join(c.auto.decision.modes)
    viewer.key("A")
    assert not c.state.auto and c.auto.session is None and not session.renderers
    assert c.status.panels[0].mode == c.state.mode  # the user's mode again


def test_a_still_camera_converges_to_the_error_budget_choice_of_decide(viewer):
    viewer.window.drag("left", 30, 10)  # a view of its own, not the file's
    viewer.frame()
    viewer.key("A")
    settle(viewer, "error")
    drawn = viewer.controller.auto.decision
    assert drawn.budget == {"kind": "error", "flip": 0.05}
    assert picks(drawn) == picks(oracle(viewer, budget=0.05))
    assert all(ch.predicted_error <= 0.05 for ch in drawn.choices if ch.within_budget)


def test_the_still_choice_on_screen_is_within_the_budget_of_the_ray_cast(viewer):
    """The oracle is the float64 ray-cast of the sphere at the viewer's camera and size."""
    c = viewer.controller
    viewer.key("A")
    settle(viewer, "error")
    path, shot = viewer.screenshot()
    assert path.name.endswith("-auto.png")
    scene = replace(c.renderer.scene, camera=copy.deepcopy(c.orbit.camera))
    ref = reference(c.ctx, scene, c.size)
    assert ref.kind == "raycast"
    flip = object_errors(ref.color, ref.covered, shot, ref.covered)["flip"]
    predicted = c.auto.decision.choices[0].predicted_error
    assert flip <= 0.05 and abs(flip - predicted) < 0.01, (flip, predicted)


def test_a_moving_camera_uses_the_frame_budget_then_stillness_the_error_budget(
        gl_headless, tmp_path):
    v = open_viewer(gl_headless, write_scene(tmp_path, shininess=200.0), tmp_path,
                    frame_budget=8.0)
    try:
        c, auto = v.controller, v.controller.auto
        v.key("A")
        for _ in range(FRAMES):  # drag every frame: the camera never rests
            v.window.drag("left", 2, 0)
            v.frame()
            assert auto.moving
            if auto.decision is not None and auto.deciding is None:
                break
        frame = auto.decision
        assert frame.budget == {"kind": "frame", "ms": 8.0}
        assert frame.predicted_frame_ms <= 8.0
        # the frozen view the decision was probed at is the session's camera
        scene = replace(c.renderer.scene, camera=copy.deepcopy(auto.session.scene.camera))
        alone = Session(c.ctx, scene, c.size, WorkTimer(c.size))
        try:
            assert picks(frame) == picks(alone.decide(frame_budget=8.0))
        finally:
            alone.release()
        v.frame(count=int(STILL_AFTER * 60) + 2)  # still for a moment
        assert not auto.moving
        settle(v, "error")
        assert picks(auto.decision) == picks(oracle(v, budget=0.05))
        v.window.drag("left", 2, 0)  # moving again: the frame choice is kept, not redone
        v.frame()
        assert auto.moving and auto.decision is frame and auto.deciding is None
    finally:
        v.close()


def decide_frames(v: HeadlessViewer) -> list[tuple[int, int, int]]:
    """Press A and run frames until the still decision is drawn; per frame: units of work
    done, timer calls made and probes measured (the session's own counts)."""
    auto = v.controller.auto
    v.key("A")
    assert auto.frame_steps == 1  # the frame that made the session did only that
    per_frame, calls, probes = [], v.timer.calls, 0
    for _ in range(FRAMES):
        v.frame()
        now = len(auto.session._errors)
        per_frame.append((auto.frame_steps, v.timer.calls - calls, now - probes))
        calls, probes = v.timer.calls, now
        if auto.decision is not None and auto.deciding is None:
            return per_frame
    raise AssertionError(f"no decision in {FRAMES} frames")


def test_a_slice_too_small_for_any_unit_does_one_unit_a_frame(gl_headless, tmp_path):
    """Frame budget 1e-6 ms: every unit overruns the slice, so each frame does exactly one
    (at least one: the decision still completes), and it is decide()'s decision."""
    v = open_viewer(gl_headless, write_scene(tmp_path, shininess=40.0), tmp_path,
                    frame_budget=1e-6)
    try:
        per_frame = decide_frames(v)
        auto = v.controller.auto
        units = [u for u, _, _ in per_frame]
        assert units[:-1] == [1] * (len(units) - 1) and units[-1] == 0  # the last only chose
        assert max(t for _, t, _ in per_frame) == 1 and max(p for _, _, p in per_frame) == 1
        assert sum(units) == len(auto.steps) == len(auto.frame_ms) - 1
        kinds = {step.kind for step in auto.steps}
        assert {"build", "timing", "reference", "probe", "flip"} <= kinds
        # a timed frame is one unit, or n for a heavy one drawn in parts (its like: ..., n)
        timed = sum(1 / step.like[-1] for step in auto.steps if step.kind == "timing")
        assert round(timed, 9) == v.timer.calls == 2 * 3 * 3  # 2 levels x 3 modes x TIMING_FRAMES
        assert picks(auto.decision) == picks(oracle(v, budget=0.05))
    finally:
        v.close()


def test_a_wide_slice_packs_units_of_known_kinds_into_a_frame(gl_headless, tmp_path):
    """A slice no unit fills: a frame goes on until a unit with no prediction (it may not fit)
    would start: the first of its kind, or where units of a kind differ (`like`: a level's
    build, a timed frame, a ꟻLIP tile's size), the first like it. So the frames are few;
    same decision."""
    v = open_viewer(gl_headless, write_scene(tmp_path, shininess=40.0), tmp_path,
                    frame_budget=1e9)
    try:
        per_frame = decide_frames(v)
        auto = v.controller.auto
        group = [step.kind if step.like is None else (step.kind, step.like)
                 for step in auto.steps]
        assert len(per_frame) <= len(set(group)) + 1 < len(auto.steps)
        # a unit with no prediction starts its frame: a first build, upload, compile, warm-up
        start, seen = 0, set()
        for units, _, _ in per_frame:
            for j in range(start + 1, start + units):
                assert group[j] in seen or group[j] in group[start:j], auto.steps[j]
            seen.update(group[start:start + units])
            start += units
        assert sum(u for u, _, _ in per_frame) == len(auto.steps)
        assert picks(auto.decision) == picks(oracle(v, budget=0.05))
    finally:
        v.close()


TWO_OBJECTS = LOW_POLY_SCENE.format(shininess=30.0) + """
[[object]]
mesh = "torus"
translate = [1.2, 0.0, -0.5]
scale = [0.5, 0.5, 0.5]
[object.material]
diffuse = [0.2, 0.5, 0.8]
specular = [0.8, 0.8, 0.8]
shininess = 90.0
"""


@pytest.mark.slow
def test_the_hud_shows_each_objects_choice_and_fits_640x480(gl_headless, tmp_path):
    scene = tmp_path / "two.toml"
    scene.write_text(TWO_OBJECTS)
    # a wide slice: the decision in few frames (at 640x480 a frame of units is a ꟻLIP tile)
    v = open_viewer(gl_headless, scene, tmp_path, size=(640, 480), frame_budget=1e9, hud="full")
    try:
        v.key("A")
        settle(v, "error")
        c = v.controller
        lines = status_lines(c.hud_input(v.now))
        assert lines[0].startswith("AUTO (single view)")
        assert any(line.startswith("auto (A): FLIP budget 0.05 (still), error choice") for line in lines)
        for ch in c.auto.decision.choices:
            line = [x for x in lines if x.startswith(f"  {ch.object} {ch.mesh}: ")]
            assert len(line) == 1, lines
            assert ch.lod in line[0] and f"FLIP {ch.predicted_error:.3f}" in line[0]
            assert f"{ch.predicted_ms:.1f} ms" in line[0]
        boxes: list[Box] = c.hud.boxes
        status = [b for b in boxes if b.name == "status"][0]
        assert any(x.startswith("  1 torus: ") for x in status.lines)  # drawn, not the brief
        assert c.hud.placement.fits and all(b.inside((640, 480)) for b in boxes)
        v.window.drag("left", 30, 0)  # a new view: while it is decided, the lines say whose
        for _ in range(FRAMES):
            v.frame()
            if c.auto.deciding == "error" and c.auto.decision.budget["kind"] == "error":
                break
        header = [x for x in status_lines(c.hud_input(v.now)) if x.startswith("auto (A): ")][0]
        assert ", drawing the last error choice (" in header and "deciding: step" in header
    finally:
        v.close()


def test_a_new_scene_releases_the_old_levels(viewer, tmp_path):
    c = viewer.controller
    viewer.key("A")
    settle(viewer, "error")
    old = c.auto.session
    path = write_scene(tmp_path, shininess=10.0, name="other.toml")
    c.on_drop([str(path)])
    assert not old.renderers and c.auto.session is None
    settle(viewer, "error")
    assert c.auto.session is not old and c.auto.session.scene.objects[0].material.shininess == 10.0


def test_a_material_edit_re_decides(viewer):
    c = viewer.controller
    viewer.key("A")
    settle(viewer, "error")
    first = c.auto.decision
    c.perform(ChangeShininess(5))
    viewer.frame()
    assert c.auto.deciding == "error"
    settle(viewer, "error")
    assert c.auto.decision is not first
    assert picks(c.auto.decision) == picks(oracle(viewer, budget=0.05))


@pytest.mark.parametrize("args", [["--budget", "nan"], ["--budget", "1.5"],
                                  ["--frame-budget", "0"], ["--frame-budget", "-3"]])
def test_bad_budgets_are_one_line_errors_before_a_window(args, capsys):
    assert viewer_main(["no-such-scene.toml", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and args[0] in err


def saved(v: HeadlessViewer) -> Path:
    v.key("E")
    return Path(v.lines[-1].removeprefix("saved scene: "))


def test_e_with_auto_saves_the_choice_drawn_and_renders_it_headless(viewer, gl_ctx):
    """Oracles: the saved tessellation's face count (geometry of the file's own params), and
    the file rendered headless in its mode against the viewer's screenshot."""
    c = viewer.controller
    own = saved(viewer)  # auto off: the user's mode and the file's tessellation
    viewer.key("A")
    settle(viewer, "error")
    choice = c.auto.decision.choices[0]
    _, shown = viewer.screenshot()
    path = saved(viewer)
    written, before = load_scene(path), load_scene(own)
    obj = written.objects[0]
    assert len(make_shape(obj.mesh, obj.params).faces) == choice.faces
    assert choice.faces != len(make_shape(obj.mesh, before.objects[0].params).faces)
    assert written.render.mode == choice.mode
    text = path.read_text()
    assert f"# auto: {choice.mode}, level {choice.lod!r} ({choice.faces} faces)" in text
    assert "error budget: mean FLIP 0.05" in text
    renderer = Renderer(gl_ctx)
    try:
        renderer.load(written)
        image = renderer.render(DrawRequest()).color
    finally:
        renderer.release()
    off = np.abs(image.astype(int) - shown.astype(int)).max(axis=-1) > 2
    assert off.mean() < 0.002  # what `shadelab render` draws is what auto drew


def test_e_with_auto_notes_a_decimated_mesh_and_a_mode_of_its_own(gl_headless, tmp_path,
                                                                  mesh_dir):
    """A loose budget: the cheapest candidates, a decimated suzanne in flat beside a torus.
    The file keeps the mesh file (no decimation field) and says what was drawn."""
    scene = tmp_path / "mixed.toml"
    scene.write_text(f"""
[camera]
eye = [0.0, 0.5, 4.0]
target = [0.0, 0.0, 0.0]
[[light]]
type = "point"
position = [2.0, 3.0, 4.0]
[[object]]
mesh = "{(mesh_dir / 'suzanne.ply').as_posix()}"
translate = [-1.0, 0.0, 0.0]
[[object]]
mesh = "torus"
translate = [1.2, 0.0, 0.0]
scale = [0.5, 0.5, 0.5]
""")
    v = open_viewer(gl_headless, scene, tmp_path, budget=0.9, frame_budget=1e9)
    try:
        v.key("A")
        settle(v, "error")
        suzanne, torus = v.controller.auto.decision.choices
        assert suzanne.level < len(v.controller.auto.session.ladders[0]) - 1  # decimated
        path = saved(v)
        written, text = load_scene(path), path.read_text()
    finally:
        v.close()
    assert written.objects[0].mesh_path() == (mesh_dir / "suzanne.ply").resolve()
    assert f"level {suzanne.lod!r}" in text and "no decimation field" in text
    assert len(make_shape("torus", written.objects[1].params).faces) == torus.faces
    modes = [suzanne.mode, torus.mode]
    assert written.render.mode in modes
    for ch in (suzanne, torus):
        assert (f"drawn in {ch.mode}" in text) == (ch.mode != written.render.mode)


def test_the_slice_is_a_share_of_what_the_rest_of_the_frame_leaves(gl_headless):
    """Deciding takes three quarters (still) or half (moving) of what drawing the frame
    leaves of the budget, never under a quarter of the budget."""
    from app.viewer.auto import AutoQuality

    auto = AutoQuality(gl_headless.ctx, frame_budget=40.0)
    try:
        assert auto.slice_ms == 30.0  # nothing measured yet: the frame costs nothing else
        auto._rest_ms.extend([8.0, 8.0, 9.0])
        assert auto.slice_ms == 0.75 * 32.0
        auto.moving = True
        assert auto.slice_ms == 0.5 * 32.0
        auto._rest_ms.extend([39.0] * 5)
        assert auto.slice_ms == 0.25 * 40.0
    finally:
        auto.release()
