"""Light glyphs (issues 11, 24): a ring at each point or spot light's projected position, an
arrow at the edge for one outside the view, an arrow the way a directional light
travels that stops short of the model's silhouette; checked in the read-back pixels
against the analytic projection, and on real meshes against the drawn silhouette."""

import math
from pathlib import Path

import numpy as np
import pytest

from app.platforms.headless import HeadlessContext
from app.viewer.glyphs import ARROW_GAP, ARROW_HEAD, ARROW_LENGTH, SELECTED_COLOR
from app.viewer.options import ViewerOptions
from tests.support.meshes import MESH_DIR
from tests.support.viewer import HeadlessViewer

SIZE = (320, 240)
DISTANCE, FOV = 4.0, 40.0
SCENE = """\
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
fov_y = 40.0
[render]
background = [0.0, 0.0, 0.0]
[[light]]
type = "point"
position = [1.2, 0.6, 0.5]
[[light]]
type = "spot"
position = [-1.0, -0.5, 1.0]
direction = [1.0, 0.5, -1.0]
[[light]]
type = "point"
position = [10.0, 0.0, 0.0]
[[light]]
type = "directional"
direction = [0.0, -1.0, 0.0]
[[object]]
mesh = "sphere"
scale = [0.5, 0.5, 0.5]
"""


def pixel(p) -> tuple[float, float]:
    """Where a world point lands for the camera at (0, 0, 4) looking at the origin, y down."""
    x, y, z = p
    f = SIZE[1] / 2 / math.tan(math.radians(FOV) / 2)
    return SIZE[0] / 2 + f * x / (DISTANCE - z), SIZE[1] / 2 - f * y / (DISTANCE - z)


@pytest.fixture
def viewer(gl_headless: HeadlessContext, tmp_path: Path):
    scene = tmp_path / "lights.toml"
    scene.write_text(SCENE)
    v = HeadlessViewer(gl_headless, scene, SIZE, ViewerOptions(screenshot_dir=tmp_path))
    v.frame()
    yield v
    v.close()


def selected_pixels(viewer: HeadlessViewer) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the selected light's glyph colour in a HUD screenshot."""
    _, image = viewer.screenshot(hud=True)
    target = np.array(SELECTED_COLOR[:3]) * 255
    ys, xs = np.nonzero((np.abs(image.astype(float) - target) <= 3).all(axis=2))
    assert len(xs) > 10, "no glyph of the selected light"
    return ys, xs


def test_a_ring_marks_each_point_and_spot_light_where_it_projects(viewer):
    for index, position in ((0, (1.2, 0.6, 0.5)), (1, (-1.0, -0.5, 1.0))):
        assert viewer.controller.state.light == index
        ys, xs = selected_pixels(viewer)
        x, y = pixel(position)
        assert xs.mean() + 0.5 == pytest.approx(x, abs=1.0)
        assert ys.mean() + 0.5 == pytest.approx(y, abs=1.0)
        assert xs.max() - xs.min() < 16 and ys.max() - ys.min() < 16  # a small mark
        viewer.key("L")


def test_the_glyph_follows_a_moved_light_and_goes_with_the_hud(viewer):
    viewer.key("RIGHT", "RIGHT", "UP")
    position = viewer.controller.scene.lights[0].position
    ys, xs = selected_pixels(viewer)
    x, y = pixel(position)
    assert (xs.mean() + 0.5, ys.mean() + 0.5) == (pytest.approx(x, abs=1.0),
                                                   pytest.approx(y, abs=1.0))
    viewer.key("U", "U")  # compact -> full -> off: no HUD, no glyphs
    _, image = viewer.screenshot(hud=True)
    assert not (np.abs(image.astype(float) - np.array(SELECTED_COLOR[:3]) * 255)
                <= 3).all(axis=2).any()


def test_lights_outside_the_view_and_directional_lights_get_arrows(viewer):
    viewer.key("L", "L")  # the point light far to the right: an arrow at the right edge
    ys, xs = selected_pixels(viewer)
    assert xs.min() > SIZE[0] - 50 and xs.max() < SIZE[0]
    assert ys.mean() + 0.5 == pytest.approx(SIZE[1] / 2, abs=4)
    viewer.key("L")  # straight down onto the sphere: a vertical arrow above it, outside it
    # the silhouette of the sphere (radius 0.5, 4 from the eye): its top edge on screen
    f = SIZE[1] / 2 / math.tan(math.radians(FOV) / 2)
    top = SIZE[1] / 2 - f * math.tan(math.asin(0.5 / DISTANCE))
    ys, xs = selected_pixels(viewer)
    # straight down, above the sphere (slid sideways off the HUD's box, along the sphere's top)
    assert xs.max() - xs.min() <= 2 * ARROW_HEAD and abs(xs.mean() + 0.5 - SIZE[0] / 2) < top / 2
    # the tip sits ARROW_GAP above the highest vertex, which lies on or inside the silhouette
    assert top - ARROW_GAP - 3 <= ys.max() + 0.5 <= top - ARROW_GAP + 1
    assert ys.max() - ys.min() + 1 == pytest.approx(ARROW_LENGTH, abs=1.5)


@pytest.mark.parametrize("mesh", ["bunny.ply", "Duck.glb", "teapot.stl"])
def test_arrows_of_a_mesh_files_lights_never_cross_its_silhouette(gl_headless, tmp_path, mesh):
    """At the default window, over the drawn model: every glyph pixel is background."""
    v = HeadlessViewer(gl_headless, MESH_DIR / mesh, (640, 480),
                       ViewerOptions(screenshot_dir=tmp_path, samples=0))
    try:
        v.frame()
        _, view = v.screenshot()
        _, shown = v.screenshot(hud=True)
        background = np.round(np.array(v.controller.scene.render.background) * 255)
        covered = (np.abs(view.astype(float) - background) > 3).any(axis=2)
        glyph = np.zeros(covered.shape, bool)
        for colour in ((0.9, 0.9, 0.9), SELECTED_COLOR[:3]):
            glyph |= (np.abs(shown.astype(float) - np.array(colour) * 255) <= 3).all(axis=2)
        for box in v.controller.hud.boxes:  # text, not glyphs
            glyph[box.y:box.y + box.h, box.x:box.x + box.w] = False
        assert glyph.sum() > 40, "no glyphs drawn"
        assert not (glyph & covered).any(), f"{(glyph & covered).sum()} glyph pixels on the model"
    finally:
        v.close()
