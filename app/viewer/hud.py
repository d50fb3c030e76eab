"""The HUD: status text drawn with Pillow into a texture and blended over the view.

Text is rasterised on the CPU only when it changes; the timing line is
sampled a few times per second (FrameTimer.snapshot), so a steady view
re-uploads nothing. Texture sizes are rounded up to TEXTURE_STEP pixels so
text that grows by a character does not reallocate.
"""

import functools
import statistics
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import moderngl
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from app.render.uniforms import set_uniform
from app.viewer.glstate import GLRegistry
from app.viewer.overlays import Rect, ScreenQuad

TEXTURE_STEP = 64
BASE_FONT_PX = 13
PANEL_ALPHA = 170
TEXT_COLOR = (235, 235, 235, 255)
ERROR_COLOR = (255, 110, 100, 255)
ERROR_PREFIX = "!"  # a status line starting with this is drawn in the error colour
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


@functools.lru_cache(maxsize=8)
def _font(font_px: int) -> ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=font_px)  # Pillow's bundled font: no system fonts needed


_CELL_CACHE: dict[tuple[str, int, tuple], Image.Image] = {}
_CELL_CACHE_LIMIT = 128  # about 4 MB of line images at most


def _cell(text: str, font_px: int, color: tuple) -> Image.Image:
    """One cell of text, rasterised once: status lines mostly repeat from frame to frame."""
    key = (text, font_px, color)
    image = _CELL_CACHE.get(key)
    if image is None:
        if len(_CELL_CACHE) >= _CELL_CACHE_LIMIT:
            _CELL_CACHE.clear()  # numbers in the status change: keep the cache bounded
        font = _font(font_px)
        ascent, descent = font.getmetrics()
        image = Image.new("RGBA", (max(1, int(font.getlength(text)) + 1), ascent + descent))
        ImageDraw.Draw(image).text((0, 0), text, font=font, fill=color)
        _CELL_CACHE[key] = image
    return image


def render_text(lines: list[str], font_px: int) -> Image.Image:
    """Lines on a translucent dark panel; tab-separated cells are aligned in columns."""
    rows = [[_cell(cell, font_px, ERROR_COLOR if line.startswith(ERROR_PREFIX) else TEXT_COLOR)
             for cell in line.removeprefix(ERROR_PREFIX).split("\t")] for line in lines]
    ncols = max((len(r) for r in rows), default=1)
    widths = [max((r[c].width for r in rows if len(r) > c and len(r) > 1), default=0)
              for c in range(ncols)]
    gap, pad = font_px, font_px // 2 + 2
    line_h = _cell("Hg", font_px, TEXT_COLOR).height + 2
    text_w = max((_row_width(r, widths, gap) for r in rows), default=0)
    image = Image.new("RGBA", (text_w + 2 * pad, line_h * len(lines) + 2 * pad),
                      (0, 0, 0, PANEL_ALPHA))
    for i, row in enumerate(rows):
        x = pad
        for c, cell in enumerate(row):
            image.alpha_composite(cell, (x, pad + i * line_h))
            x += (widths[c] if len(row) > 1 else 0) + gap
    return image


def _row_width(row: list[Image.Image], widths: list[int], gap: int) -> int:
    if len(row) == 1:
        return row[0].width
    return sum(widths[: len(row) - 1]) + gap * (len(row) - 1) + row[-1].width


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


@dataclass
class HudLayout:
    """What the HUD shows this frame (filled by the controller)."""

    status: list[str]
    help: list[str] | None = None
    labels: list[tuple[str, Rect]] = field(default_factory=list)  # split-view panel names
    legend: Rect | None = None                                     # difference colour scale
    legend_text: str = ""


class Hud:
    """Status panel (top-left), help (top-right), panel labels and legend."""

    def __init__(self, ctx: moderngl.Context, quad: ScreenQuad, registry: GLRegistry) -> None:
        self.ctx, self.quad, self.registry = ctx, quad, registry
        self.status = TextPanel(ctx, registry)
        self.help = TextPanel(ctx, registry)
        self.labels = [TextPanel(ctx, registry) for _ in range(3)]
        self.legend = TextPanel(ctx, registry)
        self.scale = 1.0  # HiDPI: framebuffer pixels per window unit

    @property
    def font_px(self) -> int:
        return max(8, round(BASE_FONT_PX * self.scale))

    def draw(self, layout: HudLayout, viewport: tuple[int, int],
             legend_drawer: Callable[[Rect, tuple[int, int]], None] | None = None) -> None:
        """Blend the panels over whatever is in the bound framebuffer."""
        ctx, font, margin = self.ctx, self.font_px, round(MARGIN * self.scale)
        ctx.viewport = (0, 0, *viewport)
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        try:
            self._panel(self.status, layout.status, font, margin, margin, viewport)
            if layout.help:
                x = max(margin, viewport[0] - margin - render_width(layout.help, font))
                self._panel(self.help, layout.help, font, x, margin, viewport)
            for panel, (text, rect) in zip(self.labels, layout.labels, strict=False):
                self._panel(panel, [text], font, rect[0] + margin, margin, viewport,
                            from_top=False)
            if layout.legend is not None and legend_drawer is not None:
                legend_drawer(layout.legend, viewport)
                lx, ly, _, lh = layout.legend
                self._panel(self.legend, [layout.legend_text], font, lx, ly + lh + 2, viewport,
                            from_top=False)
        finally:
            ctx.disable(moderngl.BLEND)

    def _panel(self, panel: TextPanel, lines: list[str], font: int, x: int, y: int,
               viewport: tuple[int, int], from_top: bool = True) -> None:
        panel.update(lines, font)
        panel.draw(self.quad, x, y, viewport, from_top)

    def release(self) -> None:
        for panel in (self.status, self.help, self.legend, *self.labels):
            panel.release()


_WIDTH_CACHE: dict[tuple, int] = {}


def render_width(lines: list[str], font_px: int) -> int:
    """Pixel width of a text panel (cached: the help text never changes)."""
    key = (tuple(lines), font_px)
    if key not in _WIDTH_CACHE:
        _WIDTH_CACHE[key] = render_text(lines, font_px).width
    return _WIDTH_CACHE[key]


def count(n: int) -> str:
    """1234567 -> '1,234,567'."""
    return f"{n:,}"


def vec(v: np.ndarray, digits: int = 2) -> str:
    return "(" + " ".join(f"{x:.{digits}f}" for x in np.asarray(v, dtype=float)) + ")"

