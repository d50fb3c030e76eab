"""Frame timing: the one loop every frame time in shadelab is measured with.

A frame is what a viewer waits for: clear, draw, and finish() so the driver has
really rasterised it (a software driver may otherwise return early). Things
compared are timed round-robin, one frame each in turn (`round_robin`), so a
burst of load on a shared machine slows all of them alike and their ratios stay
fair; across meshes, `TimingLoop.time_interleaved` spreads each mesh's frames
over rounds that visit every mesh in turn. `Timer` is what callers that only
want medians take (`render --mode auto`'s measured frame); a `TimingLoop` is one,
configured with its frames, warm-up and rounds. The benchmarks summarise the
samples (app/bench/timing.py); docs/benchmarks.md explains the timer queries.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, replace
from typing import Protocol, TypeVar

import moderngl
import numpy as np

from app.render.renderer import Renderer
from app.render.request import DrawRequest, Modes
from app.scene.contract import Camera, Scene

K = TypeVar("K", bound=Hashable)
T = TypeVar("T")


class Timer(Protocol):
    """Median frame milliseconds of each renderer drawn in each of `modes` (a mode, or one
    mode per object), seen by `camera` (None: each scene's) at the timer's size:
    {key: {modes: ms}}."""

    def __call__(self, renderers: Mapping[Hashable, Renderer], modes: tuple[Modes, ...],
                 camera: Camera | None = None) -> dict[Hashable, dict[Modes, float]]: ...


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


@dataclass
class FrameTimes:
    """Per-frame samples of one mode, in milliseconds: wall clock, the GPU timer query and
    the process's CPU time (every thread's: llvmpipe rasterises on threads of its own)."""

    wall_ms: np.ndarray
    timer_ms: np.ndarray
    cpu_ms: np.ndarray | None = None

    @classmethod
    def of(cls, samples: list[tuple[float, ...]]) -> FrameTimes:
        """From (wall ms, timer-query ms[, CPU ms]) tuples, as `TimingLoop.frame` returns them."""
        return cls(*(np.array(column) for column in zip(*samples, strict=True)))

    def summary(self) -> dict[str, float]:
        """Median and spread of the wall time (quartiles, extremes)."""
        return FrameStats.of(self.wall_ms).columns()

    @property
    def median(self) -> float:
        return float(np.median(self.wall_ms))

    @property
    def timer_median(self) -> float:
        return float(np.median(self.timer_ms))


class TimingLoop:
    """A colour + depth framebuffer of one size to time frames in; `release()` frees it.

    As a `Timer`, each call times `frames` frames of every (renderer, mode) after `warmup`
    untimed ones, in `rounds` interleaved rounds, and returns the medians."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], frames: int = 7,
                 warmup: int = 1, rounds: int = 2) -> None:
        self.size, self.ctx = tuple(size), ctx
        self.frames, self.warmup, self.rounds = frames, warmup, rounds
        self._color = ctx.renderbuffer(self.size, 4)
        self._depth = ctx.depth_renderbuffer(self.size)
        self.fbo = ctx.framebuffer(color_attachments=[self._color], depth_attachment=self._depth)
        self._query = ctx.query(time=True)

    def __call__(self, renderers: Mapping[Hashable, Renderer], modes: tuple[Modes, ...],
                 camera: Camera | None = None) -> dict[Hashable, dict[Modes, float]]:
        got = self.time_interleaved(dict(renderers), modes, self.frames, self.warmup, self.rounds,
                                    camera=camera)
        return {key: {m: t.median for m, t in per.items()} for key, per in got.items()}

    def frame(self, mode: Modes, renderer: Renderer, camera: Camera | None = None
              ) -> tuple[float, float, float]:
        """One frame (clear, draw, finish) of `mode` of `renderer` seen by `camera` (None: the
        scene's): (wall ms, timer-query ms, CPU ms)."""
        background = [float(c) for c in renderer.scene.render.background]
        cpu, start = time.process_time(), time.perf_counter()
        self.fbo.use()
        self.fbo.clear(*background, 1.0, depth=1.0)
        with self._query:
            renderer.draw(DrawRequest(mode, self.size, camera))
        self.ctx.finish()
        wall = time.perf_counter() - start
        return wall * 1e3, self._query.elapsed / 1e6, (time.process_time() - cpu) * 1e3

    def wall(self, mode: Modes, renderer: Renderer) -> float:
        """One frame's wall milliseconds."""
        return self.frame(mode, renderer)[0]

    def time_modes(self, renderer: Renderer, modes: tuple[Modes, ...], frames: int,
                   warmup: int) -> dict[Modes, FrameTimes]:
        """`frames` timed frames of each mode after `warmup` untimed ones, round-robin."""
        runs = {mode: (lambda m=mode: self.frame(m, renderer)) for mode in modes}
        return {mode: FrameTimes.of(s) for mode, s in round_robin(runs, frames, warmup).items()}

    def time_interleaved(self, renderers: dict, modes: tuple[Modes, ...], frames: int, warmup: int,
                         rounds: int, on_block: Callable[[object, int], None] | None = None,
                         camera: Camera | None = None) -> dict[object, dict[Modes, FrameTimes]]:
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


def single_sampled(scene: Scene) -> Scene:
    """`scene` with one sample per pixel (render.samples 0): how every measurement draws,
    so its programs and targets are a single-sampled frame's whatever the scene asks for."""
    return replace(scene, render=replace(scene.render, samples=0))
