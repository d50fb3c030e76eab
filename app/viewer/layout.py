"""Where the HUD's text boxes go: inside the window, clear of each other, text never clipped.

The status goes top-left, wrapped to the window's width; the key list under it
(right-aligned), in as many columns as the room below needs; split-view labels
along the bottom of their panels; the difference legend bottom-right. From the
HUD's font size down, the full status is tried, then the brief one (its first
line and its messages); the first that fits is drawn.
Pure placement over text measurements (app/viewer/text.py): no GL.
"""

import functools
from dataclasses import dataclass, field

from app.viewer.text import cell_width, panel_size, wrap

Rect = tuple[int, int, int, int]  # x, y, width, height
MIN_FONT_PX = 9
MAX_HELP_COLUMNS = 4
LEGEND_BAR = (160, 10)  # window units


@dataclass
class HudLayout:
    """What the HUD shows this frame (filled by app/viewer/status.py)."""

    status: list[str]
    brief: list[str] = field(default_factory=list)  # the status when room is short
    help: list[str] | None = None
    labels: list[tuple[str, Rect]] = field(default_factory=list)  # split panels (GL rects)
    legend_text: str | None = None                              # difference colour scale


@dataclass(frozen=True)
class Box:
    """A text panel's place: window pixels, y down from the top-left corner."""

    name: str
    lines: tuple[str, ...]
    font_px: int
    x: int
    y: int
    w: int
    h: int

    def overlaps(self, other: "Box") -> bool:
        return (self.x < other.x + other.w and other.x < self.x + self.w and
                self.y < other.y + other.h and other.y < self.y + self.h)

    def inside(self, size: tuple[int, int]) -> bool:
        return self.x >= 0 and self.y >= 0 and self.x + self.w <= size[0] and \
            self.y + self.h <= size[1]


@dataclass
class Placement:
    boxes: list[Box]
    bar: Rect | None = None  # the legend's colour bar, like a Box (y down)
    fits: bool = True


def place(layout: HudLayout, size: tuple[int, int], font_px: int, scale: float = 1.0,
          margin: int = 8) -> Placement:
    """The boxes of `layout` in a window of `size` pixels, at the largest font that fits."""
    smallest = min(round(MIN_FONT_PX * scale), font_px)  # HiDPI: as small on screen, no smaller
    fonts = list(range(font_px, smallest - 1, -1))
    briefs = [False, True] if layout.brief else [False]
    for font in fonts:
        for brief in briefs:
            found = _try(layout, size, font, scale, margin, brief)
            if found is not None:
                return found
    return _try(layout, size, fonts[-1], scale, margin, briefs[-1], force=True)  # tiny window


def _try(layout: HudLayout, size: tuple[int, int], font: int, scale: float, margin: int,
         brief: bool, force: bool = False) -> Placement | None:
    w, h = size
    room = w - 2 * margin
    bottom, bar = _bottom_boxes(layout, size, font, scale, margin)
    top = min((b.y for b in bottom), default=h)
    if bar is not None:
        top = min(top, bar[1])
    status = _box("status", _wrapped(layout.brief if brief else layout.status, font, room),
                  font, margin, margin)
    boxes = [status, *bottom]
    fits = status.x + status.w <= w - margin and status.y + status.h <= top - margin
    if layout.help:
        help_boxes = _help_columns(tuple(layout.help), font, margin, status.y + status.h + margin,
                                   top - margin, w - margin)
        if help_boxes is None:
            fits = False
            help_boxes = _help_columns(tuple(layout.help), font, margin, status.y + status.h + margin,
                                       h, w, columns=MAX_HELP_COLUMNS) or ()
        boxes += help_boxes
    fits = fits and all(b.inside(size) for b in boxes)
    if not fits and not force:
        return None
    return Placement(boxes, bar, fits)


def _box(name: str, lines: list[str], font: int, x: int, y: int) -> Box:
    bw, bh = panel_size(lines, font)
    return Box(name, tuple(lines), font, x, y, bw, bh)


def _wrapped(lines: list[str], font: int, width: int) -> list[str]:
    return [piece for line in lines for piece in wrap(line, font, width)]


def _bottom_boxes(layout: HudLayout, size: tuple[int, int], font: int, scale: float,
                  margin: int) -> tuple[list[Box], Rect | None]:
    """Split labels at the bottom of their panels; the legend's bar and text bottom-right."""
    w, h = size
    boxes = []
    for i, (text, (px, _py, pw, _ph)) in enumerate(layout.labels):
        lines = _wrapped([text], font, pw - 2 * margin)
        _, lh = panel_size(lines, font)
        boxes.append(_box(f"label{i}", lines, font, px + margin, h - margin - lh))
    bar = None
    if layout.legend_text is not None:
        bw = min(round(LEGEND_BAR[0] * scale), w - 2 * margin)
        bh = round(LEGEND_BAR[1] * scale)
        bar = (w - margin - bw, h - margin - bh, bw, bh)
        lines = _wrapped([layout.legend_text], font, w - 2 * margin)
        tw, th = panel_size(lines, font)
        boxes.append(_box("legend", lines, font, w - margin - tw, bar[1] - 2 - th))
    return boxes, bar


@functools.lru_cache(maxsize=256)
def _help_columns(lines: tuple[str, ...], font: int, gap: int, top: int, bottom: int, right: int,
                  columns: int | None = None) -> tuple[Box, ...] | None:
    """The key list in the fewest columns that fit between `top` and `bottom`, from `gap`
    to `right` (descriptions wrapped to the column); None when even MAX_HELP_COLUMNS do not."""
    for n in ([columns] if columns else range(1, MAX_HELP_COLUMNS + 1)):
        column_w = (right - gap - gap * (n - 1)) // n
        chunks = _columns(_table_entries(tuple(lines), font, column_w), n)
        sizes = [panel_size(c, font) for c in chunks]
        width = sum(s[0] for s in sizes) + gap * (n - 1)
        if columns is None and (max(s[1] for s in sizes) > bottom - top or right - width < gap):
            continue
        x, boxes = right - width, []
        for i, (chunk, (cw, _)) in enumerate(zip(chunks, sizes, strict=True)):
            boxes.append(_box(f"help{i}", chunk, font, x, top))
            x += cw + gap
        return tuple(boxes)
    return None


@functools.lru_cache(maxsize=256)  # the key list is fixed: per font and column width
def _table_entries(lines: tuple[str, ...], font: int, width: int) -> list[list[str]]:
    """"keys<TAB>what" lines as entries of rows, `what` wrapped so a row fits `width`."""
    keys_w = max((cell_width(line.split("\t")[0], font) for line in lines if "\t" in line),
                 default=0)
    room = width - keys_w - font  # the table's gap between its columns is one font size
    entries = []
    for line in lines:
        if "\t" not in line:
            entries.append([line])
            continue
        keys, what = line.split("\t", 1)
        pieces = wrap(what, font, room)
        entries.append([f"{keys}\t{pieces[0]}", *[f"\t{p}" for p in pieces[1:]]])
    return entries


def _columns(entries: list[list[str]], n: int) -> list[list[str]]:
    """Entries dealt into at most `n` columns of nearly equal rows, never split; a column
    does not start with a blank line."""
    per = -(-sum(len(e) for e in entries) // n)
    chunks: list[list[str]] = [[]]
    for entry in entries:
        if len(chunks[-1]) + len(entry) > per and chunks[-1] and len(chunks) < n:
            chunks.append([])
        if entry == [""] and not chunks[-1]:
            continue
        chunks[-1].extend(entry)
    return chunks
