"""The still view held while auto decides (app/viewer/held_view.py): headless window, real GL.

The worker is gated (test_auto.Gate), so a still decision stays in progress as long as a
test likes. A held frame must show exactly the pixels a redraw would (the HUD is off, so
the window is the view), any change to what the view shows must be drawn at once, and the
loop waits a frame's time for input only while the worker holds the decision.
"""

import numpy as np
import pytest

from tests.support.viewer import write_scene
from tests.viewer.test_auto import gated, open_viewer, settle, wait_worker

SIZE = (96, 72)


@pytest.fixture
def held_viewer(gl_headless, tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))
    v = open_viewer(gl_headless, write_scene(tmp_path, shininess=40.0), tmp_path, size=SIZE,
                    hud="off")
    gate = gated(v)
    v.key("A")
    for _ in range(60):  # until the still decision waits for its first worker unit
        v.frame()
        if v.controller.auto.waiting and v.controller.auto.spare_ms > 0:
            break
    assert v.controller.auto.deciding == "error" and v.controller.held.key is not None
    yield v, gate
    gate.open()
    v.close()


def test_a_held_frame_shows_the_pixels_a_redraw_draws(held_viewer):
    v, _ = held_viewer
    c = v.controller
    v.frame()
    assert c.auto.spare_ms > 0  # held: the view was not drawn this frame
    held = v.window.read()
    c.held.forget()
    v.frame()
    assert c.auto.spare_ms == 0  # drawn again, then held anew
    assert held.std() > 0 and np.array_equal(held, v.window.read())


@pytest.mark.parametrize("key", ["W", "EQUAL"])  # the state (wireframe), a material edit
def test_a_change_to_what_the_view_shows_is_drawn_in_the_next_frame(held_viewer, key):
    v, _ = held_viewer
    c = v.controller
    v.frame()
    before = v.window.read()
    v.window.key(key)
    v.frame()
    assert c.auto.spare_ms == 0 and not np.array_equal(before, v.window.read())


def test_the_loop_waits_a_frame_only_while_the_worker_holds_the_decision(held_viewer):
    v, gate = held_viewer
    c = v.controller
    v.frame(count=3)
    assert c.wait_s == pytest.approx(c.held.ms / 1e3) and c.held.ms > 0
    assert v.window.waits[-1] == pytest.approx(c.wait_s)  # what the window waited for input
    v.window.drag("left", 4, 0)  # moving: every frame drawn, no wait
    v.frame()
    assert c.auto.moving and c.wait_s == 0 and c.held.key is None
    gate.open()
    v.frame(count=int(0.3 * 60) + 2)
    if c.auto.waiting:
        wait_worker(c.auto)
    settle(v, "error")
    assert c.wait_s == 0 and c.held.key is None  # decided: nothing held
