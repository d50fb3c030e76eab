"""How the viewer's auto quality spreads a decision over frames (a section of `bench auto`).

AutoQuality (app/viewer/auto.py) is driven as the viewer drives it, through the viewer's
`auto_view` (its update, then the view drawn offscreen as the viewer draws it, or held
while a still decision goes on, with the loop's wait for input slept):
still (the error budgets) and moving (the camera turns a little every frame: the
frame budget). Per frame: the wall ms `update()` took (its GL units of work; the CPU
units run on the worker thread meanwhile), the whole frame's, and the frame rate
against the same view drawn as many frames without auto, interleaved in blocks; and
the wall time from `A` to the choice drawn.
"""

from __future__ import annotations

import copy
import statistics
import time

import moderngl
import numpy as np

from app.adaptive.cost import CostModel
from app.adaptive.reference import with_camera
from app.adaptive.timing import single_sampled
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.resources import bundled_meshes, default_scene_path
from app.scene.contract import Scene
from app.scene.parse import load_scene
from app.viewer.auto import AutoQuality
from app.viewer.glstate import GLRegistry
from app.viewer.held_view import HeldView, auto_view
from app.viewer.options import DEFAULT_FRAME_BUDGET

MAX_FRAMES = 5000
FRAME_S = 1 / 60  # the synthetic clock between frames (the viewer's STILL_AFTER counts in it)
BLOCK = 10        # frames with auto, then as many without, in turn


def viewer_spreads(ctx, size: tuple[int, int], model: CostModel | None = None) -> list[dict]:
    """The viewer's decision spread over frames: the bundled scene and the bunny, still and
    moving, at `size`; a line printed for each."""
    from app.bench.auto_scenes import auto_scene

    scenes = [single_sampled(load_scene(default_scene_path())),  # as every measurement
              auto_scene("bunny.ply", 0.0, 64.0, bundled_meshes())]
    rows = []
    for scene in scenes:
        for moving in (False, True):
            r = spread(ctx, scene, size, moving, model=model)
            rows.append(r)
            print(f"viewer {r['scene']} {size[0]}x{size[1]} {r['camera']}: {_drawn(r)}, "
                  f"{r['frames']} frames; frame rate {r['fps_ratio']:.0%} of the "
                  f"view's without auto (frames median {r['frame_ms_median']:.1f} ms against "
                  f"{r['view_ms_median']:.1f}); deciding max {r['deciding_ms_max']:.1f} ms a frame",
                  flush=True)
    return rows


def spread(ctx: moderngl.Context, scene: Scene, size: tuple[int, int], moving: bool,
           frame_budget: float = DEFAULT_FRAME_BUDGET, model: CostModel | None = None) -> dict:
    """One decision from `A` to drawn: per frame, the deciding ms and the whole frame's
    (deciding, then the view drawn as the viewer draws it: the scene in its own mode until
    a choice is complete, then the choice), frames without auto between, and what the
    units cost."""
    scene = with_camera(ctx, scene)
    camera = copy.deepcopy(scene.camera)
    auto = AutoQuality(ctx, frame_budget=frame_budget, model=model)
    held = HeldView(ctx, GLRegistry())
    own = Renderer(ctx)
    screen = ctx.simple_framebuffer(size)
    deciding, whole, view = [], [], []
    seconds = 0.0  # wall time of the frames with auto: from `A` to the choice drawn
    try:
        own.load(scene)
        _draw(ctx, screen, own, None, camera, size)  # its programs' first draw: not auto's
        frame = 0
        while frame < MAX_FRAMES and not (auto.decision is not None and auto.deciding is None):
            block = time.perf_counter()
            for _ in range(BLOCK):
                if moving:
                    camera.eye = camera.eye + np.array([1e-3, 0.0, 0.0])
                t0 = time.perf_counter()
                _, wait = auto_view(auto, held, screen, scene, camera, size, frame * FRAME_S, (),
                                    lambda r, modes: _draw(ctx, screen, r or own, modes, camera, size))
                deciding.append(auto.update_ms)
                time.sleep(wait)  # the viewer's loop waits this long for input
                whole.append((time.perf_counter() - t0) * 1e3)
                frame += 1
                if auto.decision is not None and auto.deciding is None:
                    break
            seconds += time.perf_counter() - block
            for _ in range(BLOCK):  # the same view without auto: what the frame rate would be
                t0 = time.perf_counter()
                _draw(ctx, screen, own, None, camera, size)
                view.append((time.perf_counter() - t0) * 1e3)
        steps, message = list(auto.steps), auto.message
        drawn = auto.decision is not None and auto.deciding is None  # else MAX_FRAMES ran out
        cost = dict(auto.decision.cost_ms) if auto.decision is not None else {}
    finally:
        auto.release()
        held.release()
        own.release()
        screen.release()
    kinds = {}
    for kind in dict.fromkeys(s.kind for s in steps):
        ms = [s.ms for s in steps if s.kind == kind and not s.queued]
        kinds[kind] = {"units": sum(s.kind == kind for s in steps),
                       "median_ms": statistics.median(ms) if ms else 0.0, "max_ms": max(ms, default=0.0)}
    return {"scene": scene.source, "size": list(size), "camera": "moving" if moving else "still",
            "frame_budget_ms": frame_budget, "seconds": seconds, "drawn": drawn, "frames": len(deciding),
            "units": len(steps), "worker_units": sum(s.queued for s in steps),
            "deciding_ms_median": statistics.median(deciding), "deciding_ms_max": max(deciding),
            "frames_over_budget": sum(ms > frame_budget for ms in deciding),
            "frame_ms_median": statistics.median(whole), "frame_ms_max": max(whole),
            "view_ms_median": statistics.median(view),
            "fps_ratio": statistics.median(view) / statistics.median(whole),
            "kinds": kinds, "message": message, "decision_ms": cost}


def _draw(ctx: moderngl.Context, screen: moderngl.Framebuffer, renderer: Renderer,
          modes, camera, size: tuple[int, int]) -> list:
    """The viewer's view: `renderer` in `modes` (None: the scene's own mode), finished."""
    screen.use()
    screen.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    stats = renderer.draw(DrawRequest(modes or renderer.scene.render.mode, size, camera))
    ctx.finish()
    return [stats]


def _drawn(r: dict) -> str:
    if r["drawn"]:
        return f"choice drawn after {r['seconds']:.1f} s"
    return f"no choice drawn within {MAX_FRAMES:,} frames ({r['seconds']:.1f} s)"


def spread_lines(rows: list[dict]) -> list[str]:
    """The Markdown table of `spread` rows."""
    lines = ["| scene | size | camera | choice drawn after s | frames | frame rate, share of the view's "
             "without auto | frame ms: median (view alone) | max | deciding ms a frame: median | max "
             "| units (on the worker) | units: kind n median/max ms on the drawing thread |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        kinds = ", ".join(f"{k} {v['units']} {v['median_ms']:.1f}/{v['max_ms']:.1f}"
                          for k, v in r["kinds"].items())
        lines.append(f"| {r['scene']} | {r['size'][0]}x{r['size'][1]} | {r['camera']} "
                     f"| {r['seconds']:.1f}{'' if r['drawn'] else ' (not drawn)'} | {r['frames']} "
                     f"| {r['fps_ratio']:.0%} "
                     f"| {r['frame_ms_median']:.1f} ({r['view_ms_median']:.1f}) | {r['frame_ms_max']:.1f} "
                     f"| {r['deciding_ms_median']:.1f} | {r['deciding_ms_max']:.1f} "
                     f"| {r['units']} ({r['worker_units']}) | {kinds} |")
    return lines
