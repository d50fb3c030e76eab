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


@functools.lru_cache(maxsize=8192)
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


def panel_size(lines: list[str] | tuple[str, ...], font_px: int) -> tuple[int, int]:
    """(width, height) of `render_text(lines, font_px)`, measured without drawing."""
    return _panel_size(tuple(lines), font_px)


@functools.lru_cache(maxsize=1024)  # the key list's columns are measured once per layout
def _panel_size(lines: tuple[str, ...], font_px: int) -> tuple[int, int]:
    rows = [[cell_width(cell, font_px) for cell in line.removeprefix(ERROR_PREFIX).split("\t")]
            for line in lines]
    ncols = max((len(r) for r in rows), default=1)
    widths = [max((r[c] for r in rows if len(r) > c and len(r) > 1), default=0)
              for c in range(ncols)]
    text_w = max((r[0] if len(r) == 1 else sum(widths[:len(r) - 1]) + font_px * (len(r) - 1)
                  + r[-1] for r in rows), default=0)
    pad = padding(font_px)
    return text_w + 2 * pad, line_height(font_px) * len(lines) + 2 * pad


@functools.lru_cache(maxsize=1024)  # most status lines repeat from frame to frame
def wrap(line: str, font_px: int, width: int) -> tuple[str, ...]:
    """A plain line broken at spaces (inside words only if it must) into lines whose panel
    is at most `width` pixels wide; continuations are indented, errors stay errors."""
    prefix = ERROR_PREFIX if line.startswith(ERROR_PREFIX) else ""
    text = line.removeprefix(prefix)
    room = width - 2 * padding(font_px)
    if "\t" in text or cell_width(text, font_px) <= room:
        return (line,)
    words, out = text.split(" "), []
    while words:
        indent = "  " if out else ""
        k = _most_words(words, indent, font_px, room)
        piece = indent + " ".join(words[:k]).strip()
        words = words[k:]
        if piece.strip():
            out.append(piece)
    return tuple(prefix + p for line_ in out for p in _break_word(line_, font_px, room))


def ellipsize(line: str, font_px: int, width: int) -> str:
    """`line` cut at the end, with "...", so that its panel is at most `width` pixels wide
    (unchanged when it fits; an error stays an error)."""
    if _panel_size((line,), font_px)[0] <= width:
        return line
    prefix = ERROR_PREFIX if line.startswith(ERROR_PREFIX) else ""
    text = line.removeprefix(prefix)
    lo, hi = 0, len(text)
    while lo < hi:  # the longest head that fits with the dots
        mid = (lo + hi + 1) // 2
        if _panel_size((prefix + text[:mid].rstrip() + "...",), font_px)[0] <= width:
            lo = mid
        else:
            hi = mid - 1
    return prefix + text[:lo].rstrip() + "..."


def _most_words(words: list[str], indent: str, font_px: int, room: int) -> int:
    """How many leading words fit on one line (at least one: `_break_word` cuts it)."""
    lo, hi = 1, len(words)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if cell_width(indent + " ".join(words[:mid]).strip(), font_px) <= room:
            lo = mid
        else:
            hi = mid - 1
    return lo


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
