"""What each key does, on the view state and a parsed scene: no GL, no window.

The actions' effects on GL and the window (rebuilding meshes, screenshots,
vsync, quitting) are recorded by a plain `Effects` stand-in; their real
counterparts are tested in tests/viewer/test_viewer.py.
"""

import numpy as np
import pytest

from app.scene.contract import MODES, Light, Scene
from app.scene.parse import load_scene
from app.viewer import commands as cmd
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

    def help_pages(self) -> int:
        return 2

    def scene_samples(self) -> int:
        return self.scene.render.samples

    def quit(self) -> None:
        self.asked.append("quit")


@pytest.fixture
def scene(tmp_path) -> Scene:
    return load_scene(write_scene(tmp_path))


@pytest.fixture
def actions(scene: Scene) -> Actions:
    return Actions(ViewState(), ViewStatus(), Recorder(scene))


def test_every_binding_carries_a_command_the_actions_perform(actions):
    for binding in keymap.KEYMAP:
        assert isinstance(binding.command, cmd.Command)
        actions.perform(binding.command)  # raises TypeError for one without a handler
    assert actions.effects.asked == ["rebuild", "rebuild", "rebuild", "screenshot view",
                                     "screenshot hud", "save_scene", "reset_camera", "vsync False", "stats",
                                     "quit"]


def test_bad_commands_fail_when_made_and_strangers_are_refused(actions):
    with pytest.raises(TypeError, match="not a viewer command: 'spin'"):
        actions.perform("spin")
    with pytest.raises(ValueError, match="unknown shading mode 'toon'"):
        cmd.SetMode("toon")
    with pytest.raises(ValueError, match="unknown view 'quad'"):
        cmd.ToggleView("quad")
    with pytest.raises(ValueError, match="unknown light axis 'roll'"):
        cmd.MoveLight("roll", 1)


def test_u_cycles_the_hud_and_h_pages_through_the_help(actions):
    state = actions.state
    levels = []
    for _ in range(3):
        actions.perform(cmd.CycleHud())
        levels.append(state.hud)
    assert levels == ["full", "off", "compact"]
    pages = []
    for _ in range(3):  # the Recorder's key list has two pages
        actions.perform(cmd.Help())
        pages.append(state.help)
    assert pages == [1, 2, 0]


def test_each_change_is_said_in_words(actions, scene):
    said = {}
    for command in (cmd.SetMode("flat"), cmd.ChangeShininess(1), cmd.ToggleWireframe(),
                    cmd.ToggleMultisampling(), cmd.CycleCrease()):
        actions.perform(command)
        said[type(command).__name__] = actions.status.message
    assert said["SetMode"] == "flat: lit once per face"
    assert said["ChangeShininess"] == f"shininess {scene.objects[0].material.shininess:.0f}"
    assert said["ToggleWireframe"] == "wireframe on"
    assert said["ToggleMultisampling"] == "anti-aliasing 4x"  # the scene says 0: the default
    assert said["CycleCrease"] == "normals split at 30 degrees"


def test_modes_and_views(actions):
    state = actions.state
    seen = []
    for _ in range(len(MODES)):
        actions.perform(cmd.CycleMode())
        seen.append(state.mode)
    assert seen == ["flat", "gouraud", "phong"]  # from phong, round to phong
    actions.perform(cmd.ToggleView("split"))
    assert state.view == "split"
    actions.perform(cmd.ToggleView("difference"))  # one view replaces the other
    assert state.view == "difference"
    actions.perform(cmd.ToggleView("difference"))
    assert state.view == "single"
    shown = []
    for _ in NORMALS_MODES:
        actions.perform(cmd.CycleNormals())
        shown.append(state.normals)
    assert shown == [*NORMALS_MODES[1:], "off"]


def test_crease_keys_clamp_the_angle_and_ask_for_new_normals(actions):
    state = actions.state
    seen = []
    for _ in range(3):  # the file's normals -> split at the angle -> smooth -> the file's
        actions.perform(cmd.CycleCrease())
        seen.append(state.crease)
    assert seen == [True, False, None]
    for _ in range(100):
        actions.perform(cmd.ChangeCreaseAngle(-5))
    assert state.crease_angle == 0.0 and state.crease is True  # an angle key turns it on
    assert actions.effects.asked == ["rebuild"] * 103


def test_light_keys_select_toggle_and_swing_around_the_pivot(actions, scene):
    light = scene.lights[0]
    pivot = actions.effects.pivot
    distance = np.linalg.norm(light.position - pivot)
    start = light.position.copy()
    for command in (cmd.MoveLight("yaw", 1), cmd.MoveLight("pitch", 1), cmd.MoveLight("pitch", -1)):
        actions.perform(command)
    assert np.linalg.norm(light.position - pivot) == pytest.approx(distance)
    assert not np.allclose(light.position, start)
    actions.perform(cmd.ToggleLight())
    assert light.enabled is False
    actions.perform(cmd.NextLight())  # one light: the selection wraps to it
    assert actions.state.light == 0


def test_light_keys_without_lights_say_so(actions, scene):
    scene.lights.clear()
    for command in (cmd.NextLight(), cmd.ToggleLight(), cmd.MoveLight("yaw", 1)):
        actions.status.message = ""
        actions.perform(command)
        assert actions.status.message == NO_LIGHTS
    assert actions.state.light == 0


def test_shininess_steps_are_undone_by_the_opposite_step(actions, scene):
    n = scene.objects[0].material.shininess
    actions.perform(cmd.ChangeShininess(1))
    assert scene.objects[0].material.shininess > n
    actions.perform(cmd.ChangeShininess(-1))
    assert scene.objects[0].material.shininess == pytest.approx(n)
