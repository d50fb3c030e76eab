"""The composition of a frame: the scene in one, three (split) or a difference view,
the mesh overlays, then the HUD, into whatever framebuffer is current.

Owns the overlay GL objects; all shading is `Renderer.draw`, unchanged.
"""


import moderngl

from app.render.programs import ProgramCache
from app.render.renderer import DrawStats, Renderer
from app.scene.contract import MODES
from app.viewer.glstate import GLRegistry
from app.viewer.hud import Hud, HudLayout
from app.viewer.overlays import (
    ColorTarget,
    DifferenceView,
    MeshOverlays,
    OverlayPrograms,
    Rect,
    ScreenQuad,
    split_rects,
)
from app.viewer.state import ViewState

SEPARATOR_COLOR = (0.0, 0.0, 0.0)


class FrameComposer:
    """Draws the view a ViewState asks for; `normal_length` is the scene's, in world units."""

    def __init__(self, ctx: moderngl.Context, programs: ProgramCache, registry: GLRegistry) -> None:
        self.ctx, self.registry = ctx, registry
        self.normal_length = 0.0
        self.programs = OverlayPrograms(programs)  # the renderer's cache: one for all programs
        self.quad = ScreenQuad(ctx, self.programs, registry)
        self.mesh_overlays = MeshOverlays(ctx, self.programs, registry)
        self.difference = DifferenceView(ctx, self.quad, registry)
        self.hud = Hud(ctx, self.quad, registry)

    def warm_up(self, renderer: Renderer) -> None:
        """Draw each mode once offscreen, so whatever programs the renderer picks for this
        scene are compiled now and switching modes later compiles nothing."""
        target = ColorTarget(self.ctx, (2, 2), self.registry)
        try:
            target.fbo.use()
            for mode in MODES:
                renderer.draw(mode, 2, 2)
        finally:
            target.release()

    def draw_view(self, renderer: Renderer, state: ViewState, screen: moderngl.Framebuffer,
                  size: tuple[int, int]) -> list[DrawStats]:
        """Clear `screen` to the scene's background and draw the 3D view; the draws' stats."""
        w, h = size
        screen.viewport = (0, 0, w, h)
        screen.use()
        background = [float(c) for c in renderer.scene.render.background]
        screen.clear(*background, 1.0, depth=1.0)
        count = state.hud  # fragment counts need an occlusion query: only when shown
        if state.view == "split":
            return self._draw_split(renderer, state, screen, size, count)
        if state.view == "difference":
            return [self.difference.draw(renderer, state.mode, screen, (0, 0, w, h),
                                         background, count)]
        return [self._draw_panel(renderer, state, state.mode, (0, 0, w, h), count)]

    def draw_hud(self, layout: HudLayout, size: tuple[int, int]) -> None:
        self.hud.draw(layout, size, self.difference.draw_legend)

    def _draw_split(self, renderer: Renderer, state: ViewState, screen: moderngl.Framebuffer,
                    size: tuple[int, int], count: bool) -> list[DrawStats]:
        background = [float(c) for c in renderer.scene.render.background]
        screen.clear(*SEPARATOR_COLOR, 1.0, depth=1.0)
        stats = []
        for mode, rect in zip(MODES, split_rects(*size), strict=True):
            if rect[2] < 1:
                continue  # a window narrower than three pixels
            screen.clear(*background, 1.0, depth=1.0, viewport=rect)
            stats.append(self._draw_panel(renderer, state, mode, rect, count))
        return stats

    def _draw_panel(self, renderer: Renderer, state: ViewState, mode: str, rect: Rect,
                    count: bool) -> DrawStats:
        x, y, w, h = rect
        stats = renderer.draw(mode, w, h, count_fragments=count, origin=(x, y))
        if state.wireframe or state.normals != "off":
            self.mesh_overlays.draw(renderer, renderer.frame(w / h), state.wireframe,
                                    state.normals, self.normal_length)
        return stats

    def release(self) -> None:
        for part in (self.hud, self.difference, self.mesh_overlays, self.quad, self.programs):
            part.release()
