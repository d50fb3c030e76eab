"""The viewer under hostile input (issue 25): windows past the driver's and the memory's
limits, shader include bombs, dropped and reloaded files that would never end or do not
parse, loads that do not finish, and the script option's file.

Headless window (app/platforms/headless_window.py) wherever it shows the behaviour; one
Xvfb test for what only a real window does (sizing itself back, `--size` past the screen).
Every refusal keeps the last good scene or program drawing, with one line in the HUD.
"""

import json
import os
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from app.errors import ShadelabError
from app.render.shader_source import MAX_EXPANDED_BYTES, MAX_INCLUDE_DEPTH
from app.viewer.options import ViewerOptions
from app.viewer.scene_source import SceneSource
from app.viewer.script import MAX_COMMANDS, read_script
from app.viewer.view_size import VIEW_BYTES_PER_PIXEL, driver_max, fit_view, view_bytes
from tests.support.cli import REPO, shadelab
from tests.support.hostile import assert_one_line_error
from tests.support.viewer import HeadlessViewer, Viewer, XServer, write_scene

SIZE = (160, 120)
MIB = 1 << 20
TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


@pytest.fixture
def open_viewer(gl_headless, tmp_path: Path):
    """Headless viewers on the low-poly sphere (SIZE); closed after the test."""
    viewers: list[HeadlessViewer] = []
    shots = tmp_path / "shots"
    shots.mkdir()

    def start(scene: Path | None = None, **options) -> HeadlessViewer:
        options = ViewerOptions(**{"screenshot_dir": shots, "vsync": False, "poll_interval": 0.05,
                                   **options})
        viewers.append(HeadlessViewer(gl_headless, scene or write_scene(tmp_path), SIZE, options))
        viewers[-1].frame()
        return viewers[-1]

    yield start
    for v in viewers:
        v.close()


def red_hud_pixels(viewer: HeadlessViewer) -> int:
    """Pixels of the HUD's error colour (an error line is drawn red)."""
    _, hud = viewer.screenshot(hud=True)
    return int(((hud[..., 0] > 200) & (hud[..., 1] < 140) & (hud[..., 2] < 140)).sum())


# ---------------------------------------------------------------- sizes past the limits


def test_a_window_past_the_memory_limit_is_drawn_at_what_fits_with_a_note(open_viewer):
    viewer = open_viewer(max_memory=2 * MIB, samples=4)
    c = viewer.controller
    viewer.window.resize(640, 480)  # 4x multisampled: 17 MiB of targets, over 2 MiB
    assert viewer.frame()
    w, h = c.size
    assert c.window_size == (640, 480) and w < 640 and h < 480
    assert view_bytes((w, h), 4) <= 2 * MIB and abs(w / h - 640 / 480) < 0.02
    assert c.status.message.startswith(f"note: window 640x480: the view is drawn at {w}x{h}")
    assert "memory limit" in c.status.message
    _, image = viewer.screenshot()
    assert image.shape == (h, w, 3) and len(np.unique(image.reshape(-1, 3), axis=0)) > 10
    viewer.key("X")  # anti-aliasing off: fewer bytes a pixel, a larger view
    assert c.state.samples == 0 and c.size[0] * c.size[1] > w * h
    assert view_bytes(c.size, 0) <= 2 * MIB


def test_the_drivers_and_the_screens_largest_bound_the_view(gl_ctx):
    largest = driver_max(gl_ctx.info)  # llvmpipe: 16384 x 16384
    assert fit_view((2 * largest[0], 10), largest, 0, None) == \
        ((largest[0], 5), f"the most this driver and screen draw is {largest[0]}x{largest[1]}")
    assert fit_view((300, 200), largest, 4, None) == ((300, 200), "")
    screen = fit_view((4000, 2000), (1280, 1024), 0, 1280 * 640 * VIEW_BYTES_PER_PIXEL)
    assert screen == ((1280, 640), "the most this driver and screen draw is 1280x1024")
    (w, h), why = fit_view((4000, 2000), (1280, 1024), 0, 1000 * 500 * VIEW_BYTES_PER_PIXEL)
    assert view_bytes((w, h), 0) <= 1000 * 500 * VIEW_BYTES_PER_PIXEL and w > 990 and h > 495
    assert why.startswith("4000x2000 needs 190.7 MiB") and "memory limit" in why


@pytest.mark.window
def test_a_real_window_past_the_screen_is_sized_back_and_says_so(tmp_path):
    x = XServer()  # 1280x1024
    try:
        viewer = Viewer(x, ["view", str(write_scene(tmp_path)), "--size", "16384x16384",
                            "--no-vsync", "--screenshot-dir", str(tmp_path)], cwd=tmp_path)
        try:
            assert viewer.ready.startswith("ready 1280x1024 ")
            assert any("16384x16384 is larger than the screen (1280x1024): the window is "
                       "1280x1024" in line for line in viewer.stdout)
            viewer.x.xdotool("windowsize", viewer.window, "16384", "16384")  # no WM limits it
            # drawn within the screen, its shape kept, until the window is sized back
            viewer.wait_line("note: window 16384x16384: the view is drawn at 1024x1024")
            deadline = time.monotonic() + 60  # generous: the X server sizes it back at once
            while "Geometry: 1280x1024" not in x.xdotool("getwindowgeometry", viewer.window):
                assert time.monotonic() < deadline, "the window was not sized back"
                time.sleep(0.1)
            assert viewer.screenshot()[1].shape == (1024, 1280, 3)  # the key follows the resize
            viewer.key("q")
            assert viewer.wait_exit() == 0
            assert not any("Traceback" in line for line in viewer.stderr)
        finally:
            viewer.close()
    finally:
        x.stop()


# ---------------------------------------------------------------- shader include bombs


def bomb(folder: Path, depth: int, width: int, leaf: str = "// leaf\n") -> None:
    """bomb0.glsl includes bomb1.glsl `width` times, ... down to bomb{depth}: width**depth."""
    for i in range(depth):
        (folder / f"bomb{i}.glsl").write_text(f'#include "bomb{i + 1}.glsl"\n' * width)
    (folder / f"bomb{depth}.glsl").write_text(leaf)


def test_shader_include_bombs_and_cycles_are_one_hud_line_and_keep_the_last_program(
        open_viewer, tmp_path):
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    viewer = open_viewer(shader_dir=shaders)
    _, good = viewer.screenshot()
    phong = shaders / "phong.frag"
    head, rest = phong.read_text().split("\n", 1)
    cases = [(lambda: bomb(shaders, MAX_INCLUDE_DEPTH + 8, 2), f"deeper than {MAX_INCLUDE_DEPTH}"),
             (lambda: bomb(shaders, 8, 8, "// " + "x" * 200 + "\n"),  # 8**8 leaves
              f"over {MAX_EXPANDED_BYTES // MIB} MiB"),
             (lambda: (shaders / "bomb0.glsl").write_text('#include "./bomb0.glsl"\n'), "cycle")]
    phong.write_text(f'{head}\n#include "bomb0.glsl"\n{rest}')
    for make, words in cases:  # written between frames: each reload sees one whole case
        make()
        error = viewer.wait_line("shader error: ")
        assert words in error and "\n" not in error
        _, still = viewer.screenshot()
        assert (still == good).all()  # the last good program keeps drawing
        assert red_hud_pixels(viewer) > 30  # the one-line error in the HUD


# ---------------------------------------------------------------- files that never end


def gltf_with_buffer(folder: Path, buffer: str) -> Path:
    doc = {"asset": {"version": "2.0"}, "buffers": [{"uri": buffer, "byteLength": 36}],
           "bufferViews": [{"buffer": 0, "byteLength": 36}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0}
    path = folder / "fifo.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_dropped_files_naming_fifos_or_with_2d_vertices_are_one_hud_line(open_viewer, tmp_path,
                                                                         capfd):
    os.mkfifo(tmp_path / "m.mtl")
    os.mkfifo(tmp_path / "b.bin")
    (tmp_path / "mtl.obj").write_text("mtllib m.mtl\n" + TRIANGLE)
    (tmp_path / "flat.obj").write_text("v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n")
    viewer = open_viewer()
    _, good = viewer.screenshot()
    capfd.readouterr()
    for path, words in [(tmp_path / "mtl.obj", "refers to m.mtl: not a regular file (a FIFO)"),
                        (gltf_with_buffer(tmp_path, "b.bin"), "b.bin: not a regular file (a FIFO)"),
                        (tmp_path / "flat.obj", "vertex 0: 2 numbers on its `v` line, not 3")]:
        viewer.window.drop(path)
        viewer.settle()  # bounded: a FIFO is refused before it is opened
        message = viewer.controller.status.message
        assert message.startswith(f"error: cannot load {path.name}: ") and words in message
        assert (viewer.screenshot()[1] == good).all()  # the last good scene
        assert red_hud_pixels(viewer) > 30
        err = capfd.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0] and "Traceback" not in err[0]


@pytest.mark.parametrize("fifo", ["m.mtl", "tri.obj"])
def test_a_reloaded_scene_whose_mesh_or_its_mtllib_is_a_fifo_is_a_hud_error(open_viewer,
                                                                            tmp_path, fifo):
    scene = write_scene(tmp_path)
    viewer = open_viewer(scene)
    _, good = viewer.screenshot()
    if fifo == "m.mtl":
        (tmp_path / "tri.obj").write_text("mtllib m.mtl\n" + TRIANGLE)
    os.mkfifo(tmp_path / fifo)
    scene.write_text(scene.read_text().replace('mesh = "sphere"\nsegments = 10\nrings = 6',
                                               'mesh = "tri.obj"'))
    error = viewer.wait_line("scene error: ")
    assert f"{fifo}: not a regular file (a FIFO)" in error
    assert fifo in viewer.controller.status.scene_error
    assert (viewer.screenshot()[1] == good).all() and red_hud_pixels(viewer) > 30


def test_a_load_that_does_not_finish_is_abandoned_while_the_window_draws(open_viewer, tmp_path,
                                                                         monkeypatch):
    """A parse that never returns (a stalled network folder has no other stand-in): the
    window keeps drawing the last good scene and the load is abandoned past its bound."""
    viewer = open_viewer(load_timeout=1.0)
    _, good = viewer.screenshot()
    stalled = threading.Event()
    monkeypatch.setattr(SceneSource, "load", lambda self: stalled.wait(120) and None)
    try:
        viewer.window.drop(tmp_path / "slow.obj")
        assert viewer.controller.status.message == "loading slow.obj ..."
        for _ in range(10):  # 0.5 s of the window's clock: drawing, still loading
            assert viewer.frame(dt=0.05)
        assert viewer.controller.loading is not None
        assert (viewer.screenshot()[1] == good).all()
        line = viewer.wait_line("load error: ", frames=40)
        assert "slow.obj: not loaded within 1 s: abandoned" in line
        assert viewer.controller.loading is None
        assert viewer.controller.status.message.startswith("error: cannot load slow.obj")
        assert (viewer.screenshot()[1] == good).all()
    finally:
        stalled.set()


# ---------------------------------------------------------------- the script option


@pytest.mark.slow  # a subprocess of the real command, as the hostile suites' cases
def test_a_script_that_is_a_fifo_is_one_line_before_any_window(tmp_path):
    os.mkfifo(tmp_path / "script.txt")
    r = shadelab("view", "--script", "script.txt", cwd=tmp_path)  # watched for a hang
    assert_one_line_error(r, "script.txt: not a regular file (a FIFO)")


@pytest.mark.parametrize(("text", "words"), [
    (None, "/dev/zero: not a regular file (a device)"),
    ("resize 10xfoo\n", "line 1: resize expects WxH such as 800x600, got '10xfoo'"),
    ("frame\nresize 99999x2\n", "line 2: resize's sides must be in 1..16384 (or 0x0)"),
    ("key NOPE\n", "line 1: unknown key 'NOPE'"),
    ("key\n", "line 1: key takes 1 argument, got 0"),
    ("jump 3\n", "line 1: unknown command 'jump'"),
    ("drag up 1 2\n", "drag's button must be one of left, right, middle"),
    ("scroll nan\n", "scroll's distance: must be in"),
    (f"repeat {MAX_COMMANDS} key M; key F\n", f"over {MAX_COMMANDS:,} commands"),
    ("repeat x key M\n", "repeat's count: expected an integer, got 'x'"),
    ("frame 1\n\xff\n", "not UTF-8 text"),
])
def test_script_files_get_the_input_rules(tmp_path, text, words):
    path = Path("/dev/zero")
    if text is not None:
        path = tmp_path / "s.txt"
        path.write_bytes(text.encode("latin-1"))
    with pytest.raises(ShadelabError) as info:
        read_script(path)
    assert words in str(info.value) and "\n" not in str(info.value)
    assert str(info.value).startswith(str(path))


def test_a_good_script_reads_as_its_commands(tmp_path):
    path = tmp_path / "s.txt"
    path.write_text("# soak\nrepeat 2 key shift+S; frame 3\nresize 0x0\ndrag left 1.5 -2\nquit\n")
    assert read_script(path) == [["key", "shift+S"], ["frame", "3"], ["key", "shift+S"],
                                 ["frame", "3"], ["resize", "0x0"], ["drag", "left", "1.5", "-2"],
                                 ["quit"]]
