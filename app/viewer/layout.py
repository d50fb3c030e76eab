"""Where the HUD's text boxes go: inside the window, clear of each other, text never clipped.

The status goes top-left of its area (the window, or the split view's fourth cell): the
compact lines cut to a width that keeps the box within COMPACT_SHARE of the window, or
the full panel wrapped to the area's width (the compact lines when it does not fit). The
key list goes under it, right-aligned, in columns of at least HELP_COLUMN_PX, and in pages
when the window cannot hold it all: the font never shrinks below the HUD's. Split-view
labels go top-left of their panels, the difference legend bottom-right, a notice in the
middle. A lone full panel moves to the corner that covers least of the model
(`clear_corner`). Pure placement over text measurements (app/viewer/text.py): no GL.
"""

import dataclasses
import functools
from dataclasses import dataclass, field

from app.viewer.text import cell_width, ellipsize, line_height, padding, panel_size, wrap

Rect = tuple[int, int, int, int]  # x, y, width, height
MAX_HELP_COLUMNS = 4
HELP_COLUMN_PX = 280       # window units: narrower columns wrap every description
LEGEND_BAR = (160, 10)     # window units
COMPACT_SHARE = 0.07       # of the window's area, at most, for the compact status box ...
COMPACT_WIDTH = 0.45       # ... unless that is narrower than this share of a small window's width
NOTICE_SHARE = 0.6         # of the window's width, at most, for a notice


@dataclass
class HudLayout:
    """What the HUD shows this frame (filled by app/viewer/status.py); rects are GL's
    (x, y from the bottom-left, width, height)."""

    status: list[str]
    brief: list[str] = field(default_factory=list)  # the status when room is short
    compact: bool = False                          # cut the status's lines, never wrap them
    help: list[str] | None = None                  # "keys<TAB>what" rows
    help_page: int = 1
    labels: list[tuple[str, Rect]] = field(default_factory=list)  # split panels
    status_area: Rect | None = None                # where the status goes (None: the window)
    split_summary: list[str] = field(default_factory=list)       # under the status, split view
    legend_text: str | None = None                 # difference colour scale
    notice: str | None = None                      # a note in the middle of the view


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

    @property
    def area(self) -> int:
        return self.w * self.h


@dataclass
class Placement:
    boxes: list[Box]
    bar: Rect | None = None  # the legend's colour bar, like a Box (y down)
    fits: bool = True
    help_pages: int = 0      # pages the key list needs at this size (0: not shown)


def place(layout: HudLayout, size: tuple[int, int], font_px: int, scale: float = 1.0,
          margin: int = 8) -> Placement:
    """The boxes of `layout` in a window of `size` pixels: the full status if it fits,
    else the brief one; forced (clipped by the window) only when even that does not fit."""
    briefs = [False, True] if layout.brief and not layout.compact else [False]
    for brief in briefs:
        found = _try(layout, size, font_px, scale, margin, brief)
        if found.fits:
            return found
    return found  # a tiny window: what fits least badly


def _try(layout: HudLayout, size: tuple[int, int], font: int, scale: float, margin: int,
         brief: bool) -> Placement:
    w, h = size
    ax, ay, aw, ah = _area(layout.status_area, size)
    bottom, bar = _bottom_boxes(layout, size, font, scale, margin)
    top = min((b.y for b in bottom), default=h)
    if bar is not None:
        top = min(top, bar[1])
    lines = layout.brief if brief else layout.status
    if layout.compact or brief:
        status = _compact_box(lines, font, ax + margin, ay + margin, aw - 2 * margin, size)
    else:
        status = _box("status", _wrapped(lines, font, aw - 2 * margin), font, ax + margin,
                      ay + margin)
    boxes = [status, *_labels(layout, size, font, margin), *bottom]
    status_end = top if layout.status_area is None else ay + ah
    fits = status.x + status.w <= ax + aw - margin and status.y + status.h <= status_end - margin
    under = status.y + status.h + margin
    if layout.split_summary:
        summary = _box("summary", _wrapped(layout.split_summary, font, aw - 2 * margin), font,
                       ax + margin, under)
        boxes.append(summary)
        fits = fits and summary.y + summary.h <= ay + ah - margin
    pages = 0
    if layout.help:
        columns = max(1, min(MAX_HELP_COLUMNS, (w - margin) // (round(HELP_COLUMN_PX * scale)
                                                                 + margin)))
        help_boxes, pages = _help_boxes(tuple(layout.help), font, margin, under, top - margin,
                                        w - margin, columns, layout.help_page)
        fits = fits and help_boxes[-1].y + help_boxes[-1].h <= top - margin if help_boxes else fits
        boxes += help_boxes
    fits = fits and all(b.inside(size) for b in boxes)
    return Placement(boxes, bar, fits, pages)


CORNERS = ("top-left", "bottom-left", "top-right", "bottom-right")
CORNER_GAIN = 0.05  # of the panel's area: the least gain that moves it from its last corner


def clear_corner(placement: Placement, size: tuple[int, int], margin: int,
                 scene_rects: list[Rect], last: str = "top-left") -> tuple[Placement, str]:
    """A placement whose only box is the status, moved to the window corner where it
    covers least of `scene_rects` (x, y down, w, h: the objects on screen), staying in
    `last` unless another corner uncovers CORNER_GAIN of its area more; the corner."""
    if [b.name for b in placement.boxes] != ["status"] or not placement.fits:
        return placement, last
    box = placement.boxes[0]
    w, h = size

    def moved(corner: str) -> Box:
        x = margin if corner.endswith("left") else w - margin - box.w
        y = margin if corner.startswith("top") else h - margin - box.h
        return dataclasses.replace(box, x=max(x, 0), y=max(y, 0))

    def covered(b: Box) -> int:
        return sum(max(0, min(b.x + b.w, x + rw) - max(b.x, x)) *
                   max(0, min(b.y + b.h, y + rh) - max(b.y, y)) for x, y, rw, rh in scene_rects)

    best = min(CORNERS, key=lambda c: covered(moved(c)))
    if covered(moved(last)) - covered(moved(best)) <= CORNER_GAIN * box.area:
        best = last if last in CORNERS else best
    return dataclasses.replace(placement, boxes=[moved(best)]), best


def _area(rect: Rect | None, size: tuple[int, int]) -> Rect:
    """A GL rect (from the bottom) as x, y from the top, width, height; None: the window."""
    if rect is None:
        return 0, 0, *size
    x, y, rw, rh = rect
    return x, size[1] - (y + rh), rw, rh


def _box(name: str, lines: list[str], font: int, x: int, y: int) -> Box:
    bw, bh = panel_size(lines, font)
    return Box(name, tuple(lines), font, x, y, bw, bh)


def _compact_box(lines: list[str], font: int, x: int, y: int, room: int,
                 size: tuple[int, int]) -> Box:
    """The lines cut (never wrapped) to the width that keeps the box within COMPACT_SHARE
    of the window's area (in a small window, COMPACT_WIDTH of its width), within `room`."""
    _, bh = panel_size(lines, font)
    cap = min(room, max(int(COMPACT_SHARE * size[0] * size[1] / max(bh, 1)),
                        int(COMPACT_WIDTH * size[0])))
    return _box("status", [ellipsize(line, font, cap) for line in lines], font, x, y)


def _wrapped(lines: list[str], font: int, width: int) -> list[str]:
    return [piece for line in lines for piece in wrap(line, font, width)]


def _labels(layout: HudLayout, size: tuple[int, int], font: int, margin: int) -> list[Box]:
    """Split-view labels, top-left of their panels, cut to the panel's width."""
    boxes = []
    for i, (text, rect) in enumerate(layout.labels):
        px, py, pw, _ph = _area(rect, size)
        boxes.append(_box(f"label{i}", [ellipsize(text, font, pw - 2 * margin)], font,
                          px + margin, py + margin))
    return boxes


def _bottom_boxes(layout: HudLayout, size: tuple[int, int], font: int, scale: float,
                  margin: int) -> tuple[list[Box], Rect | None]:
    """The legend's bar and text bottom-right; a notice in the middle of the window."""
    w, h = size
    boxes, bar = [], None
    if layout.legend_text is not None:
        bw = min(round(LEGEND_BAR[0] * scale), w - 2 * margin)
        bh = round(LEGEND_BAR[1] * scale)
        bar = (w - margin - bw, h - margin - bh, bw, bh)
        lines = _wrapped([layout.legend_text], font, w - 2 * margin)
        tw, th = panel_size(lines, font)
        boxes.append(_box("legend", lines, font, w - margin - tw, bar[1] - 2 - th))
    if layout.notice is not None:
        lines = _wrapped([layout.notice], font, max(int(NOTICE_SHARE * w), 1))
        tw, th = panel_size(lines, font)
        boxes.append(_box("notice", lines, font, (w - tw) // 2, (h - th) // 2))
    return boxes, bar


def _help_boxes(rows: tuple[str, ...], font: int, gap: int, top: int, bottom: int, right: int,
                max_columns: int, page: int) -> tuple[list[Box], int]:
    """The key list under a title line, in the fewest columns (up to `max_columns`) that
    hold it between `top` and `bottom`, else in pages of `max_columns` columns; the boxes
    of page `page` (1-based, wrapping) and the number of pages."""
    per_column = max((bottom - top - 2 * padding(font)) // line_height(font) - 1, 1)
    for n in range(1, max_columns + 1):
        chunks = _balanced(rows, font, _column_width(right, gap, n), n)
        if max(len(c) for c in chunks) <= per_column:
            return _page_boxes(chunks, font, gap, top, right, 1, 1), 1
    columns = _dealt(rows, font, _column_width(right, gap, max_columns), per_column)
    pages = -(-len(columns) // max_columns)
    k = (page - 1) % pages
    chunk = columns[k * max_columns:(k + 1) * max_columns]
    return _page_boxes(chunk, font, gap, top, right, k + 1, pages), pages


def _column_width(right: int, gap: int, n: int) -> int:
    return (right - gap - gap * (n - 1)) // n


def _page_boxes(chunks: list[list[str]], font: int, gap: int, top: int, right: int,
                page: int, pages: int) -> list[Box]:
    """Columns side by side, right-aligned at `right`, the first under a title line."""
    title = "keys   H / F1: hide" if pages == 1 else f"keys, page {page} of {pages}   H / F1: " + (
        "next page" if page < pages else "hide")
    chunks = [[title, *chunks[0]], *chunks[1:]]
    sizes = [panel_size(c, font) for c in chunks]
    x = right - (sum(s[0] for s in sizes) + gap * (len(chunks) - 1))
    boxes = []
    for i, (chunk, (cw, _)) in enumerate(zip(chunks, sizes, strict=True)):
        boxes.append(_box(f"help{i}", chunk, font, x, top))
        x += cw + gap
    return boxes


@functools.lru_cache(maxsize=256)  # the key list is fixed: per font and column width
def _table_entries(rows: tuple[str, ...], font: int, width: int) -> tuple[tuple[str, ...], ...]:
    """"keys<TAB>what" rows as entries of lines, `what` wrapped so a line fits `width`."""
    keys_w = max((cell_width(row.split("\t")[0], font) for row in rows if "\t" in row),
                 default=0)
    room = width - keys_w - font  # the table's gap between its columns is one font size
    entries = []
    for row in rows:
        if "\t" not in row:
            entries.append((row,))
            continue
        keys, what = row.split("\t", 1)
        pieces = wrap(what, font, room)
        entries.append((f"{keys}\t{pieces[0]}", *[f"\t{p}" for p in pieces[1:]]))
    return tuple(entries)


def _balanced(rows: tuple[str, ...], font: int, width: int, n: int) -> list[list[str]]:
    """Entries dealt into at most `n` columns of nearly equal rows, never split; a column
    does not start with a blank line."""
    entries = _table_entries(rows, font, width)
    per = -(-sum(len(e) for e in entries) // n)
    chunks: list[list[str]] = [[]]
    for entry in entries:
        if len(chunks[-1]) + len(entry) > per and chunks[-1] and len(chunks) < n:
            chunks.append([])
        if entry == ("",) and not chunks[-1]:
            continue
        chunks[-1].extend(entry)
    return chunks


def _dealt(rows: tuple[str, ...], font: int, width: int, per_column: int) -> list[list[str]]:
    """Entries in columns of at most `per_column` lines, in order, never split (an entry
    longer than a column gets one of its own)."""
    columns: list[list[str]] = [[]]
    for entry in _table_entries(rows, font, width):
        if columns[-1] and len(columns[-1]) + len(entry) > per_column:
            columns.append([])
        if entry == ("",) and not columns[-1]:
            continue
        columns[-1].extend(entry)
    return columns
