"""Profile plots drawn with Pillow, so a plain install (no matplotlib) draws the whole gallery."""

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

COLOURS = [(230, 90, 60), (70, 150, 230), (90, 190, 90), (220, 180, 60), (180, 110, 220)]
BACKGROUND = (255, 255, 255)
INK = (40, 40, 40)
GRID = (225, 225, 225)


@dataclass
class Series:
    label: str
    x: np.ndarray
    y: np.ndarray
    dashed: bool = False
    steps: bool = False  # drawn as a staircase (value held until the next sample)


def _font(size: int) -> ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


def _tick(value: float, span: float) -> str:
    """A tick label; rounding noise near zero (-1.2e-07) reads 0."""
    return f"{0.0 if abs(value) < 1e-6 * span else value:.3g}"


def line_plot(series: list[Series], size: tuple[int, int], title: str, x_label: str, y_label: str,
              y_range: tuple[float, float] | None = None, legend: str = "right") -> np.ndarray:
    """A line plot of `series` as an (H, W, 3) uint8 image, with axes, ticks and a legend in
    the top `legend` ("right" or "left") corner."""
    w, h = size
    img = Image.new("RGB", (w, h), BACKGROUND)
    draw = ImageDraw.Draw(img)
    fs = max(10, min(h // 15, w // 20))  # readable when the page shrinks a row to 1280 px
    left, right, top, bottom = 4 * fs, w - fs, 2 * fs, h - 3 * fs
    xs = np.concatenate([s.x for s in series])
    ys = np.concatenate([s.y for s in series])
    x0, x1 = float(xs.min()), float(xs.max())
    y0, y1 = y_range or (float(ys.min()), float(ys.max()))
    x1, y1 = (x1 if x1 > x0 else x0 + 1), (y1 if y1 > y0 else y0 + 1)

    def px(x: np.ndarray, y: np.ndarray) -> list[tuple[float, float]]:
        u = left + (np.asarray(x) - x0) / (x1 - x0) * (right - left)
        v = bottom - (np.asarray(y) - y0) / (y1 - y0) * (bottom - top)
        return list(zip(u.tolist(), v.tolist(), strict=True))

    for t in np.linspace(y0, y1, 5):
        (_, v), = px([x0], [t])
        draw.line([(left, v), (right, v)], fill=GRID)
        draw.text((left - 4, v), _tick(t, y1 - y0), fill=INK, anchor="rm", font=_font(fs))
    for t in np.linspace(x0, x1, 5):
        (u, _), = px([t], [y0])
        draw.text((u, bottom + 4), _tick(t, x1 - x0), fill=INK, anchor="ma", font=_font(fs))
    draw.rectangle([left, top, right, bottom], outline=INK)
    for i, s in enumerate(series):
        x, y = np.asarray(s.x, float), np.clip(np.asarray(s.y, float), y0, y1)
        if s.steps:
            x, y = np.repeat(x, 2)[1:], np.repeat(y, 2)[:-1]
        points = px(x, y)
        colour = COLOURS[i % len(COLOURS)]
        if s.dashed:  # dashes of about 8 pixels, whatever the sample spacing
            length = np.r_[0.0, np.cumsum(np.hypot(*np.diff(np.array(points), axis=0).T))]
            for j, (a, b) in enumerate(zip(points, points[1:], strict=False)):
                if int(length[j] // 8) % 2 == 0:
                    draw.line([a, b], fill=colour, width=2)
        else:
            draw.line(points, fill=colour, width=2)
        at = (right - 4, "ra") if legend == "right" else (left + 6, "la")
        draw.text((at[0], top + 4 + i * (fs + 3)), s.label, fill=colour, anchor=at[1], font=_font(fs))
    draw.text((w / 2, 4), title, fill=INK, anchor="ma", font=_font(fs))
    draw.text(((left + right) / 2, h - 4), x_label, fill=INK, anchor="md", font=_font(fs))
    draw.text((4, top - 4), y_label, fill=INK, anchor="ld", font=_font(fs))
    return np.asarray(img)


def bands(levels: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A strip of uniform grey bands, one per level (0..255), left to right."""
    w, h = size
    edges = np.linspace(0, w, len(levels) + 1).astype(int)
    column = np.repeat(np.asarray(levels, np.uint8), np.diff(edges))
    return np.repeat(np.repeat(column[None, :, None], h, axis=0), 3, axis=2)


def heat(values: np.ndarray, mask: np.ndarray, top: float, background=(255, 255, 255)) -> np.ndarray:
    """`values` (H, W) as an (H, W, 3) uint8 heat map, 0 black through red and yellow to
    white at `top` (and above); pixels outside `mask` get `background`."""
    t = np.clip(np.asarray(values, float) / max(top, 1e-12), 0.0, 1.0)
    rgb = np.stack([np.clip(3 * t, 0, 1), np.clip(3 * t - 1, 0, 1), np.clip(3 * t - 2, 0, 1)], axis=-1)
    out = np.empty(t.shape + (3,), np.uint8)
    out[...] = background
    out[mask] = np.round(rgb[mask] * 255).astype(np.uint8)
    return out


def label(image: np.ndarray, text: str, colour=(255, 255, 255)) -> np.ndarray:
    """`image` with `text` written in its top-left corner on a dark band."""
    img = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(img)
    fs = max(9, img.height // 18)
    box = draw.textbbox((4, 3), text, font=_font(fs))
    draw.rectangle([0, 0, box[2] + 4, box[3] + 3], fill=(0, 0, 0))
    draw.text((4, 3), text, fill=colour, font=_font(fs))
    return np.asarray(img)
