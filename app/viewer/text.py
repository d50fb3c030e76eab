"""HUD text drawn with Pillow: lines on a translucent panel, and their measurements.

The layout (app/viewer/layout.py) measures with the same functions the HUD
draws with, so a box it places is exactly the size of the image drawn in it.
"""

import functools

from PIL import Image, ImageDraw, ImageFont

PANEL_ALPHA = 170
TEXT_COLOR = (235, 235, 235, 255)
ERROR_COLOR = (255, 110, 100, 255)
ERROR_PREFIX = "!"  # a status line starting with this is drawn in the error colour


@functools.lru_cache(maxsize=16)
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
        image = Image.new("RGBA", (cell_width(text, font_px), ascent + descent))
        ImageDraw.Draw(image).text((0, 0), text, font=font, fill=color)
        _CELL_CACHE[key] = image
    return image


def cell_width(text: str, font_px: int) -> int:
    """Pixel width of one cell of text (what `_cell` allocates)."""
    return max(1, int(_font(font_px).getlength(text)) + 1)


def padding(font_px: int) -> int:
    """Panel padding around the text, each side."""
    return font_px // 2 + 2


def line_height(font_px: int) -> int:
    ascent, descent = _font(font_px).getmetrics()
    return ascent + descent + 2


def render_text(lines: list[str], font_px: int) -> Image.Image:
    """Lines on a translucent dark panel; tab-separated cells are aligned in columns."""
    rows = [[_cell(cell, font_px, ERROR_COLOR if line.startswith(ERROR_PREFIX) else TEXT_COLOR)
             for cell in line.removeprefix(ERROR_PREFIX).split("\t")] for line in lines]
    ncols = max((len(r) for r in rows), default=1)
    widths = [max((r[c].width for r in rows if len(r) > c and len(r) > 1), default=0)
              for c in range(ncols)]
    gap, pad, line_h = font_px, padding(font_px), line_height(font_px)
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


_SIZE_CACHE: dict[tuple, tuple[int, int]] = {}


def panel_size(lines: list[str], font_px: int) -> tuple[int, int]:
    """(width, height) of `render_text(lines, font_px)`, without drawing plain lines."""
    pad, n = padding(font_px), len(lines)
    if not any("\t" in line for line in lines):
        width = max((cell_width(line.removeprefix(ERROR_PREFIX), font_px) for line in lines),
                    default=0)
        return width + 2 * pad, line_height(font_px) * n + 2 * pad
    key = (tuple(lines), font_px)  # tables: the key list, which never changes
    if key not in _SIZE_CACHE:
        _SIZE_CACHE[key] = render_text(lines, font_px).size
    return _SIZE_CACHE[key]


def wrap(line: str, font_px: int, width: int) -> list[str]:
    """A plain line broken at spaces (inside words only if it must) into lines whose panel
    is at most `width` pixels wide; continuations are indented, errors stay errors."""
    prefix = ERROR_PREFIX if line.startswith(ERROR_PREFIX) else ""
    text = line.removeprefix(prefix)
    room = width - 2 * padding(font_px)
    if "\t" in text or cell_width(text, font_px) <= room:
        return [line]
    out: list[str] = []
    current = ""
    for word in text.split(" "):
        candidate = f"{current} {word}" if current else word
        if cell_width(candidate, font_px) <= room or not current.strip():
            current = candidate
            continue
        out.append(current.rstrip())
        current = "  " + word
    out.append(current.rstrip())
    out = out[:1] + ["  " + piece.strip() for piece in out[1:]]
    return [prefix + piece for line_ in out for piece in _break_word(line_, font_px, room)]


def _break_word(text: str, font_px: int, room: int) -> list[str]:
    """A line still too wide (one long word, a path): cut between characters."""
    pieces: list[str] = []
    while cell_width(text, font_px) > room and len(text) > 1:
        cut = len(text) - 1
        while cut > 1 and cell_width(text[:cut], font_px) > room:
            cut -= 1
        pieces.append(text[:cut])
        text = "  " + text[cut:] if cut > 2 else text[cut:]
    return [*pieces, text]
