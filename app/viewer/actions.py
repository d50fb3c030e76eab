"""What each key does: the key map's actions over the view state and the scene's data.

No GL here. What an action needs beyond the state — the scene being edited,
a pivot for the light, rebuilding meshes, a screenshot, the window — it asks
of its `Effects` (the viewer), so the actions can be tested on a plain scene.
"""

from typing import Protocol

import numpy as np

from app.geometry.normals import CREASE_RANGE
from app.scene.contract import MODES, Light, Scene
from app.viewer import edits
from app.viewer.overlays import NORMALS_MODES
from app.viewer.state import ViewState, ViewStatus

NO_LIGHTS = "this scene has no lights: the headlight follows the camera"
CREASE_CYCLE = {None: True, True: False, False: None}  # ViewState.crease, what C does next


class Effects(Protocol):
    """What the actions ask of the viewer."""

    @property
    def scene(self) -> Scene: ...
    def light_pivot(self, light: Light) -> np.ndarray: ...
    def rebuild_meshes(self) -> None: ...
    def request_screenshot(self, what: str) -> None: ...
    def save_scene(self) -> None: ...
    def reset_camera(self) -> None: ...
    def set_vsync(self, on: bool) -> None: ...
    def print_stats(self) -> None: ...
    def quit(self) -> None: ...


class Actions:
    """`perform("mode flat")` etc.: one method per key map action name."""

    def __init__(self, state: ViewState, status: ViewStatus, effects: Effects) -> None:
        self.state, self.status, self.effects = state, status, effects

    def perform(self, action: str) -> None:
        """Run a key map action, e.g. "mode flat", "shininess -1", "split"."""
        name, *args = action.split()
        handler = getattr(self, f"do_{name}", None)
        if handler is None:
            raise ValueError(f"unknown viewer action {action!r}")
        handler(*args)

    # ------------------------------------------------------------ views

    def do_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown shading mode {mode!r}")
        self.state.mode = mode

    def do_cycle_mode(self) -> None:
        self.state.mode = MODES[(MODES.index(self.state.mode) + 1) % len(MODES)]

    def do_split(self) -> None:
        self.state.view = "single" if self.state.view == "split" else "split"

    def do_difference(self) -> None:
        self.state.view = "single" if self.state.view == "difference" else "difference"

    def do_normals(self) -> None:
        i = NORMALS_MODES.index(self.state.normals)
        self.state.normals = NORMALS_MODES[(i + 1) % len(NORMALS_MODES)]

    def do_wireframe(self) -> None:
        self.state.wireframe = not self.state.wireframe

    def do_help(self) -> None:
        self.state.help = not self.state.help

    def do_hud(self) -> None:
        self.state.hud = not self.state.hud

    def do_auto(self) -> None:
        self.state.auto = not self.state.auto

    # ------------------------------------------------------------ normals and material

    def do_crease(self) -> None:
        """The file's normals -> split at the crease angle -> smooth, no split -> the file's."""
        self.state.crease = CREASE_CYCLE[self.state.crease]
        self.effects.rebuild_meshes()

    def do_crease_angle(self, delta: str) -> None:
        lo, hi = CREASE_RANGE
        self.state.crease_angle = min(max(self.state.crease_angle + float(delta), lo), hi)
        self.state.crease = True
        self.effects.rebuild_meshes()

    def do_shininess(self, steps: str) -> None:
        edits.change_shininess(self.effects.scene, int(steps))

    # ------------------------------------------------------------ lights

    def selected_light(self) -> Light | None:
        lights = self.effects.scene.lights
        if not lights:
            self.status.message = NO_LIGHTS
            return None
        return lights[self.state.light % len(lights)]

    def do_next_light(self) -> None:
        if self.selected_light() is not None:
            self.state.light = (self.state.light + 1) % len(self.effects.scene.lights)

    def do_toggle_light(self) -> None:
        light = self.selected_light()
        if light is not None:
            light.enabled = not light.enabled

    def do_move_light(self, axis: str, steps: str) -> None:
        light = self.selected_light()
        if light is not None:
            edits.move_light(light, self.effects.light_pivot(light), axis, int(steps))

    # ------------------------------------------------------------ the rest

    def do_screenshot(self, what: str = "view") -> None:
        self.effects.request_screenshot(what)

    def do_save_scene(self) -> None:
        self.effects.save_scene()

    def do_reset_camera(self) -> None:
        self.effects.reset_camera()

    def do_vsync(self) -> None:
        self.state.vsync = not self.state.vsync
        self.effects.set_vsync(self.state.vsync)

    def do_debug_stats(self) -> None:
        self.effects.print_stats()

    def do_quit(self) -> None:
        self.effects.quit()
