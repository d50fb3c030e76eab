"""`shadelab view --lecture N` opens figure N's scene in the real viewer (Xvfb)."""

import numpy as np
import pytest

from app.lecture.registry import figure
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.parse import load_scene
from tests.support.viewer import Viewer, XServer

pytestmark = pytest.mark.window  # a real viewer window under Xvfb

SIZE = (160, 120)


def test_view_lecture_n_shows_that_figures_scene(gl_ctx, tmp_path):
    x = XServer()
    try:
        viewer = Viewer(x, ["view", "--lecture", "12", "--size", f"{SIZE[0]}x{SIZE[1]}",
                            "--no-vsync", "--screenshot-dir", str(tmp_path)], cwd=tmp_path)
        try:
            assert viewer.ready.startswith(f"ready {SIZE[0]}x{SIZE[1]}")
            _, shown = viewer.screenshot()
            viewer.key("Escape")
            assert viewer.wait_exit() == 0
        finally:
            viewer.close()
    finally:
        x.stop()
    renderer = Renderer(gl_ctx)
    try:
        renderer.load(load_scene(figure(12).scene_path()))
        expected = renderer.render(DrawRequest("phong", SIZE)).color
    finally:
        renderer.release()
    differs = np.abs(shown.astype(int) - expected.astype(int)).max(axis=-1) > 2
    assert differs.mean() < 0.005  # the window draws exactly figure 12's scene
