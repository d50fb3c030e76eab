"""Soak: 1,000 mode switches and 100 resizes in one viewer session, no leaks.

The long run is played in a headless window (app/platforms/headless_window.py:
the viewer's own key and resize paths, no X server); a smaller sample goes
through a real window with real X input (xdotool). Both compare the debug
counters taken before and after: live GL objects as the driver reports them
(glIs*), the viewer's own GL object registry, program count and compile
count; and the process's resident memory, sampled after each block of the run, as a
slope per frame (tests/support/memory.py: a total moves with the allocator).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from app.platforms.headless import HeadlessContext
from app.viewer.options import ViewerOptions
from tests.support.viewer import HeadlessViewer, Viewer, XServer

# Resident memory a frame may add, as the least-squares slope over the run's blocks: a
# leak of one texture a frame (320x240 RGBA, 300 KB) or of a program (tens of KB) is far
# above it; the allocator's steps, which a before/after total would count, are not a slope.
MAX_RSS_SLOPE = 4096
# The real window's sample is ~200 frames: too short for a slope (the allocator's steps,
# up to ~1 MB either way after a few resizes, read as 7 KB a frame), so its total is
# bounded instead: a texture leaked a frame would add 60 MB over it.
MAX_WINDOW_GROWTH = 8 * 1024 * 1024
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


def _assert_same_objects(before: dict, after: dict) -> None:
    """The GL object, registry, program and compile counters of two samples equal."""
    assert after["gl"] == before["gl"], "live GL objects changed"
    assert after["registry"] == before["registry"], after["registry_kinds"]
    assert after["programs"] == before["programs"]
    assert after["compile_count"] == before["compile_count"]  # switching compiles nothing


def _assert_no_growth(samples: list[dict]) -> None:
    """The counters of the first and last samples equal; resident memory's slope per frame
    over all of them under MAX_RSS_SLOPE."""
    _assert_same_objects(samples[0], samples[-1])
    frames = [s["frames"] for s in samples]
    slope = float(np.polyfit(frames, [s["rss_bytes"] for s in samples], 1)[0])
    assert slope < MAX_RSS_SLOPE, f"resident memory grows {slope:.0f} B a frame"


def _warm_up(v: HeadlessViewer) -> None:
    """WARM_UP, in the headless window."""
    v.frame(2)
    v.key("B", "B", "D", "D", "N", "N", "N", "N", "W", "W", "H", "H", "M", "M", "M")
    for size in ((300, 200), SIZE):
        v.window.resize(*size)
        v.frame()


def _mode_switches(v: HeadlessViewer, rounds: int = 100) -> None:
    """10 x `rounds` mode switches, one frame each; one in ten in the split, one in the
    difference view."""
    window = v.window
    for _ in range(rounds):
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
        samples = [v.stats()]
        for _ in range(10):  # 1,000 switches in ten blocks, a sample after each
            _mode_switches(v, rounds=10)
            samples.append(v.stats())
        _resizes(v)
        samples.append(v.stats())
    finally:
        v.close()
    before, after = samples[0], samples[-1]
    assert sum(before["gl"].values()) > 10  # the probe sees the renderer's objects at all
    assert after["frames"] - before["frames"] >= 1000 + 75
    assert after["size"] == list(SIZE)
    _assert_no_growth(samples)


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
        samples = [viewer.stats()]
        for _ in range(3):
            viewer.key(*["m"] * 20, "b", "m", "b", "d", "m", "d")
            samples.append(viewer.stats())
        for w, h in [(300, 200), (320, 240)] * 5:
            viewer.resize(w, h)
            viewer.key("m")
        samples.append(viewer.stats())
        before, after = samples[0], samples[-1]
        viewer.key("Escape")
        assert viewer.wait_exit() == 0
    finally:
        viewer.close()
    assert after["frames"] > before["frames"] + 20
    _assert_same_objects(before, after)
    growth = after["rss_bytes"] - before["rss_bytes"]
    assert growth < MAX_WINDOW_GROWTH, f"resident memory grew by {growth / 2**20:.1f} MB"
