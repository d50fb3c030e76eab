"""Fitting auto's cost model to this machine (`shadelab bench auto`, and `--calibrate-only`).

Every level of a few objects, in every mode, at two sizes and with one and three
lights, is timed (app/adaptive/timing.py, levels interleaved, modes round-robin);
the coefficients of app/adaptive/cost.py are the non-negative least squares fit of
the frames' CPU time (every thread of the process: llvmpipe rasterises on threads of its
own), lower quartile, weighted so that each frame's relative error counts alike. CPU
time, not wall: on the shared 2-core machine, two passes of the same frames agree to
within about 30 % in CPU time and differ up to 3x in wall time (docs/adaptive.md).
The fit is kept in the cache folder (app/adaptive/cost.py `store_model`) and used by
every later decision on this GL renderer.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from app.adaptive.cost import CostModel, ObjectWork, feature_names, frame_features, screen_cover
from app.adaptive.ladder import ladder
from app.adaptive.reference import alone, with_camera
from app.adaptive.timing import TimingLoop
from app.render.renderer import Renderer
from app.scene.contract import MODES, Light, Scene

SIZES = ((320, 240), (640, 480))
FRAMES, ROUNDS = 8, 2
QUICK = {"sizes": ((160, 120),), "frames": 5, "rounds": 1}


def calibration_scenes(auto_scene, base) -> list[Scene]:
    """The objects timed: built-ins near and far, two meshes; with one light and three."""
    scenes = [auto_scene("sphere", 2.5, 64.0, base), auto_scene("sphere", 8.0, 64.0, base),
              auto_scene("torus", 4.0, 64.0, base), auto_scene("bunny.ply", 0.0, 64.0, base),
              auto_scene("fandisk.obj", 0.0, 64.0, base)]
    three = [Light(type="point", position=np.array(p, float)) for p in
             ([3.0, 4.0, 5.0], [-4.0, 2.0, 3.0], [0.0, -3.0, 4.0])]
    return scenes + [replace(s, lights=three, source=s.source + " 3 lights") for s in scenes[::2]]


def samples(ctx, scenes: list[Scene], sizes=SIZES, frames: int = FRAMES, rounds: int = ROUNDS
            ) -> list[tuple[np.ndarray, float]]:
    """(frame features, lower-quartile CPU ms) of every level of every scene's object in every
    mode at every size."""
    out = []
    for size in sizes:
        loop = TimingLoop(ctx, size)
        try:
            for scene in scenes:
                out += _scene_samples(ctx, loop, with_camera(ctx, scene), size, frames, rounds)
        finally:
            loop.release()
    return out


def _scene_samples(ctx, loop: TimingLoop, scene: Scene, size, frames: int, rounds: int) -> list:
    levels = ladder(scene.objects[0])
    renderers = {}
    try:
        for lv in levels:
            r = Renderer(ctx)
            renderers[lv.index] = r
            r.load(alone(scene, lv.object()))
        cover = screen_cover(renderers[levels[-1].index], scene.camera, size)
        lights = len(renderers[0].frame(scene.camera, size[0] / size[1]).lights)
        times = loop.time_interleaved(renderers, MODES, frames, 2, rounds, camera=scene.camera)
        rows = []
        for lv in levels:
            for mode in MODES:
                work = ObjectWork(mode, renderers[lv.index].gpu_meshes[0].face_count, lights, cover)
                ms = float(np.percentile(times[lv.index][mode].cpu_ms, 25))
                rows.append((frame_features(size, [work]), ms))
        return rows
    finally:
        for r in renderers.values():
            r.release()


def fit(rows: list[tuple[np.ndarray, float]]) -> tuple[CostModel, dict]:
    """Non-negative coefficients minimising the frames' relative errors; and the fit's
    spread (predicted over measured: quartiles and extremes)."""
    from scipy.optimize import nnls

    x = np.array([r[0] for r in rows])
    y = np.array([r[1] for r in rows])
    weight = 1.0 / np.maximum(y, 0.05)
    used = x.any(axis=0)  # a feature no sample has (none here) stays 0
    coef = np.zeros(x.shape[1])
    coef[used], _ = nnls(x[:, used] * weight[:, None], y * weight)
    ratio = (x @ coef) / y
    spread = {q: float(np.percentile(ratio, p)) for q, p in
              (("p5", 5), ("p25", 25), ("median", 50), ("p75", 75), ("p95", 95))}
    names = feature_names()
    model = CostModel({n: float(c) for n, c in zip(names, coef, strict=True) if c > 0.0},
                      "calibrated now")
    return model, {"frames": len(rows), "predicted_over_measured": spread}


def calibrate(ctx, auto_scene, base, quick: bool = False) -> tuple[CostModel, dict]:
    """Time the calibration set and fit it; the model and what the fit says of itself."""
    start = time.perf_counter()
    kw = {"sizes": QUICK["sizes"], "frames": QUICK["frames"], "rounds": QUICK["rounds"]} if quick else {}
    rows = samples(ctx, calibration_scenes(auto_scene, base), **kw)
    model, about = fit(rows)
    about["seconds"] = time.perf_counter() - start
    return model, about
