"""How the viewer's auto quality spreads a decision over frames (a section of `bench auto`).

AutoQuality (app/viewer/auto.py) is driven as the viewer drives it, one `update()`
per frame on a headless context, with its own frame timer: still (the error
budget) and moving (the camera turns a little every frame: the frame budget).
Per frame, the wall ms `update()` took (what re-deciding adds to that frame:
its units of work, making the session, loading the chosen levels), against the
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
from app.scene.contract import Scene
from app.viewer.auto import AutoQuality
from app.viewer.options import DEFAULT_FRAME_BUDGET

MAX_FRAMES = 5000
FRAME_S = 1 / 60  # the clock between frames (the viewer's STILL_AFTER counts in it)


def spread(ctx: moderngl.Context, scene: Scene, size: tuple[int, int], moving: bool,
           frame_budget: float = DEFAULT_FRAME_BUDGET) -> dict:
    """One decision from `A` to drawn: per-frame deciding ms and what its units cost."""
    scene = with_camera(ctx, scene)
    camera = copy.deepcopy(scene.camera)
    auto = AutoQuality(ctx, frame_budget=frame_budget)
    frame_ms: list[float] = []
    try:
        for frame in range(MAX_FRAMES):
            if moving:
                camera.eye = camera.eye + np.array([1e-3, 0.0, 0.0])
            start = time.perf_counter()
            auto.update(scene, camera, size, frame * FRAME_S)
            frame_ms.append((time.perf_counter() - start) * 1e3)
            if auto.decision is not None and auto.deciding is None:
                break
        steps, message, slice_ms = list(auto.steps), auto.message, auto.slice_ms
    finally:
        auto.release()
    kinds = {}
    for kind in dict.fromkeys(s.kind for s in steps):
        ms = [s.ms for s in steps if s.kind == kind]
        kinds[kind] = {"units": len(ms), "median_ms": statistics.median(ms), "max_ms": max(ms)}
    return {"scene": scene.source, "size": list(size), "camera": "moving" if moving else "still",
            "frame_budget_ms": frame_budget, "slice_ms": slice_ms, "frames": len(frame_ms),
            "units": len(steps), "deciding_ms_median": statistics.median(frame_ms),
            "deciding_ms_max": max(frame_ms),
            "frames_over_budget": sum(ms > frame_budget for ms in frame_ms),
            "kinds": kinds, "message": message}


def spread_lines(rows: list[dict]) -> list[str]:
    """The Markdown table of `spread` rows."""
    lines = ["| scene | size | camera | frames | units | deciding ms a frame: median | max "
             "| frames over the budget | units: kind n median/max ms |",
             "|---|---|---|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        kinds = ", ".join(f"{k} {v['units']} {v['median_ms']:.1f}/{v['max_ms']:.1f}"
                          for k, v in r["kinds"].items())
        lines.append(f"| {r['scene']} | {r['size'][0]}x{r['size'][1]} | {r['camera']} "
                     f"| {r['frames']} | {r['units']} | {r['deciding_ms_median']:.1f} "
                     f"| {r['deciding_ms_max']:.1f} | {r['frames_over_budget']} "
                     f"(budget {r['frame_budget_ms']:g}, slice {r['slice_ms']:g}) | {kinds} |")
    return lines
