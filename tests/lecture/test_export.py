"""`shadelab export SCENE --html OUT`: one scene or mesh file's live view in WebGL2, in headless
Chromium: it draws what the renderer draws, its modes switch, its numbers name the three modes;
an existing OUT is never replaced without --force."""

import numpy as np
import pytest

from app.render.renderer import Renderer
from app.render.request import COVERAGE, DrawRequest
from app.scene.parse import load_scene_or_mesh
from tests.support.browser import Browser
from tests.support.cli import REPO, shadelab

pytestmark = pytest.mark.slow  # a subprocess of the command and a browser

SIZE = (320, 240)  # at 160x120 many of the bunny's 16k faces are smaller than a pixel
MESH = REPO / "assets" / "meshes" / "bunny.ply"


def near(shown: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """Pixels within 2 levels of the expected colour at themselves or at a 3x3 neighbour."""
    best = np.full(shown.shape[:2], 255)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            moved = np.roll(np.roll(expected, dy, 0), dx, 1).astype(int)
            best = np.minimum(best, np.abs(shown.astype(int) - moved).max(axis=-1))
    return best <= 2


def test_a_mesh_files_page_draws_the_renderers_image_and_switches_modes(tmp_path, gl_ctx):
    out = tmp_path / "bunny.html"
    r = shadelab("export", str(MESH), "--html", str(out), "--size", f"{SIZE[0]}x{SIZE[1]}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(out)
    renderer = Renderer(gl_ctx)
    try:
        renderer.load(load_scene_or_mesh(MESH, None, SIZE))
        expected = {m: renderer.render(DrawRequest(m, SIZE, outputs={COVERAGE}))
                    for m in ("flat", "gouraud", "phong")}
    finally:
        renderer.release()
    with Browser(tmp_path / "profile") as b:
        b.open(out.as_uri())
        assert b.evaluate("document.querySelector('canvas').dataset.drawn") == "1"
        for mode, want in expected.items():
            b.evaluate(f"document.querySelector('button[data-mode=\"{mode}\"]').click()")
            shown = b.canvas("canvas")
            close = np.abs(shown.astype(int) - want.color.astype(int)).max(axis=-1) <= 2
            # flat on 16k small faces: SwiftShader and llvmpipe give a pixel centre on an edge to
            # different faces (1 % of pixels at 320x240); each such pixel has a neighbour's colour
            assert close[want.covered].mean() >= (0.98 if mode == "flat" else 0.99), mode
            assert near(shown, want.color)[want.covered].mean() >= 0.999, mode
        text = b.evaluate("document.body.innerText")
    for mode in ("flat", "gouraud", "phong"):
        assert f"{mode}: lighting evaluations per frame" in text
        assert f"{mode}: error against the reference" in text


def test_an_existing_page_is_refused_without_force(tmp_path):
    out = tmp_path / "page.html"
    out.write_text("mine")
    scene = REPO / "assets" / "scenes" / "default.toml"
    r = shadelab("export", str(scene), "--html", str(out), "--size", "32x24", cwd=tmp_path)
    assert r.returncode == 2 and out.read_text() == "mine"
    assert r.stderr.strip() == f"shadelab: error: {out}: already exists (use --force to overwrite)"
    r = shadelab("export", str(scene), "--html", str(out), "--size", "32x24", "--force", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith("<!DOCTYPE html>") and "<canvas" in out.read_text()
    r = shadelab("export", str(tmp_path / "missing.obj"), "--html", str(tmp_path / "x.html"), cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "missing.obj" in r.stderr
    assert not (tmp_path / "x.html").exists()
