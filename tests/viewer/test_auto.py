"""Auto quality in the viewer (key A): headless window, real GL, real probes, a synthetic clock.

Costs come from the cost model (no timed tests). The oracle for a still camera is the
non-interactive `Session.decide` at the same view and size, on a Session of its own; for
the spreading over frames, the frames drawn while the worker holds a unit, and the credit
of GL time each frame may spend. The viewer's clock is the test's: a frame's own time is
the `dt` it is given.
"""

import copy
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.adaptive.error import object_region, region_mean
from app.adaptive.flip import FlipReference
from app.adaptive.reference import reference
from app.adaptive.session import Session
from app.geometry.shapes import make_shape
from app.platforms.headless import HeadlessContext
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.parse import load_scene
from app.viewer import main as viewer_main
from app.viewer.auto import SHARE, STILL_AFTER
from app.viewer.auto_text import status_text
from app.viewer.commands import ChangeShininess
from app.viewer.layout import Box
from app.viewer.options import ViewerOptions
from tests.support.viewer import LOW_POLY_SCENE, HeadlessViewer, write_scene

SIZE = (64, 48)
FRAMES = 600  # enough for any decision here


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


def open_viewer(gl_headless, scene: Path, tmp_path: Path, size=SIZE, **options):
    v = HeadlessViewer(gl_headless, scene, size, ViewerOptions(screenshot_dir=tmp_path, **options))
    v.controller.auto.clock = lambda: v.now  # a frame's own time is its dt
    return v


@pytest.fixture
def viewer(gl_headless: HeadlessContext, tmp_path: Path):
    v = open_viewer(gl_headless, write_scene(tmp_path, shininess=40.0), tmp_path)
    yield v
    v.close()


def settle(v: HeadlessViewer, kind: str, frames: int = FRAMES) -> list[int]:
    """Frames until a complete `kind` decision is drawn and none is in progress; the units
    of work each frame did (the worker's units run between frames)."""
    auto, work = v.controller.auto, []
    for _ in range(frames):
        v.frame()
        work.append(auto.frame_steps)
        if auto.decision is not None and auto.decision.budget["kind"] == kind and \
                auto.deciding is None:
            return work
        if auto.waiting:
            wait_worker(auto)  # the worker's units done before the next frame
    raise AssertionError(f"no {kind} decision in {frames} frames")


def wait_worker(auto) -> None:
    """Until some lane of the decision can go on (the worker has done its unit)."""
    while auto.waiting:
        time.sleep(0.001)


def oracle(v: HeadlessViewer, **budget):
    """`decide` on a Session of its own, at the viewer's camera and size now."""
    c = v.controller
    scene = replace(c.renderer.scene, camera=copy.deepcopy(c.orbit.camera))
    session = Session(c.ctx, scene, c.size, c.auto.model)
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
    assert drawn.budget == {"kind": "error", "flip": 0.05, "local": 0.1}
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
    flip = region_mean(FlipReference(ref.color).error_map(shot), object_region(ref.covered, ref.covered))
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
            if auto.waiting:
                wait_worker(auto)
        frame = auto.decision
        assert frame.budget == {"kind": "frame", "ms": 8.0}
        assert frame.predicted_frame_ms <= 8.0
        # the frozen view the decision was probed at is the session's camera
        scene = replace(c.renderer.scene, camera=copy.deepcopy(auto.session.scene.camera))
        alone = Session(c.ctx, scene, c.size, auto.model)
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


class Gate:
    """An executor whose units wait for `open()`: the worker held as long as a test likes."""

    def __init__(self) -> None:
        self.pool, self.opened, self.started = ThreadPoolExecutor(max_workers=1), threading.Event(), 0

    def submit(self, fn, *args):
        self.started += 1

        def held():
            self.opened.wait()
            return fn(*args)
        return self.pool.submit(held)

    def open(self) -> None:
        self.opened.set()

    def shutdown(self, wait=True, cancel_futures=False) -> None:
        self.opened.set()
        self.pool.shutdown(wait=wait)


def gated(v: HeadlessViewer) -> Gate:
    gate = Gate()
    v.controller.auto._executor, v.controller.auto._own_executor = gate, True
    return gate


def test_the_worker_keeps_frames_flowing_while_it_holds_a_unit(viewer):
    """While the worker holds its unit (a ray cast, a ꟻLIP), every frame is drawn, does no
    unit on the drawing thread, and shows the last choice or the scene; let go, the decision
    completes and it is decide()'s."""
    auto = viewer.controller.auto
    gate = gated(viewer)
    viewer.key("A")
    drawn = 0
    for _ in range(60):  # the first worker unit is handed over within a few frames, then held
        drawn += viewer.frame()
    assert gate.started == 1 and auto.waiting and auto.deciding == "error"
    before = len(auto.steps)
    for _ in range(50):
        drawn += viewer.frame()
        assert auto.frame_steps == 0 and auto.waiting
    assert drawn == 110 and len(auto.steps) == before
    assert viewer.controller.status.panels[0].mode == viewer.controller.state.mode  # the scene's own
    gate.open()
    settle(viewer, "error")
    assert gate.started > 1
    assert all(s.queued for s in auto.steps if s.kind == "errors")  # never on the drawing thread
    assert picks(auto.decision) == picks(oracle(viewer, budget=0.05))


@pytest.mark.parametrize("dt", [1 / 60, 1 / 240])
def test_the_gl_units_take_a_share_of_the_frame(gl_headless, tmp_path, dt):
    """A token bucket: by every frame, the GL units done have taken at most SHARE of the
    frames' own time so far, plus what held frames did not spend on drawing (the view's
    frame time each), the first frame's credit and one unit's overrun; so the frame rate
    keeps 1 / (1 + SHARE) of its value on average. Same decision either way."""
    v = open_viewer(gl_headless, write_scene(tmp_path, shininess=40.0), tmp_path)
    try:
        auto = v.controller.auto
        v.key("A")
        spent, own, spare, worst, held = 0.0, 0.0, 0.0, 0.0, 0
        for _ in range(FRAMES * 4):
            v.frame(dt=dt)
            spare, held = spare + auto.spare_ms, held + (auto.spare_ms > 0)
            assert auto.spare_ms <= 1.5 * dt * 1e3  # a frame's time, never more
            if auto.deciding is None and auto.decision is not None:
                break
            if auto.waiting:
                wait_worker(auto)
            gl = [s.ms for s in auto.steps[len(auto.steps) - auto.frame_steps:] if not s.queued]
            spent, own = spent + sum(gl), own + dt * 1e3
            worst = max([worst, *gl])
            assert spent <= SHARE * own + spare + SHARE * auto.frame_budget + worst + 1e-6
        assert held > 0  # the still view was held while deciding
        assert auto.decision is not None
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
def test_the_hud_shows_the_choice_in_two_lines_and_fits_640x480(gl_headless, tmp_path):
    scene = tmp_path / "two.toml"
    scene.write_text(TWO_OBJECTS)
    v = open_viewer(gl_headless, scene, tmp_path, size=(640, 480), hud="full")
    try:
        v.key("A")
        settle(v, "error")
        c = v.controller
        lines = status_text(c.auto)
        assert len(lines) == 2
        assert lines[0].startswith("auto (A): FLIP 0.05, tile 0.1 (still); error choice ")
        assert f"{c.auto.decision.saving:.1f}x vs Phong full" in lines[0]
        for ch in c.auto.decision.choices:
            assert f"{ch.object} {ch.mesh} " in lines[1] and f"{ch.predicted_error:.3f}" in lines[1]
        boxes: list[Box] = c.hud.boxes
        status = [b for b in boxes if b.name == "status"][0]
        assert lines[1] in status.lines  # drawn, not only made
        assert c.hud.placement.fits and all(b.inside((640, 480)) for b in boxes)
        v.window.drag("left", 30, 0)  # a new view: while it is decided, the line says whose
        for _ in range(FRAMES):
            v.frame()
            if c.auto.deciding == "error":
                break
        head = status_text(c.auto)[0]
        assert ", last view's " in head and "; deciding " in head
    finally:
        v.close()


def test_a_new_scene_releases_the_old_levels(viewer, tmp_path):
    c = viewer.controller
    viewer.key("A")
    settle(viewer, "error")
    old = c.auto.session
    path = write_scene(tmp_path, shininess=10.0, name="other.toml")
    c.on_drop([str(path)])
    assert c.loading.wait(120)  # parsed on a worker; installed by the window's tick:
    c.finish_load(viewer.now)   # looked at before a frame decides again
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


def test_the_credit_is_a_share_of_the_frames_own_time(gl_headless):
    """Each frame adds SHARE of the frame's own time (median of the last few) to the credit,
    and no more than a few frames' worth saves up while the worker is busy."""
    from app.viewer.auto import CREDIT_FRAMES, AutoQuality

    auto = AutoQuality(gl_headless.ctx, frame_budget=40.0)
    try:
        assert auto.rest_ms == 40.0  # nothing measured yet: the budget
        auto._rest_ms.extend([8.0, 8.0, 9.0])
        assert auto.rest_ms == 8.0
        assert CREDIT_FRAMES * SHARE * auto.rest_ms < SHARE * 40.0 * CREDIT_FRAMES
    finally:
        auto.release()
