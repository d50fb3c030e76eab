"""Light glyphs: where each light is, drawn over the view while the HUD is on.

A point or spot light is a small ring with a cross at its projected position,
or an arrow at the view's edge pointing to it when it is outside the view; a
directional light, which has no position, is an arrow the way its light
travels, ending short of the scene's centre. Positions are computed on the CPU in
float64 (the renderer's own Frame), drawn as 1-pixel lines with the overlay
line program in normalised device coordinates.
"""

import math
from dataclasses import dataclass

import moderngl
import numpy as np

from app.render.attributes import floats, vertex_array
from app.render.uniforms import set_uniform
from app.scene.contract import Camera, Scene
from app.scene.frame import light_to_eye, prepare_frame
from app.viewer.glstate import GLRegistry
from app.viewer.overlays import OverlayPrograms, Rect

RING_RADIUS = 6          # pixels
RING_SEGMENTS = 16
ARROW_START = 1.0        # the arrow runs from centre - d * (radius * ARROW_START)
ARROW_END = 0.35         # to centre - d * (radius * ARROW_END)
ARROW_HEAD = 7           # pixels
EDGE_ARROW = 16          # pixels: the arrow at the edge towards a light outside the view
SELECTED_COLOR = (1.0, 0.85, 0.1, 1.0)
LIGHT_COLOR = (0.9, 0.9, 0.9, 1.0)
OFF_COLOR = (0.45, 0.45, 0.45, 1.0)
MAX_VERTICES = 4096


@dataclass
class Glyph:
    """One light's mark, in pixels of its view rect (x right, y down from the rect's top)."""

    light: int
    kind: str                    # "ring" (point, spot) or "arrow" (directional)
    at: tuple[float, float]      # ring centre, or arrow tip
    tail: tuple[float, float] | None = None
    color: tuple = LIGHT_COLOR


def project(projection: np.ndarray, eye_point: np.ndarray,
            size: tuple[int, int]) -> tuple[float, float] | None:
    """An eye-space point in pixels of a `size` view (y down); None behind the eye."""
    clip = projection @ np.append(eye_point, 1.0)
    if not clip[3] > 0:
        return None
    x, y = clip[0] / clip[3], clip[1] / clip[3]
    return (x + 1) / 2 * size[0], (1 - y) / 2 * size[1]


def light_glyphs(scene: Scene, camera: Camera, size: tuple[int, int], selected: int,
                 centre: np.ndarray, radius: float) -> list[Glyph]:
    """The glyph of each of the scene's lights in a view of `size` pixels; `centre` and
    `radius` (world) bound the scene, where directional arrows point."""
    frame = prepare_frame(scene, camera, size[0] / size[1])
    eye_centre = (frame.view @ np.append(centre, 1.0))[:3]
    glyphs = []
    for i, light in enumerate(scene.lights):
        eye = light_to_eye(light, frame.view, frame.eye_scale)
        color = SELECTED_COLOR if i == selected else LIGHT_COLOR if light.enabled else OFF_COLOR
        if light.type == "directional":
            reach = radius * frame.eye_scale
            tail = project(frame.projection,
                           eye_centre - eye.direction * reach * ARROW_START, size)
            tip = project(frame.projection,
                          eye_centre - eye.direction * reach * ARROW_END, size)
            if tail is not None and tip is not None:
                glyphs.append(Glyph(i, "arrow", tip, tail, color))
            continue
        at = project(frame.projection, eye.position, size)
        inset = RING_RADIUS + EDGE_ARROW + 2
        if at is not None and inset <= at[0] <= size[0] - inset and \
                inset <= at[1] <= size[1] - inset:
            glyphs.append(Glyph(i, "ring", at, None, color))
        elif np.any(eye.position[:2]):  # off the view: an arrow at its edge, pointing to it
            glyphs.append(_edge_arrow(i, eye.position, size, inset, color))
    return glyphs


def _edge_arrow(i: int, eye_position: np.ndarray, size: tuple[int, int], inset: float,
                color: tuple) -> Glyph:
    """An arrow at the view's edge towards a light outside it (or behind the eye): on
    screen, an eye-space point lies in the direction (x, -y) from the centre."""
    w, h = size
    dx, dy = float(eye_position[0]), -float(eye_position[1])
    half_w, half_h = max(w / 2 - inset, 0.0), max(h / 2 - inset, 0.0)
    reach = min(half_w / abs(dx) if dx else math.inf, half_h / abs(dy) if dy else math.inf)
    tip = (w / 2 + dx * reach, h / 2 + dy * reach)
    length = math.hypot(dx, dy)
    tail = (tip[0] - dx / length * EDGE_ARROW, tip[1] - dy / length * EDGE_ARROW)
    return Glyph(i, "arrow", tip, tail, color)


def glyph_segments(glyph: Glyph) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The glyph as line segments in pixels."""
    x, y = glyph.at
    if glyph.kind == "ring":
        r = RING_RADIUS
        ring = [(x + r * math.cos(a), y + r * math.sin(a))
                for a in np.linspace(0, 2 * math.pi, RING_SEGMENTS + 1)]
        return [*zip(ring, ring[1:], strict=False), ((x - r, y), (x + r, y)),
                ((x, y - r), (x, y + r))]
    tx, ty = glyph.tail
    dx, dy = x - tx, y - ty
    length = math.hypot(dx, dy)
    if length < 1:
        return [((x - 2, y - 2), (x + 2, y + 2)), ((x - 2, y + 2), (x + 2, y - 2))]
    ux, uy = dx / length, dy / length
    h = min(ARROW_HEAD, length / 2)
    left = (x - h * ux - h * 0.5 * uy, y - h * uy + h * 0.5 * ux)
    right = (x - h * ux + h * 0.5 * uy, y - h * uy - h * 0.5 * ux)
    return [((tx, ty), (x, y)), (left, (x, y)), (right, (x, y))]


class GlyphPainter:
    """Draws glyphs as lines over the bound framebuffer (a buffer of its own, reused)."""

    def __init__(self, ctx: moderngl.Context, programs: OverlayPrograms,
                 registry: GLRegistry) -> None:
        self.ctx, self.programs, self.registry = ctx, programs, registry
        self.buffer: moderngl.Buffer | None = None
        self.vao: moderngl.VertexArray | None = None
        self._generation = -1

    def draw(self, glyphs: list[Glyph], rect: Rect, window: tuple[int, int]) -> None:
        """Glyphs of a view occupying GL viewport `rect` of the window."""
        if not glyphs:
            return
        self._ensure()
        program = self.programs["wire"]
        set_uniform(program, "u_mvp", np.eye(4))
        set_uniform(program, "u_depth_bias", 0.0)
        x, y, w, h = rect
        self.ctx.viewport = (x, y, w, h)
        self.ctx.disable(moderngl.DEPTH_TEST)
        for glyph in glyphs:
            points = [p for seg in glyph_segments(glyph) for p in seg]
            ndc = np.array([(2 * px / w - 1, 1 - 2 * py / h, 0.0)
                            for px, py in points[:MAX_VERTICES]], dtype="f4")
            self.buffer.write(ndc.tobytes())
            set_uniform(program, "u_color", glyph.color)
            self.vao.render(moderngl.LINES, vertices=len(ndc))

    def _ensure(self) -> None:
        if self.buffer is None:
            self.buffer = self.registry.track(self.ctx.buffer(reserve=MAX_VERTICES * 12))
        if self._generation != self.programs.generation:
            self.registry.release(self.vao)
            self.vao = self.registry.track(vertex_array(
                self.ctx, self.programs["wire"], self.buffer, floats("in_position")))
            self._generation = self.programs.generation

    def release(self) -> None:
        self.registry.release(self.vao)
        self.registry.release(self.buffer)
        self.vao = self.buffer = None
        self._generation = -1
