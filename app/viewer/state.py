"""What the user has chosen (ViewState), and what the viewer has to tell (ViewStatus).

Plain data: the actions (app/viewer/actions.py) change it, the frame
composition (app/viewer/compose.py) and the HUD read it.
"""

from dataclasses import dataclass, field

from app.render.renderer import DrawStats
from app.viewer import edits

HUD_LEVELS = ("compact", "full", "off")  # what U cycles through
MODE_NAMES = {"flat": "flat", "gouraud": "Gouraud", "phong": "Phong"}


@dataclass
class ViewState:
    """The user's choices; the camera and the scene's light/material edits live with the scene."""

    mode: str = "phong"
    view: str = "single"          # single | split | difference
    normals: str = "off"          # one of overlays.NORMALS_MODES
    wireframe: bool = False
    help: int = 0                 # the key list's page shown (1, 2, ...); 0: hidden
    hud: str = "compact"          # one of HUD_LEVELS
    samples: int = 0              # multisampling of the 3D view (0: single sample)
    crease: bool | None = None    # None: the scene's own normal options
    crease_angle: float = edits.DEFAULT_CREASE
    light: int = 0                # selected light
    vsync: bool = True
    auto: bool = False            # A: each object's mode and level chosen by the budgets


@dataclass
class ViewStatus:
    """What the viewer reports: messages for the HUD, and the last frame's draws."""

    message: str = ""             # what happened last: a key's change, a screenshot, a note, an error
    shader_error: str = ""
    scene_error: str = ""
    frames: int = 0
    panels: list[DrawStats] = field(default_factory=list)  # the last frame's draws
