"""Anti-aliased pictures by default, single-sampled measurements (issue 24).

A picture (`render`, the API, the viewer) is multisampled unless a scene says
`samples = 0`; every measurement — the benchmarks' scenes, auto's timings, the bench
viewer, the oracle tests that set `samples` themselves — draws one sample per pixel and
says so. Oracle: the analytic area a disc covers in each pixel of its silhouette.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from app.adaptive.timing import single_sampled
from app.bench import auto_bench, matrix, variants
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.contract import DEFAULT_SAMPLES, RenderSettings
from app.scene.parse import parse_scene
from tests.support.cli import shadelab

SIZE = (64, 64)


def disc_scene(samples: int | None):
    """A white disc (emission only, no lights reach it) facing a far camera: its pixels are
    white where covered, black elsewhere, and in between only by coverage."""
    render = {"size": list(SIZE), "background": [0.0, 0.0, 0.0]}
    if samples is not None:
        render["samples"] = samples
    return parse_scene({
        "camera": {"eye": [0.0, 0.0, 100.0], "target": [0.0, 0.0, 0.0], "fov_y": 2.0,
                   "near": 90.0, "far": 110.0},
        "render": render,
        "light": [{"type": "directional", "direction": [0.0, 0.0, 1.0], "diffuse": [0.0] * 3,
                   "specular": [0.0] * 3}],
        "object": [{"mesh": "cylinder", "segments": 256, "scale": [1.0, 0.01, 1.0],
                    "rotate": [90.0, 0.0, 0.0],
                    "material": {"ambient": [0.0] * 3, "diffuse": [0.0] * 3,
                                 "specular": [0.0] * 3, "emission": [1.0] * 3}}]})


def coverage(size: tuple[int, int], radius_px: float, k: int = 16) -> np.ndarray:
    """The share of each pixel inside a centred circle, by k x k point sampling."""
    w, h = size
    offsets = (np.arange(k) + 0.5) / k
    xs = (np.arange(w)[:, None] + offsets[None, :]).ravel() - w / 2
    ys = (np.arange(h)[:, None] + offsets[None, :]).ravel() - h / 2
    inside = (xs[None, :] ** 2 + ys[:, None] ** 2) <= radius_px ** 2
    return inside.reshape(h, k, w, k).mean(axis=(1, 3))


def test_pictures_are_multisampled_by_default(gl_ctx):
    assert RenderSettings().samples == DEFAULT_SAMPLES == 4 <= gl_ctx.max_samples
    assert disc_scene(None).render.samples == DEFAULT_SAMPLES


def test_the_default_picture_follows_the_discs_coverage_and_one_sample_does_not(gl_ctx):
    renderer = Renderer(gl_ctx)
    try:
        images = {}
        for samples in (None, 0):
            renderer.load(disc_scene(samples))
            images[samples] = renderer.render(DrawRequest()).color[..., 0].astype(float) / 255
    finally:
        renderer.release()
    # the cylinder's radius 1 at distance 100 under a 2-degree field of view
    radius_px = 1.0 / (100.0 * math.tan(math.radians(1.0))) * SIZE[1] / 2
    truth = coverage(SIZE, radius_px)
    edge = (truth > 0.02) & (truth < 0.98)
    assert edge.sum() > 50
    assert set(np.unique(images[0])) <= {0.0, 1.0}  # one sample: in or out
    assert len(np.unique(np.round(images[None][edge] * 4))) >= 4  # quarters of coverage
    errors = {s: float(np.abs(img - truth)[edge].mean()) for s, img in images.items()}
    assert errors[None] < 0.15 < errors[0], errors  # 4 samples halve the silhouette's error


def test_every_benchmark_scene_is_single_sampled(mesh_dir):
    assert matrix.bench_scene(8, 64.0).render.samples == 0
    assert variants.bench_scene(1, 1000, (64, 48)).render.samples == 0
    assert auto_bench.auto_scene("sphere", 2.5, 8.0, mesh_dir).render.samples == 0
    assert auto_bench.auto_scene("bunny.ply", 0.0, 8.0, mesh_dir).render.samples == 0
    assert single_sampled(disc_scene(4)).render.samples == 0


def test_the_viewers_auto_quality_decides_single_sampled(gl_headless, tmp_path):
    from app.viewer.options import ViewerOptions
    from tests.support.viewer import HeadlessViewer

    v = HeadlessViewer(gl_headless, None, (80, 50), ViewerOptions(screenshot_dir=tmp_path))
    try:
        v.frame()
        c = v.controller
        assert c.state.samples == DEFAULT_SAMPLES == c.drawn_samples  # the view: anti-aliased
        v.key("A")
        v.frame(3)
        assert c.drawn_samples == 0 and c.auto.session.scene.render.samples == 0
        v.key("A", "D")  # the difference view compares single samples too
        assert c.drawn_samples == 0
        v.key("D", "X")  # X: the view's multisampling off, and on again
        assert c.drawn_samples == 0 and c.status.message == "anti-aliasing off (single sample)"
        v.key("X")
        assert c.drawn_samples == DEFAULT_SAMPLES
    finally:
        v.close()


def test_the_viewer_drops_multisampling_while_the_camera_moves(gl_headless, tmp_path):
    from app.viewer.auto import STILL_AFTER
    from app.viewer.options import ViewerOptions
    from tests.support.viewer import HeadlessViewer

    v = HeadlessViewer(gl_headless, None, (80, 50), ViewerOptions(screenshot_dir=tmp_path))
    try:
        v.frame()
        c = v.controller
        assert c.drawn_samples == DEFAULT_SAMPLES
        v.window.drag("left", 10, 0)
        v.frame()
        assert c.drawn_samples == 0  # orbiting: one sample per pixel
        v.frame(int(STILL_AFTER * 60) + 2)  # still for longer than STILL_AFTER
        assert c.drawn_samples == DEFAULT_SAMPLES
    finally:
        v.close()


@pytest.mark.slow
def test_render_mode_auto_says_what_it_measures_single_sampled(tmp_path: Path):
    scene = tmp_path / "ball.toml"
    scene.write_text('[render]\nsize = [48, 36]\n[[object]]\nmesh = "sphere"\n')
    done = shadelab("render", str(scene), "--mode", "auto", "--frame-budget", "1000",
                    "--out", "auto.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert ("auto: frame times measured single-sampled; errors and the picture 4x "
            "multisampling (render.samples)") in done.stdout.splitlines()
    sidecar = json.loads((tmp_path / "auto.json").read_text())
    assert sidecar["samples"] == {"timing": 0, "errors": 4, "picture": 4}
