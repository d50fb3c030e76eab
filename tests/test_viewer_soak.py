"""Soak: 1,000 mode switches and 100 resizes in one viewer session, no leaks.

The long run is played in-process with `--script` (real GLFW key path, real
window resizes, but no 1,000 xdotool round trips); a smaller sample goes
through real X input with xdotool. Both compare the debug counters taken
before and after: live GL objects as the driver reports them (glIs*), the
viewer's own GL object registry, program count and compile count, and the
process's resident memory.
"""

import json
from pathlib import Path

import pytest

from tests.viewer_harness import Viewer, XServer

MAX_RSS_GROWTH = 20 * 1024 * 1024
SIZE = "320x240"

# Every view, overlay and size path once before the first count, so objects
# created on first use (VAOs per program, offscreen targets, HUD textures)
# exist in both counts.
WARM_UP = """\
frame 2
key B; frame; key B; frame; key D; frame; key D; frame
key N; frame; key N; frame; key N; frame; key N; frame; key W; frame; key W; frame
key H; frame; key H; frame
repeat 3 key M; frame
resize 300x200; frame; resize 320x240; frame
"""

SOAK = WARM_UP + """\
stats before
# 1,000 mode switches, one frame each; one in ten in the split and one in the difference view
repeat 100 key M; frame; key M; frame; key M; frame; key M; frame; key M; frame; \
key M; frame; key M; frame; key M; frame; key B; key M; frame; key B; key D; key M; frame; key D
# 100 real resizes (half of them in the difference view, whose targets follow the size),
# and 25 minimise / restore cycles (a 0 x 0 framebuffer)
repeat 25 resize 300x200; frame; resize 0x0; frame; restore; resize 320x240; frame; \
key D; resize 256x192; frame; resize 320x240; frame; key D
stats after
quit
"""


def _stats(viewer: Viewer, label: str) -> dict:
    line = viewer.wait_line(f"stats {label}", timeout=240)
    return json.loads(line.split(" ", 2)[2])


def _assert_no_growth(before: dict, after: dict) -> None:
    assert after["gl"] == before["gl"], "live GL objects changed"
    assert after["registry"] == before["registry"], after["registry_kinds"]
    assert after["programs"] == before["programs"]
    assert after["compile_count"] == before["compile_count"]  # switching compiles nothing
    growth = after["rss_bytes"] - before["rss_bytes"]
    assert growth < MAX_RSS_GROWTH, f"resident memory grew by {growth / 2**20:.1f} MB"


@pytest.fixture(scope="module")
def xserver():
    x = XServer()
    yield x
    x.stop()


def test_soak_1000_mode_switches_and_100_resizes(xserver: XServer, tmp_path: Path):
    script = tmp_path / "soak.txt"
    script.write_text(SOAK)
    viewer = Viewer(xserver, ["view", "--size", SIZE, "--no-vsync", "--script", str(script),
                              "--screenshot-dir", str(tmp_path)], cwd=tmp_path)
    try:
        before, after = _stats(viewer, "before"), _stats(viewer, "after")
        assert viewer.wait_exit() == 0
    finally:
        viewer.close()
    assert sum(before["gl"].values()) > 10  # the probe sees the renderer's objects at all
    assert after["frames"] - before["frames"] >= 1000 + 75
    assert after["size"] == [320, 240]
    _assert_no_growth(before, after)


def test_soak_sample_through_real_x_input(xserver: XServer, tmp_path: Path):
    script = tmp_path / "warm.txt"
    script.write_text(WARM_UP + "stats warm\n")  # no quit: the window stays interactive
    viewer = Viewer(xserver, ["view", "--size", SIZE, "--no-vsync", "--script", str(script),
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
