"""The 3D view held while auto quality decides at a still camera.

A still view's pixels do not change until the choice drawn does, so redrawing it every
frame spends the frame's time on the same image, and on two cores that time is what the
decision waits for. While a still decision is in progress the viewer draws the view once,
keeps its pixels here, and copies them into the next frames (one blit; the HUD is drawn
over them as ever). The time the redraw took goes to deciding's GL units instead, and
while the worker holds the decision the loop waits that long for input, leaving it the
CPU: frames keep their rate, a key or a drag is answered in the next frame, and the
decision finishes sooner (docs/adaptive.md, "In the viewer").
"""

from __future__ import annotations

from collections.abc import Callable

import moderngl

from app.render.request import DrawStats
from app.scene.contract import Camera, Scene
from app.viewer.auto import AutoQuality, edits_key, view_key
from app.viewer.glstate import GLRegistry


class HeldView:
    """The pixels of one drawn view, the key they answer, their draws' stats and what a
    frame cost while it was drawn (`ms`, the credit a held frame hands to deciding)."""

    def __init__(self, ctx: moderngl.Context, registry: GLRegistry) -> None:
        self.ctx, self.registry = ctx, registry
        self.key: tuple | None = None
        self.ms = 0.0
        self.stats: list[DrawStats] = []
        self._size: tuple[int, int] | None = None
        self._color = self._fbo = None

    def holds(self, key: tuple) -> bool:
        return self.key is not None and key == self.key

    def hold(self, screen: moderngl.Framebuffer, size: tuple[int, int], key: tuple,
             ms: float, stats: list[DrawStats]) -> None:
        """Keep `screen`'s colour (the view just drawn, before the HUD) for `key`."""
        if self._size != tuple(size):
            self._free()
            self._color = self.registry.track(self.ctx.renderbuffer(size, 4))
            self._fbo = self.registry.track(self.ctx.framebuffer([self._color]))
            self._size = tuple(size)
        self.ctx.copy_framebuffer(self._fbo, screen)
        screen.use()
        self.key, self.ms, self.stats = key, ms, stats

    def show(self, screen: moderngl.Framebuffer) -> list[DrawStats]:
        """Copy the held view into `screen` (bound after); the stats it was drawn with."""
        self.ctx.copy_framebuffer(screen, self._fbo)
        screen.use()
        return self.stats

    def forget(self) -> float:
        """Hold nothing; 0.0, the wait a frame without a held view allows."""
        self.key, self.stats = None, []
        return 0.0

    def release(self) -> None:
        self.forget()
        self._free()

    def _free(self) -> None:
        for obj in (self._fbo, self._color):
            self.registry.release(obj)
        self._color = self._fbo = None
        self._size = None


def auto_view(auto: AutoQuality, held: HeldView, screen: moderngl.Framebuffer,
              scene: Scene, camera: Camera, size: tuple[int, int], now: float, signature: tuple,
              draw: Callable[..., list[DrawStats]]) -> tuple[list[DrawStats], float]:
    """A frame's view with auto on: auto's update, then the view held while a still decision
    goes on and nothing it shows changed (`signature`: what else the picture depends on),
    else drawn by `draw(renderer, modes)` (auto's choice, or None, None) and held if a
    still decision is in progress.
    Returns the draws' stats and how long the loop may wait for input before the next frame
    (what is left of a held view's frame time while the worker holds the decision, else 0)."""
    shown = (view_key(camera, size), edits_key(scene), signature)  # what update() keeps

    def key() -> tuple:  # ... and the choice drawn, which it may change
        d = auto.decision if auto.drawing() is not None else None
        return (*shown, tuple((c.mode, c.level) for c in d.choices) if d is not None else None)

    still = auto.deciding == "error"
    auto.update(scene, camera, size, now, spare_ms=held.ms if still and held.holds(key()) else 0.0)
    drawn_key = key()
    if auto.deciding == "error" and held.holds(drawn_key):
        # waiting for the worker, the loop waits out what is left of a drawn frame's time
        wait = max(held.ms - auto.update_ms, 0.0) / 1e3 if auto.waiting else 0.0
        return held.show(screen), wait
    stats = draw(*(auto.drawing() or (None, None)))
    if auto.deciding == "error" and auto.rest_known:  # held at what measured frames cost
        held.hold(screen, size, drawn_key, auto.rest_ms, stats)
    else:
        held.forget()
    return stats, 0.0
