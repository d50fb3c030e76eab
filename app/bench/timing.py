"""Frame timing: wall clock around clear + draw + ctx.finish(), modes interleaved.

A frame is what a viewer waits for: clear, draw, and finish() so the driver
has really rasterised it (a software driver may otherwise return early). The
modes of one (mesh, size) are timed round-robin, frame by frame, so a burst of
load on a shared machine slows all of them alike and their ratios stay fair.
Across tessellations, `time_interleaved` spreads each mesh's frames over
several rounds that visit every mesh of the size in turn, so a burst lasting
a few seconds spoils one block of a mesh's samples, not its median.

GPU timer queries are recorded beside the wall time, but they are frame times
only on drivers that time the work: llvmpipe's GL_TIME_ELAPSED covers what it
does before the draw call returns (mostly vertex processing), not the
rasterisation done at finish(). `timer_verdict` decides which case a run is in.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.render.renderer import Renderer

# Drivers whose timer queries do not cover rasterisation (all CPU rasterisers).
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swiftshader", "software rasterizer")
# On a real GPU a light frame's timer can be a small share of the wall time (the
# wall clock adds Python and driver overhead), but not next to nothing for a
# frame of a million fragments: under this share, the timer does not time the frame.
_TIMER_SHARE = 0.01


@dataclass
class FrameTimes:
    """Per-frame samples of one mode, in milliseconds."""

    wall_ms: np.ndarray
    timer_ms: np.ndarray

    def summary(self) -> dict[str, float]:
        """Median and spread of the wall time (quartiles, extremes)."""
        p25, median, p75 = np.percentile(self.wall_ms, [25, 50, 75])
        return {"ms_median": float(median), "ms_p25": float(p25), "ms_p75": float(p75),
                "ms_min": float(self.wall_ms.min()), "ms_max": float(self.wall_ms.max()),
                "frames": int(len(self.wall_ms))}

    @property
    def timer_median(self) -> float:
        return float(np.median(self.timer_ms))


class FrameTimer:
    """A colour + depth framebuffer of one size to time frames in (the bench owns and releases it)."""

    def __init__(self, renderer: Renderer, size: tuple[int, int]) -> None:
        ctx = renderer.ctx
        self.renderer, self.size, self.ctx = renderer, size, ctx
        self._color = ctx.renderbuffer(size, 4)
        self._depth = ctx.depth_renderbuffer(size)
        self.fbo = ctx.framebuffer(color_attachments=[self._color], depth_attachment=self._depth)
        self._query = ctx.query(time=True)

    def frame(self, mode: str, renderer: Renderer | None = None) -> tuple[float, float]:
        """One frame of `mode` (of `renderer`, by default the timer's): (wall ms, timer-query ms)."""
        renderer = renderer or self.renderer
        background = [float(c) for c in renderer.scene.render.background]
        start = time.perf_counter()
        self.fbo.use()
        self.fbo.clear(*background, 1.0, depth=1.0)
        with self._query:
            renderer.draw(mode, *self.size)
        self.ctx.finish()
        wall = time.perf_counter() - start
        return wall * 1e3, self._query.elapsed / 1e6

    def time_modes(self, modes: tuple[str, ...], frames: int, warmup: int) -> dict[str, FrameTimes]:
        """`frames` timed frames of each mode after `warmup` untimed ones, round-robin."""
        for _ in range(warmup):
            for mode in modes:
                self.frame(mode)
        samples = {mode: [] for mode in modes}
        for _ in range(frames):
            for mode in modes:
                samples[mode].append(self.frame(mode))
        return {mode: FrameTimes(*(np.array(column) for column in zip(*s, strict=True)))
                for mode, s in samples.items()}

    def time_interleaved(self, renderers: dict, modes: tuple[str, ...], frames: int, warmup: int,
                         rounds: int, on_block: Callable[[object, int], None] | None = None
                         ) -> dict[object, dict[str, FrameTimes]]:
        """`frames` timed frames of each mode of each renderer (same size, same context), in
        `rounds` rounds: a round visits every renderer in turn and times a block of its
        frames, modes round-robin, after untimed ones (`warmup` on the first visit, one
        after that: the switch left its caches cold). `on_block(key, frames_drawn)` follows
        each block."""
        rounds = max(1, min(rounds, frames))
        blocks = [frames // rounds + (i < frames % rounds) for i in range(rounds)]
        samples = {key: {mode: [] for mode in modes} for key in renderers}
        for i, block in enumerate(blocks):
            for key, renderer in renderers.items():
                untimed = warmup if i == 0 else 1
                for n in range(untimed + block):
                    for mode in modes:
                        timed = self.frame(mode, renderer)
                        if n >= untimed:
                            samples[key][mode].append(timed)
                if on_block is not None:
                    on_block(key, untimed + block)
        return {key: {mode: FrameTimes(*(np.array(column) for column in zip(*s, strict=True)))
                      for mode, s in per_mode.items()} for key, per_mode in samples.items()}

    def release(self) -> None:
        for obj in (self.fbo, self._color, self._depth):
            obj.release()
        # moderngl 5.x queries have no release(); the context frees them with itself
        getattr(self._query, "release", lambda: None)()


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
