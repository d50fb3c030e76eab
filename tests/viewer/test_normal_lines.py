"""The normals overlay draws a readable subset (issue 24): at most one line per screen cell,
each LENGTH_PX long where the normal lies in the image plane, only for what faces the eye.

Oracle: points on a plane at a known depth, their projection solved by hand.
"""

import math
from pathlib import Path

import numpy as np

from app.geometry.transforms import perspective
from app.viewer.normal_lines import LENGTH_PX, SPACING_PX, spaced_lines
from app.viewer.options import ViewerOptions
from tests.support.meshes import MESH_DIR
from tests.support.viewer import HeadlessViewer

SIZE = (320, 240)
DEPTH = 5.0


def pixels(points: np.ndarray) -> np.ndarray:
    """Eye-space points in pixels (x right, y up) for a 90-degree vertical field of view."""
    f = SIZE[1] / 2 / math.tan(math.radians(45.0))
    return np.stack([SIZE[0] / 2 + f * points[:, 0] / -points[:, 2],
                     SIZE[1] / 2 + f * points[:, 1] / -points[:, 2]], axis=1)


def test_one_line_a_cell_of_fixed_pixel_length_for_what_faces_the_eye():
    xs, ys = np.meshgrid(np.linspace(-6.0, 6.0, 300), np.linspace(-4.5, 4.5, 220))
    points = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, -DEPTH)], axis=1)
    normals = np.tile([1.0, 0.0, 0.0], (len(points), 1))  # in the image plane, pointing right
    lines = spaced_lines(points, normals, perspective(90.0, SIZE[0] / SIZE[1], 1.0, 10.0), SIZE)
    starts, ends = lines[0::2], lines[1::2]
    assert (starts[:, 0] < 0).all()  # only the left half faces the eye: n . (eye - p) > 0
    start_px, end_px = pixels(starts), pixels(ends)
    assert np.allclose(np.linalg.norm(end_px - start_px, axis=1), LENGTH_PX)
    cells = {tuple(c) for c in np.floor(start_px / SPACING_PX).astype(int)}
    assert len(cells) == len(starts)  # one line a cell at most
    left_cells = (SIZE[0] // 2 // SPACING_PX) * (SIZE[1] // SPACING_PX)
    assert 0.9 * left_cells <= len(starts) <= left_cells + SIZE[1] // SPACING_PX


def test_the_bunny_gets_a_few_hundred_lines_not_one_per_vertex(gl_headless, tmp_path: Path):
    v = HeadlessViewer(gl_headless, MESH_DIR / "bunny.ply", (640, 480),
                       ViewerOptions(screenshot_dir=tmp_path))
    try:
        v.key("N", "N", "N")  # vertex, face, both
        v.frame()
        counts = v.controller.composer.normal_lines.counts
        vertices = len(v.controller.renderer.meshes[0].positions)
        cells = (640 // SPACING_PX + 1) * (480 // SPACING_PX + 1)
        assert set(counts) == {"vertex", "face"}
        assert all(100 < n <= cells for n in counts.values()), counts
        assert max(counts.values()) < vertices / 10  # 8k vertices: about a sixteenth
    finally:
        v.close()
