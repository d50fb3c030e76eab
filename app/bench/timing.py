"""Frame timing: one round-robin loop, one frame, one summary, for every benchmark.

A frame is what a viewer waits for: clear, draw, and finish() so the driver
has really rasterised it (a software driver may otherwise return early). The
things compared (modes, shader kinds, encodings, window and FBO, peers) are
timed round-robin, one frame each in turn (`round_robin`), so a burst of load
on a shared machine slows all of them alike and their ratios stay fair.
Across tessellations, `FrameTimer.time_interleaved` spreads each mesh's frames
over several rounds that visit every mesh of the size in turn, so a burst
lasting a few seconds spoils one block of a mesh's samples, not its median.

GPU timer queries are recorded beside the wall time, but they are frame times
only on drivers that time the work: llvmpipe's GL_TIME_ELAPSED covers what it
does before the draw call returns (mostly vertex processing), not the
rasterisation done at finish(). `timer_verdict` decides which case a run is in.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, replace
from typing import TypeVar

import moderngl
import numpy as np

from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.contract import Camera, Scene

# Drivers whose timer queries do not cover rasterisation (all CPU rasterisers).
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swiftshader", "software rasterizer")
# On a real GPU a light frame's timer can be a small share of the wall time (the
# wall clock adds Python and driver overhead), but not next to nothing for a
# frame of a million fragments: under this share, the timer does not time the frame.
_TIMER_SHARE = 0.01

K = TypeVar("K", bound=Hashable)
T = TypeVar("T")


def round_robin(runs: Mapping[K, Callable[[], T]], frames: int, warmup: int) -> dict[K, list[T]]:
    """Each run's results over `frames` rounds, after `warmup` untimed rounds; a round
    calls every run once, in order."""
    for _ in range(warmup):
        for run in runs.values():
            run()
    samples: dict[K, list[T]] = {key: [] for key in runs}
    for _ in range(frames):
        for key, run in runs.items():
            samples[key].append(run())
    return samples


def wall_ms(fn: Callable[[], object]) -> float:
    """Milliseconds of wall clock one call of `fn` takes."""
    start = time.perf_counter()
    fn()
    return (time.perf_counter() - start) * 1e3


@dataclass(frozen=True)
class FrameStats:
    """The summary every benchmark reports of per-frame milliseconds."""

    median: float
    p25: float
    p75: float
    p90: float
    min: float
    max: float
    mean: float
    frames: int

    @classmethod
    def of(cls, ms: object) -> FrameStats:
        ms = np.asarray(ms, dtype=np.float64)
        p25, median, p75, p90 = np.percentile(ms, [25, 50, 75, 90])
        return cls(float(median), float(p25), float(p75), float(p90), float(ms.min()),
                   float(ms.max()), float(ms.mean()), len(ms))

    def columns(self, *names: str) -> dict[str, float | int]:
        """`ms_<name>` for each of `names` (default median, quartiles, extremes), and frames."""
        names = names or ("median", "p25", "p75", "min", "max")
        return {**{f"ms_{n}": getattr(self, n) for n in names}, "frames": self.frames}


def single_sampled(scene: Scene) -> Scene:
    """`scene` with one sample per pixel (render.samples 0): how every benchmark draws, so
    its programs and targets are a single-sampled frame's whatever the scene asks for."""
    return replace(scene, render=replace(scene.render, samples=0))


@dataclass
class FrameTimes:
    """Per-frame samples of one mode, in milliseconds."""

    wall_ms: np.ndarray
    timer_ms: np.ndarray

    @classmethod
    def of(cls, samples: list[tuple[float, float]]) -> FrameTimes:
        """From (wall ms, timer-query ms) pairs, as `FrameTimer.frame` returns them."""
        return cls(*(np.array(column) for column in zip(*samples, strict=True)))

    def summary(self) -> dict[str, float]:
        """Median and spread of the wall time (quartiles, extremes)."""
        return FrameStats.of(self.wall_ms).columns()

    @property
    def timer_median(self) -> float:
        return float(np.median(self.timer_ms))


class FrameTimer:
    """A colour + depth framebuffer of one size to time frames in (the bench owns and releases it)."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int]) -> None:
        self.size, self.ctx = size, ctx
        self._color = ctx.renderbuffer(size, 4)
        self._depth = ctx.depth_renderbuffer(size)
        self.fbo = ctx.framebuffer(color_attachments=[self._color], depth_attachment=self._depth)
        self._query = ctx.query(time=True)

    def frame(self, mode: str, renderer: Renderer, camera: Camera | None = None
              ) -> tuple[float, float]:
        """One frame (clear, draw, finish) of `mode` of `renderer` seen by `camera` (None: the
        scene's): (wall ms, timer-query ms)."""
        background = [float(c) for c in renderer.scene.render.background]
        start = time.perf_counter()
        self.fbo.use()
        self.fbo.clear(*background, 1.0, depth=1.0)
        with self._query:
            renderer.draw(DrawRequest(mode, self.size, camera))
        self.ctx.finish()
        wall = time.perf_counter() - start
        return wall * 1e3, self._query.elapsed / 1e6

    def one_face(self, renderer: Renderer, camera: Camera | None = None) -> float:
        """The wall ms of a frame as `frame` times it, drawing one face of each object: what
        every frame costs however little it draws (the draw's set-up, the tiles' flush)."""
        faces = min(g.face_count for g in renderer.gpu_meshes)
        start = time.perf_counter()
        self.fbo.use()
        self.fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        renderer.draw(DrawRequest("flat", self.size, camera, part=(0, max(faces, 1))))
        self.ctx.finish()
        return (time.perf_counter() - start) * 1e3

    def wall(self, mode: str, renderer: Renderer) -> float:
        """One frame's wall milliseconds."""
        return self.frame(mode, renderer)[0]

    def time_modes(self, renderer: Renderer, modes: tuple[str, ...], frames: int,
                   warmup: int) -> dict[str, FrameTimes]:
        """`frames` timed frames of each mode after `warmup` untimed ones, round-robin."""
        runs = {mode: (lambda m=mode: self.frame(m, renderer)) for mode in modes}
        return {mode: FrameTimes.of(s) for mode, s in round_robin(runs, frames, warmup).items()}

    def time_interleaved(self, renderers: dict, modes: tuple[str, ...], frames: int, warmup: int,
                         rounds: int, on_block: Callable[[object, int], None] | None = None,
                         camera: Camera | None = None) -> dict[object, dict[str, FrameTimes]]:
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
                runs = {mode: (lambda m=mode, r=renderer: self.frame(m, r, camera))
                        for mode in modes}
                for mode, got in round_robin(runs, block, untimed).items():
                    samples[key][mode] += got
                if on_block is not None:
                    on_block(key, untimed + block)
        return {key: {mode: FrameTimes.of(s) for mode, s in per_mode.items()}
                for key, per_mode in samples.items()}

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
