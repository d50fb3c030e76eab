"""The composition of a frame: the scene in one, three (split) or a difference view,
the mesh overlays, then the HUD (light glyphs and text), into whatever framebuffer is current.

Owns the overlay GL objects; all shading is `Renderer.draw`, unchanged. The camera is
passed in (the controller's orbit camera): each panel's is derived from it, per draw.
With `samples`, the single and split views are drawn multisampled (MultisampleTarget)
and resolved into the window before the HUD; the difference view, a measurement, is
always single-sampled.
"""

import dataclasses
import math

import moderngl
import numpy as np

from app.geometry.transforms import look_at, perspective
from app.render.programs import ProgramCache
from app.render.renderer import Renderer
from app.render.request import DrawRequest, DrawStats, Modes
from app.scene.contract import MIN_FOV_Y, MODES, Camera
from app.viewer.glstate import GLRegistry
from app.viewer.glyphs import Glyph, GlyphPainter, light_glyphs, meets
from app.viewer.hud import Hud, HudLayout
from app.viewer.normal_lines import NormalLines
from app.viewer.overlays import (
    ColorTarget,
    DifferenceView,
    MeshOverlays,
    MultisampleTarget,
    OverlayPrograms,
    Rect,
    ScreenQuad,
    info_rect,
    split_rects,
)
from app.viewer.state import ViewState

SEPARATOR_COLOR = (0.0, 0.0, 0.0)
OUTLINE_POINTS = 20_000  # scene vertices kept to outline the scene for the light glyphs
MAX_PANEL_FOV = 170.0  # degrees: a very thin panel gets a wide, not a degenerate, view
PANEL_RIM = 0.06       # of each half of a panel left empty around what it frames
BACKDROP = 0.5         # an object whose projection covers this share of the view (a floor)
                       # is not framed when others are: the objects in front of it are

NdcRect = tuple[float, float, float, float]  # x0, y0, x1, y1 in the window's NDC


def object_boxes(camera: Camera, aspect: float, parts: list[np.ndarray]) -> list[NdcRect] | None:
    """Each object's projected extent in the window's view (`parts`: its world points),
    clipped to the view, leaving out backdrops (an object covering BACKDROP of the view)
    when other objects remain; None when an object reaches behind the eye."""
    view = look_at(camera.eye, camera.target, camera.up)
    mvp = perspective(camera.fov_y, aspect, camera.near, camera.far) @ view
    boxes = []
    for points in parts:
        clip = np.hstack([points, np.ones((len(points), 1))]) @ mvp.T
        if not len(clip):
            continue
        if (clip[:, 3] <= 0).any():
            return None
        ndc = np.clip(clip[:, :2] / clip[:, 3:4], -1.0, 1.0)
        (x0, y0), (x1, y1) = ndc.min(axis=0), ndc.max(axis=0)
        if x1 > x0 and y1 > y0:
            boxes.append((float(x0), float(y0), float(x1), float(y1)))
    return [b for b in boxes if (b[2] - b[0]) * (b[3] - b[1]) < BACKDROP * 4.0] or boxes


def focus_rect(camera: Camera, aspect: float, parts: list[np.ndarray]) -> NdcRect | None:
    """Where the scene's objects lie in the window's view: the union of `object_boxes`;
    None when an object reaches behind the eye or nothing is in view."""
    framed = object_boxes(camera, aspect, parts)
    if not framed:
        return None
    b = np.array(framed)
    return float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max())


def panel_camera(camera: Camera, window: tuple[int, int], panel: tuple[int, int],
                 focus: NdcRect | None = None) -> Camera:
    """The window's camera for a panel of another shape, from the same eye (so every panel
    is lit and shaded as the window's view is). Without `focus`: the same target and a
    field of view that shows the panel at least the window's view both ways. With it (an
    NDC rect of the window's view, `focus_rect`): aimed at that rect's middle, with the
    field of view that frames it, PANEL_RIM from the panel's border, moved to stay inside
    the window's view (a panel never shows what the window does not)."""
    tan_half = math.tan(math.radians(camera.fov_y) / 2)
    window_aspect, panel_aspect = window[0] / window[1], panel[0] / panel[1]
    if focus is None:
        wanted = tan_half * max(1.0, window_aspect / panel_aspect)
        fov_y = min(math.degrees(2 * math.atan(wanted)), MAX_PANEL_FOV)
        return dataclasses.replace(camera, fov_y=fov_y)
    x0, y0, x1, y1 = focus
    tan_x = tan_half * window_aspect
    half = max((y1 - y0) / 2 * tan_half, (x1 - x0) / 2 * tan_x / panel_aspect) / (1 - PANEL_RIM)
    reach = (half * panel_aspect / tan_x, half / tan_half)  # the panel's half extent, window NDC
    if max(reach) >= 1.0:
        return panel_camera(camera, window, panel)
    cx = min(max((x0 + x1) / 2, reach[0] - 1), 1 - reach[0])
    cy = min(max((y0 + y1) / 2, reach[1] - 1), 1 - reach[1])
    forward = camera.target - camera.eye
    distance = float(np.linalg.norm(forward))
    f = forward / distance
    right = np.cross(f, camera.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, f)
    aim = f + right * (cx * tan_x) + up * (cy * tan_half)
    fov_y = min(max(math.degrees(2 * math.atan(half)), MIN_FOV_Y), MAX_PANEL_FOV)
    target = camera.eye + aim / np.linalg.norm(aim) * distance
    return dataclasses.replace(camera, target=target, fov_y=fov_y)


class FrameComposer:
    """Draws the view a ViewState asks for; `scene_points` (world, a subset of the scene's
    vertices, set per scene by the controller) outline the scene for the light glyphs."""

    def __init__(self, ctx: moderngl.Context, programs: ProgramCache, registry: GLRegistry) -> None:
        self.ctx, self.registry = ctx, registry
        self.programs = OverlayPrograms(programs)  # the renderer's cache: one for all programs
        self.quad = ScreenQuad(ctx, self.programs, registry)
        self.mesh_overlays = MeshOverlays(ctx, self.programs, registry)
        self.normal_lines = NormalLines(ctx, self.programs, registry)
        self.difference = DifferenceView(ctx, self.quad, registry)
        self.msaa = MultisampleTarget(ctx, registry)
        self.hud = Hud(ctx, self.quad, registry)
        self.glyphs = GlyphPainter(ctx, self.programs, registry)
        self.scene_points = np.zeros((1, 3))
        self.object_points: list[np.ndarray] = []  # world, per object: what a panel frames
        self.last_glyphs: list[tuple[Rect, list[Glyph]]] = []  # the last HUD's, for tests

    def outline(self, renderer: Renderer) -> None:
        """Per object, up to OUTLINE_POINTS / objects of its world vertices (finite): what
        the light glyphs keep clear of and a split panel frames."""
        points = renderer.world_points()
        counts = [len(m.positions) for m in renderer.meshes]
        parts = np.split(points, np.cumsum(counts)[:-1]) if counts else [points]
        keep = max(1, OUTLINE_POINTS // max(len(parts), 1))
        self.object_points = [p[np.isfinite(p).all(axis=1)][::max(1, len(p) // keep)]
                              for p in parts]
        self.scene_points = np.concatenate(self.object_points)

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
                  size: tuple[int, int], camera: Camera, modes: Modes | None = None,
                  samples: int = 0) -> list[DrawStats]:
        """Clear `screen` (of `size`) to the scene's background and draw the 3D view as
        `camera` sees it, with `samples` (0: single-sampled); the draws' stats. `modes` (one
        per object: auto) replaces the state's mode in the single view."""
        w, h = size
        background = [float(c) for c in renderer.scene.render.background]
        # fragment counts need an occlusion query: only when shown (the full panel; the split
        # view's summary of what each mode evaluates)
        count = state.hud == "full" or (state.hud != "off" and state.view == "split")
        if state.view == "difference":
            screen.viewport = (0, 0, w, h)
            screen.use()
            screen.clear(*background, 1.0, depth=1.0)
            request = DrawRequest(state.mode, (w, h), camera, count_fragments=count)
            return [self.difference.draw(renderer, request, screen, background)]
        target = self.msaa.bind(size, samples) if samples else screen
        target.viewport = (0, 0, w, h)
        target.use()
        if state.view == "split":
            stats = self._draw_split(renderer, state, target, size, camera, count)
        else:
            target.clear(*background, 1.0, depth=1.0)
            request = DrawRequest(modes or state.mode, (w, h), camera, count_fragments=count)
            stats = [self._draw_panel(renderer, state, request)]
        if samples:
            self.msaa.resolve(screen)
        return stats

    def draw_hud(self, renderer: Renderer, state: ViewState, layout: HudLayout,
                 size: tuple[int, int], camera: Camera) -> None:
        """The text boxes and the light glyphs of each view, placed off the boxes: over
        them, except a glyph no place clears (a light behind the full panel), drawn under
        its semi-opaque box so both stay visible and the text readable."""
        lights = renderer.scene.lights
        selected = state.light % len(lights) if lights else -1
        self.last_glyphs = []
        over: list[tuple[Rect, list[Glyph]]] = []

        def under(boxes: list) -> None:
            for rect, view_camera in self.views(state, size, camera):
                x, y, _w, h = rect
                top = size[1] - (y + h)  # the view's top row, y down
                avoid = tuple((b.x - x, b.y - top, b.w, b.h) for b in boxes)
                glyphs = light_glyphs(renderer.scene, view_camera, rect[2:], selected,
                                      self.scene_points, avoid)
                self.last_glyphs.append((rect, glyphs))
                self.glyphs.draw([g for g in glyphs if meets(g, avoid)], rect, size)
                over.append((rect, [g for g in glyphs if not meets(g, avoid)]))

        self.hud.draw(layout, size, self.difference.draw_legend,
                      self._scene_rects(state, size, camera), under)
        for rect, glyphs in over:
            self.glyphs.draw(glyphs, rect, size)

    def _scene_rects(self, state: ViewState, size: tuple[int, int], camera: Camera
                     ) -> list[tuple[int, int, int, int]]:
        """The objects' projected boxes (window pixels, y down) the full panel keeps clear
        of where a corner allows; none in the split view (its panel has its own cell)."""
        if state.view == "split" or state.hud != "full" or min(size) < 1:
            return []
        w, h = size
        return [(round((x0 + 1) / 2 * w), round((1 - y1) / 2 * h), round((x1 - x0) / 2 * w),
                 round((y1 - y0) / 2 * h))
                for x0, y0, x1, y1 in object_boxes(camera, w / h, self.object_points) or []]

    def views(self, state: ViewState, size: tuple[int, int], camera: Camera
              ) -> list[tuple[Rect, Camera]]:
        """Each 3D view on screen (GL viewport rect) and the camera it is drawn with."""
        if state.view != "split":
            return [((0, 0, *size), camera)]
        focus = focus_rect(camera, size[0] / size[1], self.object_points)
        return [(rect, panel_camera(camera, size, rect[2:], focus))
                for rect in split_rects(*size) if rect[2] >= 1 and rect[3] >= 1]

    def _draw_split(self, renderer: Renderer, state: ViewState, screen: moderngl.Framebuffer,
                    size: tuple[int, int], camera: Camera, count: bool) -> list[DrawStats]:
        """Each panel frames the scene's objects as the window's view shows them, from the
        same eye: the modes on the same part of the scene, as large as a panel allows; the
        fourth cell is left for the HUD."""
        background = [float(c) for c in renderer.scene.render.background]
        screen.clear(*SEPARATOR_COLOR, 1.0, depth=1.0)
        info = info_rect(*size)
        if info[2] >= 1 and info[3] >= 1:
            screen.clear(*background, 1.0, depth=1.0, viewport=info)
        stats = []
        views = dict(self.views(state, size, camera))
        for mode, rect in zip(MODES, split_rects(*size), strict=True):
            if rect not in views:
                continue  # a window too small for the grid
            screen.clear(*background, 1.0, depth=1.0, viewport=rect)
            request = DrawRequest(mode, rect[2:], views[rect], origin=rect[:2],
                                  count_fragments=count)
            stats.append(self._draw_panel(renderer, state, request))
        return stats

    def _draw_panel(self, renderer: Renderer, state: ViewState, request: DrawRequest) -> DrawStats:
        stats = renderer.draw(request)
        if state.wireframe or state.normals != "off":
            w, h = request.size
            frame = renderer.frame(request.camera, w / h)
            self.mesh_overlays.draw(renderer, frame, state.wireframe, "off", 0.0)
            if state.normals != "off":
                self.normal_lines.draw(renderer, frame, (w, h), state.normals, self.hud.scale)
        return stats

    def release(self) -> None:
        for part in (self.glyphs, self.hud, self.msaa, self.difference, self.normal_lines,
                     self.mesh_overlays, self.quad, self.programs):
            part.release()
