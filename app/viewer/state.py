"""What the user has chosen (ViewState), and what the viewer has to tell (ViewStatus).

Plain data: the actions (app/viewer/actions.py) change it, the frame
composition (app/viewer/compose.py) and the HUD read it.
"""

from dataclasses import dataclass, field

from app.render.renderer import DrawStats
from app.viewer import edits


@dataclass
class ViewState:
    """The user's choices; the camera and the scene's light/material edits live with the scene."""

    mode: str = "phong"
    view: str = "single"          # single | split | difference
    normals: str = "off"          # one of overlays.NORMALS_MODES
    wireframe: bool = False
    help: bool = False
    hud: bool = True
    crease: bool | None = None    # None: the scene's own normal options
    crease_angle: float = edits.DEFAULT_CREASE
    light: int = 0                # selected light
    vsync: bool = True
    auto: bool = False            # A: each object's mode and level chosen by the budgets


@dataclass
class ViewStatus:
    """What the viewer reports: messages for the HUD, and the last frame's draws."""

    message: str = ""             # last screenshot path or error
    shader_error: str = ""
    scene_error: str = ""
    frames: int = 0
    panels: list[DrawStats] = field(default_factory=list)  # the last frame's draws
