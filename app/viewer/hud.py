"""The HUD: status text drawn with Pillow into a texture and blended over the view.

Text is rasterised on the CPU only when it changes; the timing line is
sampled a few times per second (FrameTimer.snapshot), so a steady view
re-uploads nothing. Texture sizes are rounded up to TEXTURE_STEP pixels so
text that grows by a character does not reallocate.
"""

import statistics
from collections import deque
from collections.abc import Callable

import moderngl
import numpy as np
from PIL import Image

from app.render.uniforms import set_uniform
from app.viewer.glstate import GLRegistry
from app.viewer.layout import Box, HudLayout, Placement, clear_corner, place
from app.viewer.overlays import Rect, ScreenQuad
from app.viewer.text import render_text

TEXTURE_STEP = 64
BASE_FONT_PX = 13
MARGIN = 8


class FrameTimer:
    """Frame-to-frame intervals; median over the last second, sampled for display."""

    def __init__(self, window: float = 1.0, refresh: float = 0.25) -> None:
        self.window, self.refresh = window, refresh
        self._samples: deque[tuple[float, float]] = deque()
        self._last: float | None = None
        self._shown: tuple[float, float] = (0.0, 0.0)
        self._shown_at = -1e9

    def tick(self, now: float) -> None:
        """Record a frame presented at `now` (seconds, monotonic)."""
        if self._last is not None:
            self._samples.append((now, now - self._last))
        self._last = now
        while self._samples and self._samples[0][0] < now - self.window:
            self._samples.popleft()

    def pause(self) -> None:
        """Forget the last frame time (minimised): the gap is not a frame interval."""
        self._last = None

    def median_ms(self) -> float:
        if not self._samples:
            return 0.0
        return statistics.median(dt for _, dt in self._samples) * 1000.0

    def snapshot(self, now: float) -> tuple[float, float]:
        """(median frame ms, fps), refreshed at most every `refresh` seconds."""
        if now - self._shown_at >= self.refresh:
            ms = self.median_ms()
            self._shown = (ms, 1000.0 / ms if ms > 0 else 0.0)
            self._shown_at = now
        return self._shown


def _round_up(n: int, step: int = TEXTURE_STEP) -> int:
    return max(step, -(-n // step) * step)


class TextPanel:
    """One block of text as a texture; re-rendered only when its text changes."""

    def __init__(self, ctx: moderngl.Context, registry: GLRegistry) -> None:
        self.ctx, self.registry = ctx, registry
        self.texture: moderngl.Texture | None = None
        self.size = (0, 0)  # of the text image; the texture may be larger
        self._key: tuple | None = None

    def update(self, lines: list[str], font_px: int) -> None:
        key = (tuple(lines), font_px)
        if key == self._key:
            return
        self._key = key
        image = render_text(lines, font_px)
        self.size = image.size
        tex_size = (_round_up(image.width), _round_up(image.height))
        canvas = Image.new("RGBA", tex_size, (0, 0, 0, 0))
        canvas.paste(image, (0, 0))
        if self.texture is None or self.texture.size != tex_size:
            self.registry.release(self.texture)
            self.texture = self.registry.track(self.ctx.texture(tex_size, 4))
            self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)  # pixel-exact text
        self.texture.write(canvas.tobytes())

    def draw(self, quad: ScreenQuad, x: int, y: int, viewport: tuple[int, int],
             from_top: bool = True) -> None:
        """Draw with the text's top-left `y` pixels below the window's top (or its
        bottom-left `y` pixels above the window's bottom when not `from_top`)."""
        if self.texture is None:
            return
        tw, th = self.texture.size
        if from_top:
            bottom = viewport[1] - y - th
        else:
            bottom = y - (th - self.size[1])  # the texture's padding rows are below the text
        self.texture.use(0)
        set_uniform(quad.program("text"), "u_texture", 0)
        quad.draw("text", (x, bottom, tw, th), viewport)

    def release(self) -> None:
        self.registry.release(self.texture)
        self.texture, self._key = None, None


class Hud:
    """The text boxes of app/viewer/layout.py (status, key list, panel labels, legend text)
    and the legend's colour bar; `boxes` are the last frame's, for tests."""

    def __init__(self, ctx: moderngl.Context, quad: ScreenQuad, registry: GLRegistry) -> None:
        self.ctx, self.quad, self.registry = ctx, quad, registry
        self.panels: dict[str, TextPanel] = {}
        self.scale = 1.0  # HiDPI: framebuffer pixels per window unit
        self.placement = Placement([])
        self._placed: tuple | None = None
        self.corner = "top-left"  # where a lone full panel went last (app/viewer/layout.py)

    @property
    def font_px(self) -> int:
        return max(8, round(BASE_FONT_PX * self.scale))

    @property
    def boxes(self) -> list[Box]:
        return self.placement.boxes

    def draw(self, layout: HudLayout, viewport: tuple[int, int],
             legend_drawer: Callable[[Rect, tuple[int, int]], None] | None = None,
             scene_rects: list[Rect] | None = None,
             under: Callable[[list[Box]], None] | None = None) -> None:
        """Blend the panels over whatever is in the bound framebuffer; a lone full panel
        goes to the corner that covers least of `scene_rects` (pixels, y down). `under` is
        called with the placed boxes before they are drawn (what goes beneath them)."""
        ctx = self.ctx
        key = (repr(layout), tuple(viewport), self.font_px, self.scale)
        if key != self._placed:  # the status text changes a few times a second, not per frame
            self.placement = place(layout, viewport, self.font_px, self.scale,
                                   round(MARGIN * self.scale))
            self._placed = key
        if scene_rects and not layout.compact and not layout.help:
            self.placement, self.corner = clear_corner(self.placement, viewport,
                                                       round(MARGIN * self.scale), scene_rects,
                                                       self.corner)
        if under is not None:
            under(self.placement.boxes)
        ctx.viewport = (0, 0, *viewport)
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        try:
            for box in self.placement.boxes:
                panel = self.panels.get(box.name)
                if panel is None:
                    panel = self.panels[box.name] = TextPanel(ctx, self.registry)
                panel.update(list(box.lines), box.font_px)
                panel.draw(self.quad, box.x, box.y, viewport)
            bar = self.placement.bar
            if bar is not None and legend_drawer is not None:
                x, y, w, h = bar
                legend_drawer((x, viewport[1] - y - h, w, h), viewport)  # GL: from the bottom
        finally:
            ctx.disable(moderngl.BLEND)

    def release(self) -> None:
        for panel in self.panels.values():
            panel.release()
        self.panels.clear()


def count(n: int) -> str:
    """1234567 -> '1,234,567'."""
    return f"{n:,}"


def vec(v: np.ndarray, digits: int = 2) -> str:
    return "(" + " ".join(f"{x:.{digits}f}" for x in np.asarray(v, dtype=float)) + ")"

