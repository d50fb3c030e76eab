"""The HUD fits its window (issues 11, 24): at 640x480 and the default 800x500 every text
box (status, key list, split labels and summary, legend, notice) lies inside the window,
apart from the others, and is as large as the text drawn in it; the pixels agree. The
default (compact) HUD covers at most 8 % of the window; the key list keeps the HUD's
font and pages instead of shrinking.

The viewer draws the bundled default scene (or a mesh file) in a headless window; the
boxes are the ones the HUD drew (`Hud.boxes`), and the read-back images check that text
was drawn in each box and nothing outside them.
"""

import itertools
from pathlib import Path

import numpy as np
import pytest

from app.platforms.headless import HeadlessContext
from app.viewer import keymap
from app.viewer.glyphs import glyph_segments
from app.viewer.hud import BASE_FONT_PX
from app.viewer.layout import Box
from app.viewer.options import ViewerOptions
from app.viewer.text import panel_size, render_text, wrap
from tests.support.meshes import MESH_DIR
from tests.support.viewer import HeadlessViewer

SIZES = [(640, 480), (800, 500)]
OVERLAYS = {"hud": [], "full": ["U"], "help": ["H"], "help page 2": ["H", "H"],
            "split": ["B"], "split+full": ["B", "U"], "split+help": ["B", "H"],
            "difference": ["D"], "difference+full": ["D", "U"], "difference+help": ["D", "H"],
            "difference gouraud": ["D", "2"]}
UNDO = {"H": [], "U": ["U", "U"], "2": ["3"]}  # what takes each key back (H: state reset)
HUD_SHARE = 0.08  # of the window: what the default HUD may cover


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
        for key in keys:
            viewer.key(key)
        check_fit(viewer, overlay)
        for key in reversed(keys):  # back to the plain view
            for undo in UNDO.get(key, [key]):
                viewer.key(undo)
        viewer.controller.state.help = 0


def check_fit(viewer: HeadlessViewer, overlay: str) -> None:
    state = viewer.controller.state
    level, state.hud = state.hud, "off"  # the view without the HUD, then with it
    viewer.frame()
    view = viewer.window.read()
    state.hud = level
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


def test_the_key_list_pages_show_every_key_once_in_the_huds_font(viewer):
    c, cells, pages = viewer.controller, [], None
    viewer.key("H")
    while c.state.help:
        boxes = [b for b in c.hud.boxes if b.name.startswith("help")]
        assert boxes and all(b.font_px == BASE_FONT_PX for b in boxes)  # never a smaller font
        assert c.hud.placement.fits
        pages = pages or c.hud.placement.help_pages
        title = boxes[0].lines[0]
        assert title.startswith("keys") and (pages == 1 or f"page {c.state.help} of {pages}" in title)
        cells += [line.split("\t")[0] for b in boxes for line in b.lines if "\t" in line]
        viewer.key("H")  # the next page; after the last, hidden
    assert len([x for x in cells if x]) == len(keymap.KEYMAP) + len(keymap.MOUSE_HELP)
    for binding in keymap.KEYMAP:
        assert cells.count(binding.label) == 1, binding.label
    for gesture, _ in keymap.MOUSE_HELP:
        assert cells.count(gesture) == 1, gesture
    if viewer.window.size == (640, 480):
        assert pages >= 2  # pages, not a smaller font
    assert BASE_FONT_PX >= MIN_FONT_PX and cap_height(BASE_FONT_PX) >= MIN_CAP_PX


MIN_FONT_PX, MIN_CAP_PX = 13, 9  # the key list's smallest font, and its capitals' ink height


def cap_height(font_px: int) -> int:
    """Rows of ink in an "H" drawn by the HUD at `font_px`."""
    image = np.asarray(render_text(["H"], font_px).convert("RGBA")).astype(int)
    ink = np.abs(image - image[0, 0]).max(axis=2) > 60
    rows = np.nonzero(ink.any(axis=1))[0]
    return int(rows.max() - rows.min() + 1)


def hud_share(v: HeadlessViewer) -> float:
    """The share of the window the HUD's text boxes cover."""
    w, h = v.window.size
    return sum(b.area for b in v.controller.hud.boxes) / (w * h)


@pytest.mark.parametrize("scene, size", [(None, (800, 500)), ("bunny.ply", (640, 480)),
                                         ("teapot.stl", (640, 480))],
                         ids=["bundled", "bunny", "teapot"])
def test_the_default_hud_covers_at_most_8_percent_of_the_default_window(
        gl_headless, tmp_path, scene, size):
    """At each scene's own default window, with its load note on the second line, after a
    key, a long screenshot path and with auto on: one box, at most HUD_SHARE of the window."""
    v = HeadlessViewer(gl_headless, MESH_DIR / scene if scene else None, size,
                       ViewerOptions(screenshot_dir=tmp_path / ("x" * 60)))
    try:
        v.frame()
        assert v.window.size == size
        shares = {"start": hud_share(v)}
        for key in ("RIGHT", "S", "A"):
            (tmp_path / ("x" * 60)).mkdir(exist_ok=True)
            v.key(key)
            v.frame(3)
            shares[key] = hud_share(v)
            assert [b.name for b in v.controller.hud.boxes] == ["status"], key
            assert len(v.controller.hud.boxes[0].lines) <= 2
        assert max(shares.values()) <= HUD_SHARE, shares
        v.key("U")  # the full panel is one key away, and much larger
        assert hud_share(v) > 2 * max(shares.values())
    finally:
        v.close()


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


def test_the_compact_huds_second_line_says_the_last_change_for_a_few_seconds(gl_headless, tmp_path):
    from app.viewer.status import MESSAGE_SECONDS

    v = HeadlessViewer(gl_headless, None, (800, 500), ViewerOptions(screenshot_dir=tmp_path))
    try:
        v.frame()
        v.key("RIGHT")
        status = v.controller.hud.boxes[0]
        assert status.lines[1] == "light 1 moved (spot)"
        v.frame(int(MESSAGE_SECONDS * 20) + 2, dt=0.05)
        assert len(v.controller.hud.boxes[0].lines) == 1  # back to one line: the scene shows
        v.controller.status.message = "error: screenshot: the folder is gone"
        v.frame(int(MESSAGE_SECONDS * 20) + 2, dt=0.05)
        assert v.controller.hud.boxes[0].lines[1].startswith("!error")  # errors stay
    finally:
        v.close()


def test_the_full_panel_goes_to_the_corner_the_objects_leave_free(gl_headless, tmp_path):
    """Issue 24: on the bundled scene at 800x500 the objects stand in the middle of the
    view; the full panel, top-left before, moves under them and covers none of them (the
    floor, a backdrop, does not count); back to compact, the HUD is top-left again."""
    from app.viewer.compose import object_boxes

    v = HeadlessViewer(gl_headless, None, (800, 500), ViewerOptions(screenshot_dir=tmp_path))
    try:
        v.key("U")
        (panel,) = v.controller.hud.boxes
        assert v.controller.hud.placement.fits and panel.inside((800, 500))
        c = v.controller
        objects = object_boxes(c.orbit.camera, 800 / 500, c.composer.object_points)
        assert len(objects) == 3  # sphere, cube, torus: the plane is a backdrop
        for _x0, y0, _x1, y1 in objects:  # at most the edge rows of an object's box (3 %)
            top, bottom = (1 - y1) / 2 * 500, (1 - y0) / 2 * 500
            overlap = min(bottom, panel.y + panel.h) - max(top, panel.y)
            assert overlap <= 0.03 * (bottom - top), (panel, top, bottom)
        assert panel.y > 250  # the bottom corner: the objects stood under the top-left one
        v.key("U", "U")
        assert [(b.x, b.y) for b in v.controller.hud.boxes] == [(8, 8)]
    finally:
        v.close()


def test_a_glyph_no_place_clears_of_the_full_panel_is_drawn_under_its_text(gl_headless, tmp_path):
    """On bunny.ply the directional light's arrow has no place off the full panel along the
    bunny's outline: it is drawn beneath the panel (dimmed by it), never over its text."""
    from app.viewer.glyphs import SELECTED_COLOR, meets

    v = HeadlessViewer(gl_headless, MESH_DIR / "bunny.ply", (640, 480),
                       ViewerOptions(screenshot_dir=tmp_path, samples=0))
    try:
        v.key("U")
        (panel,) = v.controller.hud.boxes
        (_, glyphs), = v.controller.composer.last_glyphs
        selected = glyphs[v.controller.state.light]
        assert meets(selected, ((panel.x, panel.y, panel.w, panel.h),))  # the case at hand
        _, shown = v.screenshot(hud=True)
        inside = shown[panel.y:panel.y + panel.h, panel.x:panel.x + panel.w].astype(float)
        exact = (np.abs(inside - np.array(SELECTED_COLOR[:3]) * 255) <= 3).all(axis=2)
        assert not exact.any(), f"{exact.sum()} glyph pixels over the panel"
        v.key("U", "U")  # compact: the arrow is clear of the HUD and drawn at full colour
        _, shown = v.screenshot(hud=True)
        assert ((np.abs(shown.astype(float) - np.array(SELECTED_COLOR[:3]) * 255) <= 3)
                .all(axis=2).sum() > 20)
    finally:
        v.close()
