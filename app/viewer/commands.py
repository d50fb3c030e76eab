"""What a key asks of the viewer, as typed values: the key map (app/viewer/keymap.py) binds
keys to these, and app/viewer/actions.py performs them.

Each command is a frozen dataclass; one whose value is out of range raises ValueError
when it is made, so a bad binding fails at import, not at the first key press.
"""

from dataclasses import dataclass

from app.scene.contract import MODES

VIEWS = ("split", "difference")   # the views a key toggles (the single view is the other state)
LIGHT_AXES = ("yaw", "pitch")


class Command:
    """Base of every viewer command."""


@dataclass(frozen=True)
class SetMode(Command):
    """Shade with `mode` (one of MODES)."""

    mode: str

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"unknown shading mode {self.mode!r}; expected one of {', '.join(MODES)}")


@dataclass(frozen=True)
class CycleMode(Command):
    """flat -> Gouraud -> Phong -> flat."""


@dataclass(frozen=True)
class ToggleAuto(Command):
    """Auto quality on / off."""


@dataclass(frozen=True)
class ToggleView(Command):
    """Into `view` (one of VIEWS), or back to the single view."""

    view: str

    def __post_init__(self) -> None:
        if self.view not in VIEWS:
            raise ValueError(f"unknown view {self.view!r}; expected one of {', '.join(VIEWS)}")


@dataclass(frozen=True)
class CycleNormals(Command):
    """The normals overlay: off -> vertex -> face -> both."""


@dataclass(frozen=True)
class ToggleWireframe(Command):
    """The wireframe overlay on / off."""


@dataclass(frozen=True)
class CycleCrease(Command):
    """The file's normals -> split at the crease angle -> smooth -> the file's."""


@dataclass(frozen=True)
class ChangeCreaseAngle(Command):
    """The crease angle by `degrees` (and split at it)."""

    degrees: float


@dataclass(frozen=True)
class ChangeShininess(Command):
    """Every material's exponent up (`steps` > 0) or down."""

    steps: int


@dataclass(frozen=True)
class NextLight(Command):
    """Select the next light."""


@dataclass(frozen=True)
class MoveLight(Command):
    """Swing the selected light about `axis` (one of LIGHT_AXES) by `steps`."""

    axis: str
    steps: int

    def __post_init__(self) -> None:
        if self.axis not in LIGHT_AXES:
            raise ValueError(f"unknown light axis {self.axis!r}; expected one of "
                             f"{', '.join(LIGHT_AXES)}")


@dataclass(frozen=True)
class ToggleLight(Command):
    """The selected light on / off."""


@dataclass(frozen=True)
class ToggleMultisampling(Command):
    """Anti-aliasing (multisampling) of the 3D view on / off."""


@dataclass(frozen=True)
class Screenshot(Command):
    """A PNG of the 3D view, or of the whole window with `hud`."""

    hud: bool = False


@dataclass(frozen=True)
class SaveScene(Command):
    """The view as a new scene TOML."""


@dataclass(frozen=True)
class ResetCamera(Command):
    """Back to the scene's camera."""


@dataclass(frozen=True)
class ToggleVsync(Command):
    """Vsync on / off."""


@dataclass(frozen=True)
class Help(Command):
    """The key list: shown, its next page, hidden."""


@dataclass(frozen=True)
class CycleHud(Command):
    """The HUD: compact -> full -> off."""


@dataclass(frozen=True)
class DebugStats(Command):
    """Print the debug counters as JSON."""


@dataclass(frozen=True)
class Quit(Command):
    """Close the window."""
