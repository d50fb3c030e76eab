"""The composition of a frame: the scene in one, three (split) or a difference view,
the mesh overlays, then the HUD (light glyphs and text), into whatever framebuffer is current.

Owns the overlay GL objects; all shading is `Renderer.draw`, unchanged. The camera is
passed in (the controller's orbit camera): each panel's is derived from it, per draw.
"""

import dataclasses
import math

import moderngl
import numpy as np

from app.render.programs import ProgramCache
from app.render.renderer import Renderer
from app.render.request import DrawRequest, DrawStats, Modes
from app.scene.contract import MODES, Camera
from app.viewer.glstate import GLRegistry
from app.viewer.glyphs import Glyph, GlyphPainter, light_glyphs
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
MAX_PANEL_FOV = 170.0  # degrees: a very thin panel gets a wide, not a degenerate, view


def panel_camera(camera: Camera, window: tuple[int, int], panel: tuple[int, int]) -> Camera:
    """The window's camera for a panel of another shape: the same eye, target and up, and
    a vertical field of view that shows the panel at least the window's view both ways."""
    tan_half = math.tan(math.radians(camera.fov_y) / 2)
    window_aspect, panel_aspect = window[0] / window[1], panel[0] / panel[1]
    wanted = tan_half * max(1.0, window_aspect / panel_aspect)
    fov_y = min(math.degrees(2 * math.atan(wanted)), MAX_PANEL_FOV)
    return dataclasses.replace(camera, fov_y=fov_y)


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
        self.glyphs = GlyphPainter(ctx, self.programs, registry)
        self.scene_bounds = (np.zeros(3), np.zeros(3))  # world; the controller's, per scene
        self.last_glyphs: list[tuple[Rect, list[Glyph]]] = []  # the last HUD's, for tests

    def warm_up(self, renderer: Renderer) -> None:
        """Draw each mode once offscreen, so whatever programs the renderer picks for this
        scene are compiled now and switching modes later compiles nothing."""
        target = ColorTarget(self.ctx, (2, 2), self.registry)
        try:
            target.fbo.use()
            for mode in MODES:
                renderer.draw(DrawRequest(mode, (2, 2)))
        finally:
            target.release()

    def draw_view(self, renderer: Renderer, state: ViewState, screen: moderngl.Framebuffer,
                  size: tuple[int, int], camera: Camera, modes: Modes | None = None
                  ) -> list[DrawStats]:
        """Clear `screen` (of `size`) to the scene's background and draw the 3D view as
        `camera` sees it; the draws' stats. `modes` (one per object: auto) replaces the
        state's mode in the single view."""
        w, h = size
        screen.viewport = (0, 0, w, h)
        screen.use()
        background = [float(c) for c in renderer.scene.render.background]
        screen.clear(*background, 1.0, depth=1.0)
        count = state.hud  # fragment counts need an occlusion query: only when shown
        if state.view == "split":
            return self._draw_split(renderer, state, screen, size, camera, count)
        if state.view == "difference":
            request = DrawRequest(state.mode, (w, h), camera, count_fragments=count)
            return [self.difference.draw(renderer, request, screen, background)]
        request = DrawRequest(modes or state.mode, (w, h), camera, count_fragments=count)
        return [self._draw_panel(renderer, state, request)]

    def draw_hud(self, renderer: Renderer, state: ViewState, layout: HudLayout,
                 size: tuple[int, int], camera: Camera) -> None:
        """The text boxes, then the light glyphs of each view over them (a light moved
        behind the status must stay visible)."""
        lo, hi = self.scene_bounds
        centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
        lights = renderer.scene.lights
        selected = state.light % len(lights) if lights else -1
        self.hud.draw(layout, size, self.difference.draw_legend)
        self.last_glyphs = []
        for rect, view_camera in self.views(state, size, camera):
            glyphs = light_glyphs(renderer.scene, view_camera, rect[2:], selected, centre, radius)
            self.glyphs.draw(glyphs, rect, size)
            self.last_glyphs.append((rect, glyphs))

    def views(self, state: ViewState, size: tuple[int, int], camera: Camera
              ) -> list[tuple[Rect, Camera]]:
        """Each 3D view on screen (GL viewport rect) and the camera it is drawn with."""
        if state.view != "split":
            return [((0, 0, *size), camera)]
        return [(rect, panel_camera(camera, size, rect[2:]))
                for rect in split_rects(*size) if rect[2] >= 1]

    def _draw_split(self, renderer: Renderer, state: ViewState, screen: moderngl.Framebuffer,
                    size: tuple[int, int], camera: Camera, count: bool) -> list[DrawStats]:
        """Each panel shows all the window would, at the same eye: the modes on the same
        pixels of the scene, not three crops of it."""
        background = [float(c) for c in renderer.scene.render.background]
        screen.clear(*SEPARATOR_COLOR, 1.0, depth=1.0)
        stats = []
        for mode, rect in zip(MODES, split_rects(*size), strict=True):
            if rect[2] < 1:
                continue  # a window narrower than three pixels
            screen.clear(*background, 1.0, depth=1.0, viewport=rect)
            request = DrawRequest(mode, rect[2:], panel_camera(camera, size, rect[2:]),
                                  origin=rect[:2], count_fragments=count)
            stats.append(self._draw_panel(renderer, state, request))
        return stats

    def _draw_panel(self, renderer: Renderer, state: ViewState, request: DrawRequest) -> DrawStats:
        stats = renderer.draw(request)
        if state.wireframe or state.normals != "off":
            w, h = request.size
            self.mesh_overlays.draw(renderer, renderer.frame(request.camera, w / h),
                                    state.wireframe, state.normals, self.normal_length)
        return stats

    def release(self) -> None:
        for part in (self.glyphs, self.hud, self.difference, self.mesh_overlays, self.quad, self.programs):
            part.release()
