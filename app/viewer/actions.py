"""What each key does: the key map's commands (app/viewer/commands.py) over the view state
and the scene's data.

No GL here. What a command needs beyond the state — the scene being edited, a pivot
for the light, rebuilding meshes, a screenshot, the window — it asks of its `Effects`
(the viewer), so the actions can be tested on a plain scene. Each action also says what
it changed, in words, in `ViewStatus.message`: the compact HUD's second line.
"""

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from app.geometry.normals import CREASE_RANGE
from app.scene.contract import DEFAULT_SAMPLES, MODES, Light, Scene
from app.viewer import commands as cmd
from app.viewer import edits
from app.viewer.overlays import NORMALS_MODES
from app.viewer.state import HUD_LEVELS, MODE_NAMES, ViewState, ViewStatus

NO_LIGHTS = "this scene has no lights: the headlight follows the camera"
CREASE_CYCLE = {None: True, True: False, False: None}  # ViewState.crease, what C does next
MODE_COST = {"flat": "lit once per face", "gouraud": "lit once per vertex",
             "phong": "lit once per pixel"}
VIEW_SAID = {"single": "single view", "split": "flat | Gouraud / Phong from one eye (B: back)",
             "difference": "|mode - Phong| per pixel (D: back)"}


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
    def help_pages(self) -> int: ...
    def scene_samples(self) -> int: ...
    def quit(self) -> None: ...


class Actions:
    """`perform(SetMode("flat"))` etc.: one handler per command type."""

    def __init__(self, state: ViewState, status: ViewStatus, effects: Effects) -> None:
        self.state, self.status, self.effects = state, status, effects
        self._handlers: dict[type[cmd.Command], Callable[[Any], None]] = {
            cmd.SetMode: self._set_mode, cmd.CycleMode: self._cycle_mode,
            cmd.ToggleAuto: self._auto, cmd.ToggleView: self._view,
            cmd.CycleNormals: self._normals, cmd.ToggleWireframe: self._wireframe,
            cmd.CycleCrease: self._crease, cmd.ChangeCreaseAngle: self._crease_angle,
            cmd.ChangeShininess: self._shininess, cmd.NextLight: self._next_light,
            cmd.MoveLight: self._move_light, cmd.ToggleLight: self._toggle_light,
            cmd.ToggleMultisampling: self._multisampling,
            cmd.Screenshot: lambda c: effects.request_screenshot("hud" if c.hud else "view"),
            cmd.SaveScene: lambda _c: effects.save_scene(),
            cmd.ResetCamera: self._reset_camera, cmd.ToggleVsync: self._vsync,
            cmd.Help: self._help, cmd.CycleHud: self._hud,
            cmd.DebugStats: lambda _c: effects.print_stats(),
            cmd.Quit: lambda _c: effects.quit(),
        }

    def perform(self, command: cmd.Command) -> None:
        """Run one command. Raises TypeError for something that is not a viewer command."""
        handler = self._handlers.get(type(command))
        if handler is None:
            raise TypeError(f"not a viewer command: {command!r}")
        handler(command)

    def _said(self, text: str) -> None:
        self.status.message = text

    # ------------------------------------------------------------ views

    def _set_mode(self, c: cmd.SetMode) -> None:
        self.state.mode = c.mode
        self._said(f"{MODE_NAMES[c.mode]}: {MODE_COST[c.mode]}")

    def _cycle_mode(self, _c: cmd.CycleMode) -> None:
        self._set_mode(cmd.SetMode(MODES[(MODES.index(self.state.mode) + 1) % len(MODES)]))

    def _view(self, c: cmd.ToggleView) -> None:
        self.state.view = "single" if self.state.view == c.view else c.view
        self._said(VIEW_SAID[self.state.view])

    def _normals(self, _c: cmd.CycleNormals) -> None:
        i = NORMALS_MODES.index(self.state.normals)
        self.state.normals = NORMALS_MODES[(i + 1) % len(NORMALS_MODES)]
        self._said(f"normals shown: {self.state.normals}")

    def _wireframe(self, _c: cmd.ToggleWireframe) -> None:
        self.state.wireframe = not self.state.wireframe
        self._said(f"wireframe {_on(self.state.wireframe)}")

    def _help(self, _c: cmd.Help) -> None:
        """Shown at page 1, then each page in turn, then hidden."""
        pages = max(self.effects.help_pages(), 1)
        self.state.help = self.state.help + 1 if self.state.help < pages else 0

    def _hud(self, _c: cmd.CycleHud) -> None:
        self.state.hud = HUD_LEVELS[(HUD_LEVELS.index(self.state.hud) + 1) % len(HUD_LEVELS)]

    def _auto(self, _c: cmd.ToggleAuto) -> None:
        self.state.auto = not self.state.auto
        self._said(f"auto quality {_on(self.state.auto)}")

    def _multisampling(self, _c: cmd.ToggleMultisampling) -> None:
        on = self.effects.scene_samples() or DEFAULT_SAMPLES
        self.state.samples = 0 if self.state.samples else on
        self._said(f"anti-aliasing {self.state.samples}x" if self.state.samples
                   else "anti-aliasing off (single sample)")

    # ------------------------------------------------------------ normals and material

    def _crease(self, _c: cmd.CycleCrease) -> None:
        """The file's normals -> split at the crease angle -> smooth, no split -> the file's."""
        self.state.crease = CREASE_CYCLE[self.state.crease]
        self.effects.rebuild_meshes()
        self._said({None: "normals: the scene's own", True: f"normals split at "
                    f"{self.state.crease_angle:g} degrees", False: "normals smooth, no split"}
                   [self.state.crease])

    def _crease_angle(self, c: cmd.ChangeCreaseAngle) -> None:
        lo, hi = CREASE_RANGE
        self.state.crease_angle = min(max(self.state.crease_angle + float(c.degrees), lo), hi)
        self.state.crease = True
        self.effects.rebuild_meshes()
        self._said(f"normals split at {self.state.crease_angle:g} degrees")

    def _shininess(self, c: cmd.ChangeShininess) -> None:
        edits.change_shininess(self.effects.scene, c.steps)
        shown = " ".join(f"{o.material.shininess:.0f}" for o in self.effects.scene.objects[:4])
        self._said(f"shininess {shown}")

    # ------------------------------------------------------------ lights

    def selected_light(self) -> Light | None:
        lights = self.effects.scene.lights
        if not lights:
            self.status.message = NO_LIGHTS
            return None
        return lights[self.state.light % len(lights)]

    def _next_light(self, _c: cmd.NextLight) -> None:
        if self.selected_light() is not None:
            self.state.light = (self.state.light + 1) % len(self.effects.scene.lights)
            self._said(f"light {self.state.light + 1} of {len(self.effects.scene.lights)} selected")

    def _toggle_light(self, _c: cmd.ToggleLight) -> None:
        light = self.selected_light()
        if light is not None:
            light.enabled = not light.enabled
            self._said(f"light {self.state.light + 1} {_on(light.enabled)}")

    def _move_light(self, c: cmd.MoveLight) -> None:
        light = self.selected_light()
        if light is not None:
            edits.move_light(light, self.effects.light_pivot(light), c.axis, c.steps)
            self._said(f"light {self.state.light + 1} moved ({light.type})")

    # ------------------------------------------------------------ the rest

    def _reset_camera(self, _c: cmd.ResetCamera) -> None:
        self.effects.reset_camera()
        self._said("camera reset")

    def _vsync(self, _c: cmd.ToggleVsync) -> None:
        self.state.vsync = not self.state.vsync
        self.effects.set_vsync(self.state.vsync)
        self._said(f"vsync {_on(self.state.vsync)}")


def _on(flag: bool) -> str:
    return "on" if flag else "off"
