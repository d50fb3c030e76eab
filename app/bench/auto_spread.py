"""How the viewer's auto quality spreads a decision over frames (a section of `bench auto`).

AutoQuality (app/viewer/auto.py) is driven as the viewer drives it, one `update()`
per frame on a headless context, with its own frame timer: still (the error
budget) and moving (the camera turns a little every frame: the frame budget).
Per frame, the wall ms `update()` took (what re-deciding adds to that frame:
its units of work, making the session, loading the chosen levels), and the whole
frame's (then the view drawn offscreen as the viewer draws it), against the
frame budget; the number of frames the decision is spread over; and per kind of
unit, how many and what they cost.
"""

from __future__ import annotations

import copy
import statistics
import time

import moderngl
import numpy as np

from app.adaptive.reference import with_camera
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.contract import Scene
from app.viewer.auto import AutoQuality
from app.viewer.options import DEFAULT_FRAME_BUDGET

MAX_FRAMES = 5000
FRAME_S = 1 / 60  # the clock between frames (the viewer's STILL_AFTER counts in it)


def spread(ctx: moderngl.Context, scene: Scene, size: tuple[int, int], moving: bool,
           frame_budget: float = DEFAULT_FRAME_BUDGET) -> dict:
    """One decision from `A` to drawn: per frame, the deciding ms and the whole frame's
    (deciding, then the view drawn as the viewer draws it: the scene in its own mode until
    a choice is complete, then the choice), and what the units cost."""
    scene = with_camera(ctx, scene)
    camera = copy.deepcopy(scene.camera)
    auto = AutoQuality(ctx, frame_budget=frame_budget)
    own = Renderer(ctx)
    screen = ctx.simple_framebuffer(size)
    deciding, whole, slices = [], [], []
    try:
        own.load(scene)
        for frame in range(MAX_FRAMES):
            if moving:
                camera.eye = camera.eye + np.array([1e-3, 0.0, 0.0])
            start = time.perf_counter()
            auto.update(scene, camera, size, frame * FRAME_S)
            deciding.append((time.perf_counter() - start) * 1e3)
            slices.append(auto.slice_ms)
            _draw_view(ctx, screen, own, auto, camera, size)
            whole.append((time.perf_counter() - start) * 1e3)
            if auto.decision is not None and auto.deciding is None:
                break
        steps, message = list(auto.steps), auto.message
    finally:
        auto.release()
        own.release()
        screen.release()
    kinds = {}
    for kind in dict.fromkeys(s.kind for s in steps):
        ms = [s.ms for s in steps if s.kind == kind]
        kinds[kind] = {"units": len(ms), "median_ms": statistics.median(ms), "max_ms": max(ms)}
    return {"scene": scene.source, "size": list(size), "camera": "moving" if moving else "still",
            "frame_budget_ms": frame_budget, "slice_ms": statistics.median(slices),
            "frames": len(deciding), "units": len(steps),
            "deciding_ms_median": statistics.median(deciding), "deciding_ms_max": max(deciding),
            "frames_over_budget": sum(ms > frame_budget for ms in deciding),
            "frame_ms_median": statistics.median(whole), "frame_ms_max": max(whole),
            "whole_frames_over_budget": sum(ms > frame_budget for ms in whole),
            "kinds": kinds, "message": message}


def _draw_view(ctx: moderngl.Context, screen: moderngl.Framebuffer, own: Renderer,
               auto: AutoQuality, camera, size: tuple[int, int]) -> None:
    """The viewer's view: the last complete choice, else the scene in its own mode."""
    drawn = auto.drawing()
    renderer, modes = drawn if drawn is not None else (own, own.scene.render.mode)
    screen.use()
    screen.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    renderer.draw(DrawRequest(modes, size, camera))
    ctx.finish()


def spread_lines(rows: list[dict]) -> list[str]:
    """The Markdown table of `spread` rows."""
    lines = ["| scene | size | camera | frames | units | deciding ms a frame: median | max "
             "| frames deciding over the budget | whole frame ms: median | max | whole frames "
             "over the budget | units: kind n median/max ms |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        kinds = ", ".join(f"{k} {v['units']} {v['median_ms']:.1f}/{v['max_ms']:.1f}"
                          for k, v in r["kinds"].items())
        lines.append(f"| {r['scene']} | {r['size'][0]}x{r['size'][1]} | {r['camera']} "
                     f"| {r['frames']} | {r['units']} | {r['deciding_ms_median']:.1f} "
                     f"| {r['deciding_ms_max']:.1f} | {r['frames_over_budget']} "
                     f"(budget {r['frame_budget_ms']:g}, slice {r['slice_ms']:.1f}) "
                     f"| {r['frame_ms_median']:.1f} | {r['frame_ms_max']:.1f} "
                     f"| {r['whole_frames_over_budget']} | {kinds} |")
    return lines
