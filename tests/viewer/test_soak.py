"""Soak: 1,000 mode switches and 100 resizes in one viewer session, no leaks.

The long run is played in a headless window (app/platforms/headless_window.py:
the viewer's own key and resize paths, no X server); a smaller sample goes
through a real window with real X input (xdotool). Both compare the debug
counters taken before and after: live GL objects as the driver reports them
(glIs*), the viewer's own GL object registry, program count and compile
count, and the process's resident memory.
"""

import json
from pathlib import Path

import pytest

from app.platforms.headless import HeadlessContext
from app.viewer.options import ViewerOptions
from tests.support.viewer import HeadlessViewer, Viewer, XServer

MAX_RSS_GROWTH = 20 * 1024 * 1024
SIZE = (320, 240)

# Every view, overlay and size path once before the first count, so objects
# created on first use (VAOs per program, offscreen targets, HUD textures)
# exist in both counts (a --script for the real window).
WARM_UP = """\
frame 2
key B; frame; key B; frame; key D; frame; key D; frame
key N; frame; key N; frame; key N; frame; key N; frame; key W; frame; key W; frame
key H; frame; key H; frame
repeat 3 key M; frame
resize 300x200; frame; resize 320x240; frame
"""


def _assert_no_growth(before: dict, after: dict) -> None:
    assert after["gl"] == before["gl"], "live GL objects changed"
    assert after["registry"] == before["registry"], after["registry_kinds"]
    assert after["programs"] == before["programs"]
    assert after["compile_count"] == before["compile_count"]  # switching compiles nothing
    growth = after["rss_bytes"] - before["rss_bytes"]
    assert growth < MAX_RSS_GROWTH, f"resident memory grew by {growth / 2**20:.1f} MB"


def _warm_up(v: HeadlessViewer) -> None:
    """WARM_UP, in the headless window."""
    v.frame(2)
    v.key("B", "B", "D", "D", "N", "N", "N", "N", "W", "W", "H", "H", "M", "M", "M")
    for size in ((300, 200), SIZE):
        v.window.resize(*size)
        v.frame()


def _mode_switches(v: HeadlessViewer) -> None:
    """1,000 mode switches, one frame each; one in ten in the split, one in the difference view."""
    window = v.window
    for _ in range(100):
        v.key(*["M"] * 8)
        window.keys("B", "M")
        v.frame()
        window.keys("B", "D", "M")
        v.frame()
        window.key("D")


def _resizes(v: HeadlessViewer) -> None:
    """100 resizes (half in the difference view, whose targets follow the size) and
    25 minimise / restore cycles (a 0 x 0 framebuffer)."""
    window = v.window
    for _ in range(25):
        window.resize(300, 200)
        v.frame()
        window.resize(0, 0)
        assert not v.frame()
        window.resize(300, 200)
        window.resize(*SIZE)
        v.frame()
        window.key("D")
        window.resize(256, 192)
        v.frame()
        window.resize(*SIZE)
        v.frame()
        window.key("D")


@pytest.mark.slow
def test_soak_1000_mode_switches_and_100_resizes(gl_headless: HeadlessContext, tmp_path: Path):
    v = HeadlessViewer(gl_headless, None, SIZE, ViewerOptions(screenshot_dir=tmp_path, vsync=False))
    try:
        _warm_up(v)
        before = v.stats()
        _mode_switches(v)
        _resizes(v)
        after = v.stats()
    finally:
        v.close()
    assert sum(before["gl"].values()) > 10  # the probe sees the renderer's objects at all
    assert after["frames"] - before["frames"] >= 1000 + 75
    assert after["size"] == list(SIZE)
    _assert_no_growth(before, after)


@pytest.fixture(scope="module")
def xserver():
    x = XServer()
    yield x
    x.stop()


def _stats(viewer: Viewer, label: str) -> dict:
    line = viewer.wait_line(f"stats {label}")
    return json.loads(line.split(" ", 2)[2])


@pytest.mark.window
def test_soak_sample_through_real_x_input(xserver: XServer, tmp_path: Path):
    script = tmp_path / "warm.txt"
    script.write_text(WARM_UP + "stats warm\n")  # no quit: the window stays interactive
    viewer = Viewer(xserver, ["view", "--size", "320x240", "--no-vsync", "--script", str(script),
                              "--screenshot-dir", str(tmp_path)], cwd=tmp_path)
    try:
        _stats(viewer, "warm")
        before = viewer.stats()
        for _ in range(3):
            viewer.key(*["m"] * 20, "b", "m", "b", "d", "m", "d")
        for w, h in [(300, 200), (320, 240)] * 5:
            viewer.resize(w, h)
            viewer.key("m")
        after = viewer.stats()
        viewer.key("Escape")
        assert viewer.wait_exit() == 0
    finally:
        viewer.close()
    assert after["frames"] > before["frames"] + 20
    _assert_no_growth(before, after)
