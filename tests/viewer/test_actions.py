"""What each key does, on the view state and a parsed scene: no GL, no window.

The actions' effects on GL and the window (rebuilding meshes, screenshots,
vsync, quitting) are recorded by a plain `Effects` stand-in; their real
counterparts are tested in tests/viewer/test_viewer.py.
"""

import numpy as np
import pytest

from app.scene.contract import MODES, Light, Scene
from app.scene.parse import load_scene
from app.viewer import keymap
from app.viewer.actions import NO_LIGHTS, Actions
from app.viewer.overlays import NORMALS_MODES
from app.viewer.state import ViewState, ViewStatus
from tests.support.viewer import write_scene


class Recorder:
    """The Effects protocol over a parsed scene, remembering what was asked."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.asked: list[str] = []
        self.pivot = np.array([0.5, 0.0, -0.25])

    def light_pivot(self, light: Light) -> np.ndarray:
        return self.pivot

    def rebuild_meshes(self) -> None:
        self.asked.append("rebuild")

    def request_screenshot(self, what: str) -> None:
        self.asked.append(f"screenshot {what}")

    def save_scene(self) -> None:
        self.asked.append("save_scene")

    def reset_camera(self) -> None:
        self.asked.append("reset_camera")

    def set_vsync(self, on: bool) -> None:
        self.asked.append(f"vsync {on}")

    def print_stats(self) -> None:
        self.asked.append("stats")

    def quit(self) -> None:
        self.asked.append("quit")


@pytest.fixture
def scene(tmp_path) -> Scene:
    return load_scene(write_scene(tmp_path))


@pytest.fixture
def actions(scene: Scene) -> Actions:
    return Actions(ViewState(), ViewStatus(), Recorder(scene))


def test_every_binding_names_an_action(actions):
    for binding in keymap.KEYMAP:
        actions.perform(binding.action)  # raises ValueError for an unknown one
    assert actions.effects.asked == ["rebuild", "rebuild", "rebuild", "screenshot view",
                                     "screenshot hud", "save_scene", "reset_camera", "vsync False", "stats",
                                     "quit"]


def test_unknown_actions_and_modes_are_errors(actions):
    with pytest.raises(ValueError, match="unknown viewer action 'spin'"):
        actions.perform("spin")
    with pytest.raises(ValueError, match="unknown shading mode 'toon'"):
        actions.perform("mode toon")


def test_modes_and_views(actions):
    state = actions.state
    seen = []
    for _ in range(len(MODES)):
        actions.perform("cycle_mode")
        seen.append(state.mode)
    assert seen == ["flat", "gouraud", "phong"]  # from phong, round to phong
    actions.perform("split")
    assert state.view == "split"
    actions.perform("difference")  # one view replaces the other
    assert state.view == "difference"
    actions.perform("difference")
    assert state.view == "single"
    shown = []
    for _ in NORMALS_MODES:
        actions.perform("normals")
        shown.append(state.normals)
    assert shown == [*NORMALS_MODES[1:], "off"]


def test_crease_keys_clamp_the_angle_and_ask_for_new_normals(actions):
    state = actions.state
    seen = []
    for _ in range(3):  # the file's normals -> split at the angle -> smooth -> the file's
        actions.perform("crease")
        seen.append(state.crease)
    assert seen == [True, False, None]
    for _ in range(100):
        actions.perform("crease_angle -5")
    assert state.crease_angle == 0.0 and state.crease is True  # an angle key turns it on
    assert actions.effects.asked == ["rebuild"] * 103


def test_light_keys_select_toggle_and_swing_around_the_pivot(actions, scene):
    light = scene.lights[0]
    pivot = actions.effects.pivot
    distance = np.linalg.norm(light.position - pivot)
    start = light.position.copy()
    for action in ("move_light yaw 1", "move_light pitch 1", "move_light pitch -1"):
        actions.perform(action)
    assert np.linalg.norm(light.position - pivot) == pytest.approx(distance)
    assert not np.allclose(light.position, start)
    actions.perform("toggle_light")
    assert light.enabled is False
    actions.perform("next_light")  # one light: the selection wraps to it
    assert actions.state.light == 0


def test_light_keys_without_lights_say_so(actions, scene):
    scene.lights.clear()
    for action in ("next_light", "toggle_light", "move_light yaw 1"):
        actions.status.message = ""
        actions.perform(action)
        assert actions.status.message == NO_LIGHTS
    assert actions.state.light == 0


def test_shininess_steps_are_undone_by_the_opposite_step(actions, scene):
    n = scene.objects[0].material.shininess
    actions.perform("shininess 1")
    assert scene.objects[0].material.shininess > n
    actions.perform("shininess -1")
    assert scene.objects[0].material.shininess == pytest.approx(n)
