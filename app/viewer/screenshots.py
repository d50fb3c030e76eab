"""Screenshots: asked for by a key, taken by the next frame at the right point (before or
after the HUD), written to a new PNG that never overwrites one."""

from pathlib import Path

import moderngl
import numpy as np

from app.images import write_new_image
from app.viewer.state import ViewState


def screenshot_name(stem: str, state: ViewState, what: str) -> str:
    """`shadelab-sphere-phong.png`, `...-split-hud.png`, `...-diff-gouraud.png`, `...-auto.png`."""
    single = "auto" if state.auto else state.mode
    view = {"split": "split", "difference": f"diff-{state.mode}"}.get(state.view, single)
    suffix = "-hud" if what == "hud" else ""
    return f"shadelab-{stem}-{view}{suffix}.png"


def read_screen(screen: moderngl.Framebuffer, size: tuple[int, int]) -> np.ndarray:
    """The framebuffer as (h, w, 3) uint8, top row first (GL's row 0 is the bottom)."""
    w, h = size
    data = screen.read(viewport=(0, 0, w, h), components=3, alignment=1)
    return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]


class PendingShot:
    """One screenshot waiting for its stage ("view": no HUD, "hud": all of the window)."""

    def __init__(self) -> None:
        self.stage: str | None = None

    def request(self, what: str) -> None:
        self.stage = what

    def take(self, screen: moderngl.Framebuffer, size: tuple[int, int], stage: str,
             folder: Path, name: str) -> Path | None:
        """Write the PNG if one waits for `stage`; its path (raises ShadelabError on a bad folder)."""
        if self.stage != stage:
            return None
        self.stage = None
        return write_new_image(read_screen(screen, size), folder / name)  # name claimed atomically
