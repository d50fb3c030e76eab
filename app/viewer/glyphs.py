"""Light glyphs: where each light is, drawn over the view while the HUD is on.

A point or spot light is a small ring with a cross at its projected position,
or an arrow at the view's edge pointing to it when it is outside the view; a
directional light, which has no position, is a short arrow the way its light
travels on screen, ending just outside the scene: beyond the line that supports
the projected vertices on the side the light comes from, so it never crosses the
model's silhouette (unless the model fills the view on that side: then it sits at
the view's edge). Positions are computed on the CPU in float64 (the renderer's
own Frame), drawn as 1-pixel lines with the overlay line program in normalised
device coordinates.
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
ARROW_LENGTH = 36        # pixels: a directional light's arrow
ARROW_GAP = 6            # pixels between its tip and the scene's supporting line
MIN_ARROW = 12           # pixels: shorter than this, the arrow moves to the view's edge
SLIDE_STEP = 24          # pixels: how an arrow slides along the outline off the HUD
AXIAL = 0.2              # a light travelling within this (sine) of the view axis: from above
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
                 points: np.ndarray, avoid: tuple[Rect, ...] = ()) -> list[Glyph]:
    """The glyph of each of the scene's lights in a view of `size` pixels; `points` (world,
    e.g. a subset of the scene's vertices) outline the scene for the directional arrows,
    which also keep clear of the `avoid` rects (the HUD's boxes: x, y down, w, h in pixels
    of the view) where sliding along the outline allows."""
    frame = prepare_frame(scene, camera, size[0] / size[1])
    outline = _projected(frame, points, size)
    glyphs = []
    for i, light in enumerate(scene.lights):
        eye = light_to_eye(light, frame.view, frame.eye_scale)
        color = SELECTED_COLOR if i == selected else LIGHT_COLOR if light.enabled else OFF_COLOR
        if light.type == "directional":
            glyphs.append(_direction_arrow(i, eye.direction, outline, size, color, avoid))
            continue
        at = project(frame.projection, eye.position, size)
        inset = RING_RADIUS + EDGE_ARROW + 2
        if at is not None and inset <= at[0] <= size[0] - inset and \
                inset <= at[1] <= size[1] - inset:
            glyphs.append(Glyph(i, "ring", at, None, color))
        elif np.any(eye.position[:2]):  # off the view: an arrow at its edge, pointing to it
            glyphs.append(_clear_of(_edge_arrow(i, eye.position, size, inset, color), size,
                                    inset, (*avoid, _bounds(outline))))
    return glyphs


def _bounds(outline: np.ndarray) -> Rect:
    """The outline's bounding rect (x, y down, w, h), a pixel spare each side."""
    (x0, y0), (x1, y1) = outline.min(axis=0) - 1, outline.max(axis=0) + 1
    return float(x0), float(y0), float(x1 - x0), float(y1 - y0)


def _clear_of(glyph: Glyph, size: tuple[int, int], inset: float, avoid: tuple[Rect, ...]) -> Glyph:
    """An edge arrow slid along the view's edge, either way, off the
    `avoid` rects (the HUD's boxes, the scene's bounds); as it is when no place is clear."""
    tip, tail = np.array(glyph.at), np.array(glyph.tail)
    along = tip - tail
    across = np.array([-along[1], along[0]]) / max(float(np.linalg.norm(along)), 1e-9)
    lo, hi = np.full(2, inset / 2), np.array(size, dtype=np.float64) - inset / 2
    for slide in _slides(size):
        moved = Glyph(glyph.light, "arrow", tuple(tip + across * slide),
                      tuple(tail + across * slide), glyph.color)
        inside = ((tip + across * slide >= lo) & (tip + across * slide <= hi)).all()
        if inside and not meets(moved, avoid):
            return moved
    return glyph


def _projected(frame, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """`points` (world) in pixels of the view (y down), those in front of the eye; the
    view's centre when none is."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    clip = np.hstack([p, np.ones((len(p), 1))]) @ (frame.projection @ frame.view).T
    front = clip[:, 3] > 0
    ndc = clip[front, :2] / clip[front, 3:4]
    ndc = ndc[np.isfinite(ndc).all(axis=1)]
    if not len(ndc):
        return np.array([[size[0] / 2, size[1] / 2]])
    return np.stack([(ndc[:, 0] + 1) / 2 * size[0], (1 - ndc[:, 1]) / 2 * size[1]], axis=1)


def _direction_arrow(i: int, direction: np.ndarray, outline: np.ndarray, size: tuple[int, int],
                     color: tuple, avoid: tuple[Rect, ...] = ()) -> Glyph:
    """An arrow along a directional light's on-screen travel, from the side it comes from,
    its tip ARROW_GAP beyond the outline's supporting line on that side (slid along that
    line, either way, as far as the view reaches, to keep clear of `avoid`)."""
    travel = np.array([direction[0], -direction[1]], dtype=np.float64)  # screen: y down
    length = float(np.linalg.norm(travel))
    travel = travel / length if length > AXIAL else np.array([0.0, 1.0])
    source = -travel  # the side the light comes from
    centre = (outline.min(axis=0) + outline.max(axis=0)) / 2
    reach = float((outline @ source).max() - centre @ source)  # to the supporting line
    base = centre + source * (reach + ARROW_GAP)
    across = np.array([-source[1], source[0]])
    first: Glyph | None = None  # the unslid arrow, when nothing is clear
    for slide in _slides(size):
        tip = base + across * slide
        room = _room(tip, source, size)
        if room < MIN_ARROW:
            continue
        glyph = Glyph(i, "arrow", tuple(tip), tuple(tip + source * min(ARROW_LENGTH, room)), color)
        if not meets(glyph, avoid):
            return glyph
        first = first or glyph
    if first is not None:
        return first
    # the scene fills the view on that side: an arrow at its edge
    middle = np.array(size, dtype=np.float64) / 2
    tail = middle + source * _room(middle, source, size)
    return Glyph(i, "arrow", tuple(tail + travel * EDGE_ARROW), tuple(tail), color)


def meets(glyph: Glyph, rects: tuple[Rect, ...]) -> bool:
    """Whether the glyph's lines (bounding box, ARROW_HEAD spare) touch any y-down rect
    (plain floats: this runs for every slide tried, every frame)."""
    points = [p for seg in glyph_segments(glyph) for p in seg]
    xs, ys = [float(p[0]) for p in points], [float(p[1]) for p in points]
    x0, y0 = min(xs) - ARROW_HEAD, min(ys) - ARROW_HEAD
    x1, y1 = max(xs) + ARROW_HEAD, max(ys) + ARROW_HEAD
    return any(x0 < rx + rw and rx < x1 and y0 < ry + rh and ry < y1 for rx, ry, rw, rh in rects)


def _slides(size: tuple[int, int]) -> tuple[float, ...]:
    """Offsets to try, nearest first, either way, as far as the view reaches: a large box
    (the full panel, the key list) is left even when its edge is far."""
    steps = -(-max(size) // SLIDE_STEP)
    return (0.0, *[float(k * SLIDE_STEP * sign) for k in range(1, steps + 1) for sign in (1, -1)])


def _room(start: np.ndarray, direction: np.ndarray, size: tuple[int, int]) -> float:
    """How far from `start` along `direction` stays inside the view (1 pixel in); negative
    when `start` is outside it."""
    lo, hi = np.array([1.0, 1.0]), np.array(size, dtype=np.float64) - 1
    if not ((start >= lo) & (start <= hi)).all():
        return -1.0
    limits = [((hi[k] if direction[k] > 0 else lo[k]) - start[k]) / direction[k]
              for k in range(2) if abs(direction[k]) > 1e-12]
    return float(min(limits)) if limits else float("inf")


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
