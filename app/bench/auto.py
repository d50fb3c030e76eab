"""`--mode auto` on the command line: decide, draw, describe (`bench auto` is auto_bench.py).

`render_auto` decides (app/adaptive/session.py) with frames timed by the
benchmarks' interleaved loop, renders the choice, and returns the image with
its sidecar: each object's choice, predicted error, predicted and measured
frame time, and with `verify` the measured error of the final image.
"""

from __future__ import annotations

from collections.abc import Hashable

import moderngl
import numpy as np

from app.adaptive.session import Decision, Session, Timer
from app.bench.timing import FrameTimer
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.contract import Camera, Scene

DECISION_FRAMES = 7  # per (level, mode) when fitting the cost lines: a median, not a benchmark


def frame_timer(ctx: moderngl.Context, size: tuple[int, int], frames: int = DECISION_FRAMES,
                warmup: int = 1, rounds: int = 2) -> Timer:
    """A Timer (median wall ms per renderer and mode) on FrameTimer's interleaved loop."""
    def timer(renderers: dict[Hashable, Renderer], modes: tuple, camera: Camera | None = None
              ) -> dict[Hashable, dict]:
        ft = FrameTimer(ctx, size)
        try:
            got = ft.time_interleaved(renderers, modes, frames, warmup, rounds, camera=camera)
        finally:
            ft.release()
        return {key: {m: float(np.median(t.wall_ms)) for m, t in per.items()}
                for key, per in got.items()}

    def overhead(renderer: Renderer, camera: Camera | None = None) -> float:
        """The median ms of a frame of one face of `renderer`, as FrameTimer times it."""
        ft = FrameTimer(ctx, size)
        try:
            return float(np.median([ft.one_face(renderer, camera)
                                    for _ in range(frames + warmup)][warmup:]))
        finally:
            ft.release()

    timer.overhead = overhead  # Session reads it: a frame's share every object counts
    return timer


def samples_used(scene: Scene) -> dict[str, int]:
    """Which multisampling each part of `--mode auto` uses: frame times are always measured
    single-sampled (FrameTimer's targets); errors are of the picture as drawn, with the
    scene's render.samples (app/adaptive/session.py `_as_shown`), and so is the picture."""
    return {"timing": 0, "errors": int(scene.render.samples), "picture": int(scene.render.samples)}


def samples_line(scene: Scene) -> str:
    """The line `render --mode auto` prints about them."""
    s = int(scene.render.samples)
    drawn = f"{s}x multisampling (render.samples)" if s else "single-sampled (render.samples 0)"
    return f"auto: frame times measured single-sampled; errors and the picture {drawn}"


def render_auto(ctx: moderngl.Context, scene: Scene, size: tuple[int, int], budget: float | None,
                frame_budget: float | None, verify: bool) -> tuple[np.ndarray, dict]:
    """The image drawn with each object's choice, and the sidecar describing it."""
    timer = frame_timer(ctx, size)
    session = Session(ctx, scene, size, timer)
    try:
        decision = session.decide(budget, frame_budget)
        image, frame_ms = _draw_choice(ctx, session, decision, size, timer)
        sidecar = {"scene": scene.source, "size": list(size), **decision.as_dict(),
                   "measured_frame_ms": frame_ms, "samples": samples_used(scene)}
        if verify:
            checked = session.verify(decision)
            for obj, measured in zip(sidecar["objects"], checked["objects"], strict=True):
                obj["measured_error"] = measured
            sidecar["verify"] = {"reference": checked["reference"], "image": checked["image"]}
        return image, sidecar
    finally:
        session.release()


def _draw_choice(ctx, session: Session, decision: Decision, size, timer: Timer
                 ) -> tuple[np.ndarray, float]:
    renderer = Renderer(ctx)
    try:
        renderer.load(session.chosen_scene(decision))
        frame_ms = timer({"chosen": renderer}, (decision.modes,))["chosen"][decision.modes]
        return renderer.render(DrawRequest(decision.modes, size)).color, frame_ms
    finally:
        renderer.release()

