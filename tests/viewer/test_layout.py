"""The HUD fits its window (issue 11): at 640x480 and the default 800x500 every text box
(status, key list, split labels, legend) lies inside the window, apart from the others,
and is as large as the text drawn in it; the pixels agree.

The viewer draws the bundled default scene in a headless window; the boxes are
the ones the HUD drew (`Hud.boxes`), and the read-back images check that text
was drawn in each box and nothing outside them.
"""

import itertools
from pathlib import Path

import numpy as np
import pytest

from app.platforms.headless import HeadlessContext
from app.viewer import keymap
from app.viewer.glyphs import glyph_segments
from app.viewer.layout import Box
from app.viewer.options import ViewerOptions
from app.viewer.text import panel_size, render_text, wrap
from tests.support.viewer import HeadlessViewer

SIZES = [(640, 480), (800, 500)]
OVERLAYS = {"hud": [], "help": ["H"], "split": ["B"], "split+help": ["B", "H"],
            "difference": ["D"], "difference+help": ["D", "H"]}


@pytest.fixture(params=SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def viewer(request, gl_headless: HeadlessContext, tmp_path: Path):
    v = HeadlessViewer(gl_headless, None, request.param, ViewerOptions(screenshot_dir=tmp_path))
    v.frame()
    yield v
    v.close()


def box_mask(shape: tuple[int, ...], boxes: list[Box], bar) -> np.ndarray:
    mask = np.zeros(shape[:2], bool)
    for x, y, w, h in [(b.x, b.y, b.w, b.h) for b in boxes] + ([bar] if bar else []):
        mask[y:y + h, x:x + w] = True
    return mask


def glyph_mask(viewer: HeadlessViewer, shape: tuple[int, ...]) -> np.ndarray:
    """Around the light glyphs (tests/viewer/test_glyphs.py places them): drawn on top."""
    mask = np.zeros(shape[:2], bool)
    for (x, y, _w, h), glyphs in viewer.controller.composer.last_glyphs:
        top = shape[0] - (y + h)  # the view rect's top row in the image
        for glyph in glyphs:
            points = np.array([p for seg in glyph_segments(glyph) for p in seg])
            (x0, y0), (x1, y1) = points.min(axis=0), points.max(axis=0)
            mask[max(int(top + y0) - 2, 0):int(top + y1) + 3,
                 max(int(x + x0) - 2, 0):int(x + x1) + 3] = True
    return mask


def test_every_text_box_fits_the_window_and_no_two_overlap(viewer):
    for overlay, keys in OVERLAYS.items():
        viewer.window.keys(*keys)
        check_fit(viewer, overlay)
        viewer.window.keys(*keys)  # back to the plain view


def check_fit(viewer: HeadlessViewer, overlay: str) -> None:
    viewer.window.key("U")  # the view without the HUD, then with it
    viewer.frame()
    view = viewer.window.read()
    viewer.window.key("U")
    viewer.frame()
    shown = viewer.window.read()
    placement = viewer.controller.hud.placement
    boxes, bar = placement.boxes, placement.bar
    size = viewer.window.size
    assert placement.fits and boxes
    for box in boxes:
        assert box.inside(size), f"{overlay}: {box.name} {box} leaves the {size} window"
        assert (box.w, box.h) == render_text(list(box.lines), box.font_px).size  # not clipped
    for a, b in itertools.combinations(boxes, 2):
        assert not a.overlaps(b), f"{overlay}: {a.name} overlaps {b.name}"
    if "difference" in overlay:
        bx, by, bw, bh = bar
        assert 0 <= bx and bx + bw <= size[0] and 0 <= by and by + bh <= size[1]
        assert not any(Box("bar", (), 0, *bar).overlaps(b) for b in boxes)

    changed = np.abs(shown.astype(int) - view.astype(int)).max(axis=2)
    for box in boxes:  # text in every box: bright pixels the view did not have
        text = changed[box.y:box.y + box.h, box.x:box.x + box.w] > 60
        assert text.sum() > 20, f"{overlay}: no text in {box.name}"
    outside = ~box_mask(shown.shape, boxes, bar) & ~glyph_mask(viewer, shown.shape)
    assert (changed[outside] == 0).all(), f"{overlay}: the HUD drew outside its boxes"


def test_the_key_list_shows_every_key_and_mouse_gesture(viewer):
    viewer.key("H")
    help_text = "\n".join(line for b in viewer.controller.hud.boxes if b.name.startswith("help")
                          for line in b.lines)
    cells = [line.split("\t")[0] for line in help_text.splitlines()]
    for binding in keymap.KEYMAP:
        assert binding.label in cells, binding.label
    for gesture, _ in keymap.MOUSE_HELP:
        assert gesture in cells, gesture


@pytest.mark.parametrize("width", [120, 300, 640])
def test_wrapped_lines_fit_and_keep_every_word(width):
    line = ("program keys (specialised): flat/gouraud/phong 0d 1p 1s att spec 2-sided   "
            "saved /tmp/" + "x" * 80 + ".png")
    pieces = wrap(line, 13, width)
    for piece in pieces:
        assert panel_size([piece], 13)[0] <= width, piece
    assert "".join(p.strip() for p in pieces).replace(" ", "") == line.replace(" ", "")
    error = wrap("!" + line, 13, width)
    assert all(p.startswith("!") for p in error) and len(error) == len(pieces)
