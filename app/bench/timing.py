"""Whether a driver's GPU timer queries time its frames (the frame loop itself is
app/adaptive/timing.py, the one every benchmark times with).

GPU timer queries are recorded beside the wall time, but they are frame times
only on drivers that time the work: llvmpipe's GL_TIME_ELAPSED covers what it
does before the draw call returns (mostly vertex processing), not the
rasterisation done at finish(). `timer_verdict` decides which case a run is in.
"""

from __future__ import annotations

# Drivers whose timer queries do not cover rasterisation (all CPU rasterisers).
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swiftshader", "software rasterizer")
# On a real GPU a light frame's timer can be a small share of the wall time (the
# wall clock adds Python and driver overhead), but not next to nothing for a
# frame of a million fragments: under this share, the timer does not time the frame.
_TIMER_SHARE = 0.01


def timer_verdict(gl_renderer: str, wall_ms: float, timer_ms: float) -> tuple[bool, str]:
    """Whether timer queries measure frames here, and why; from the medians of a frame
    with many fragments (Phong at the largest size)."""
    name = gl_renderer.lower()
    for software in SOFTWARE_RENDERERS:
        if software in name:
            return False, (f"{gl_renderer} rasterises on the CPU at finish(); its timer query "
                           f"({timer_ms:.2f} ms against {wall_ms:.2f} ms of wall clock on a Phong "
                           f"frame at the largest size) covers only work done before the draw "
                           f"call returned")
    if timer_ms < _TIMER_SHARE * wall_ms:
        return False, (f"the timer query ({timer_ms:.3f} ms) is under {_TIMER_SHARE:.0%} of the "
                       f"wall time ({wall_ms:.2f} ms) of a Phong frame at the largest size")
    return True, "timer queries cover the frame's GPU work"
