"""Running the matrix: time, render, compare, write; Ctrl-C keeps what is done.

Per image size: every tessellation is uploaded (one Renderer each), then all
are timed together, interleaved (`TimingLoop.time_interleaved`: rounds that
visit every mesh, modes round-robin within each), so load on a shared
machine hits every cell of the size alike. Then, mesh by mesh, per shininess
the reference is ray-cast (once per size and shininess) and every mode is
rendered once more, untimed, for its accuracy, evaluation counts and image;
the mesh is released when its cells are written.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import moderngl
import numpy as np

from app.adaptive.timing import FrameTimes, TimingLoop
from app.bench.matrix import Cell, Plan, bench_scene, cells, sphere_faces
from app.bench.metrics import accuracy
from app.bench.progress import Progress
from app.bench.report import faces_label
from app.bench.strip import StripRow
from app.bench.timing import timer_verdict
from app.reference.raycast import raycast
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest

Size = tuple[int, int]
RefImage = tuple[np.ndarray, np.ndarray]  # the reference's colour and coverage
StripKey = tuple[Size, int, float]
Timings = dict[float, dict[int, dict[str, FrameTimes]]]  # shininess -> rings -> mode -> frames

# Seconds, roughly, of llvmpipe work on the shared 2-core machine, only to weigh
# cells for the ETA (the bar rescales them by the rate it measures). Refitted to
# the phases of an interleaved default run (timing 48 s + 60 s, accuracy 30 s +
# 91 s for 512x512 and 1920x1080): the frame terms by its timing, and a cost per
# cell plus one per pixel by its accuracy passes.
_FRAME_S = 1.8e-3
_FACE_S = 4.5e-7
_PIXEL_S = {"phong": 2.7e-8, "gouraud": 4.5e-9, "flat": 4.5e-9}
_ACCURACY_CELL_S = 0.24  # render_targets' float targets, three readbacks, metric setup
_ACCURACY_PIXEL_S = 3.7e-7  # readback, metrics and ꟻLIP
_REFERENCE_PIXEL_S = 2.5e-7


@dataclass
class Run:
    """What a run has produced so far."""

    plan: Plan
    rows: list[dict] = field(default_factory=list)
    strips: list[StripRow] = field(default_factory=list)
    complete: bool = False
    gpu_timer: dict = field(default_factory=dict)
    machine: dict = field(default_factory=dict)  # `machine.cell_columns`, added to every row


def frame_seconds(mode: str, faces: int, pixels: int) -> float:
    """A rough frame time, for weighing cells only."""
    return _FRAME_S + faces * _FACE_S + pixels * _PIXEL_S[mode]


def timing_cost(plan: Plan, cell: Cell) -> float:
    """Estimated seconds of a cell's timed and untimed frames; 0 where it shares another
    shininess's timing."""
    if not (plan.time_each_shininess or cell.shininess == plan.shininess[0]):
        return 0.0
    untimed = plan.warmup + max(0, min(plan.rounds, plan.frames) - 1)  # one on each later visit
    return frame_seconds(cell.mode, cell.faces, cell.pixels) * (plan.frames + untimed)


def accuracy_cost(plan: Plan, cell: Cell) -> float:
    """Estimated seconds of a cell's accuracy pass: a frame, readback, metrics, its share of the reference."""
    return (frame_seconds(cell.mode, cell.faces, cell.pixels) + _ACCURACY_CELL_S
            + cell.pixels * (_ACCURACY_PIXEL_S + _REFERENCE_PIXEL_S / len(plan.modes)))


def cell_costs(plan: Plan, todo: list[Cell]) -> list[float]:
    """Estimated seconds of each cell: its share of timing, its accuracy pass, its reference."""
    return [timing_cost(plan, cell) + accuracy_cost(plan, cell) for cell in todo]


def strip_keys(plan: Plan) -> set[StripKey]:
    """The (size, rings, shininess) shown in the strip, at the smallest size: a coarse and a
    middling tessellation at the highest shininess (Gouraud's weak spot), the middling one
    at the lowest."""
    size, rings, shin = min(plan.sizes, key=lambda s: s[0] * s[1]), plan.rings, plan.shininess
    coarse, middle = rings[min(1, len(rings) - 1)], rings[len(rings) // 2]
    picks = {(coarse, shin[-1]), (middle, shin[-1]), (middle, shin[0])}
    return {(size, r, s) for r, s in picks}


def probe_timer(renderer: Renderer, plan: Plan) -> dict:
    """Decide once, on Phong frames of the first mesh at the largest size, whether timer
    queries are frame times here."""
    size = max(plan.sizes, key=lambda s: s[0] * s[1])
    renderer.load(bench_scene(plan.rings[0], plan.shininess[0]))
    timer = TimingLoop(renderer.ctx, size)
    try:
        times = timer.time_modes(renderer, ("phong",), frames=5, warmup=2)["phong"]
    finally:
        timer.release()
    wall, gpu = float(np.median(times.wall_ms)), times.timer_median
    meaningful, reason = timer_verdict(renderer.ctx.info["GL_RENDERER"], wall, gpu)
    return {"meaningful": meaningful, "reason": reason, "probe_wall_ms": wall, "probe_timer_ms": gpu,
            "probe": f"phong, {size[0]}x{size[1]}, {renderer.stats.faces} faces"}


def run_matrix(ctx: moderngl.Context, plan: Plan, on_row: Callable[[dict], None],
               progress: Progress | None = None, machine: dict | None = None) -> Run:
    """Measure every cell of `plan`, calling `on_row(row)` as each is done; every row
    carries `machine` (the renderer, CPU and versions columns).

    A KeyboardInterrupt stops the run between GL calls; the returned Run has
    `complete` False and every row finished before it.
    """
    run = Run(plan, machine=dict(machine or {}))
    todo = cells(plan)
    progress = progress or Progress(cell_costs(plan, todo))
    keys = strip_keys(plan)
    try:
        probe = Renderer(ctx)
        try:
            run.gpu_timer = probe_timer(probe, plan)
        finally:
            probe.release()
        for size in plan.sizes:
            _run_size(ctx, run, size, keys, on_row, progress)
        run.complete = True
    except KeyboardInterrupt:
        progress.close()
    return run


def _run_size(ctx: moderngl.Context, run: Run, size: Size, keys: set[StripKey],
              on_row: Callable[[dict], None], progress: Progress) -> None:
    """All cells of one image size: every mesh uploaded and timed together, then each
    mesh's accuracy per shininess."""
    plan = run.plan
    renderers: dict[int, Renderer] = {}
    try:
        for rings in plan.rings:
            renderers[rings] = Renderer(ctx)
            renderers[rings].load(bench_scene(rings, plan.shininess[0]))
        timings = time_size(renderers, plan, size, progress)
        references: dict[float, RefImage] = {}
        for rings in plan.rings:
            renderer = renderers[rings]
            for shininess in plan.shininess:
                # The material is read at every draw: changing it in place spares
                # re-uploading a mesh of up to a million faces per exponent.
                renderer.scene.objects[0].material.shininess = shininess
                if shininess not in references:
                    ref = raycast(renderer.scene, size)
                    references[shininess] = (ref.color, ref.covered)
                strip = None
                if (size, rings, shininess) in keys:
                    strip = StripRow(sphere_faces(rings), shininess, references[shininess][0])
                    run.strips.append(strip)
                for mode in plan.modes:
                    cell = Cell(mode, rings, shininess, size)
                    row = measure_cell(renderer, cell, references[shininess],
                                       timings[shininess][rings][mode], run, strip)
                    run.rows.append(row)
                    on_row(row)
                    progress.advance(cell.label(), accuracy_cost(plan, cell))
            renderers.pop(rings).release()  # its cells are written: free its mesh and targets
    finally:
        for renderer in renderers.values():
            renderer.release()


def time_size(renderers: dict[int, Renderer], plan: Plan, size: Size, progress: Progress) -> Timings:
    """Frame times of every (shininess, rings, mode) of one size, all meshes interleaved;
    without `time_each_shininess`, the first shininess's timing stands for all."""
    timer = TimingLoop(next(iter(renderers.values())).ctx, size)
    pixels = size[0] * size[1]

    def credit(rings: int, frames: int) -> None:
        cost = sum(frame_seconds(mode, sphere_faces(rings), pixels) for mode in plan.modes) * frames
        progress.credit(cost, f"timing {faces_label(sphere_faces(rings))} faces {size[0]}x{size[1]}")

    timings: Timings = {}
    try:
        for shininess in plan.shininess:
            if timings and not plan.time_each_shininess:
                timings[shininess] = timings[plan.shininess[0]]
                continue
            for renderer in renderers.values():
                renderer.scene.objects[0].material.shininess = shininess
            timings[shininess] = timer.time_interleaved(renderers, plan.modes, plan.frames, plan.warmup,
                                                        plan.rounds, credit)
    finally:
        timer.release()
    return timings


def measure_cell(renderer: Renderer, cell: Cell, reference: RefImage, times: FrameTimes, run: Run,
                 strip: StripRow | None) -> dict:
    """Render one cell for accuracy and counts, and assemble its row."""
    targets = renderer.render(DrawRequest(cell.mode, cell.size, outputs={TARGETS},
                                          count_fragments=True))
    stats = targets.stats
    ref_color, ref_covered = reference
    errors, flip = accuracy(ref_color, ref_covered, targets.color, targets.covered)
    if strip is not None:
        strip.add(cell.mode, targets.color, flip)
    gpu = renderer.gpu_meshes[0]
    return {"mode": cell.mode, "faces": stats.faces, "vertices": stats.vertices, "rings": cell.rings,
           "segments": 2 * cell.rings, "shininess": cell.shininess, "width": cell.size[0],
           "height": cell.size[1], "pixels": cell.pixels, **times.summary(),
           "gpu_ms": times.timer_median if run.gpu_timer["meaningful"] else None,
           "evaluations": stats.evaluations, "per": stats.per, "fragments": stats.fragments,
           "vertex_bytes": gpu.vbo.size, "index_bytes": gpu.ibo.size, **errors, **run.machine}


def plan_dict(plan: Plan) -> dict:
    """The plan as JSON-friendly data."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(plan).items()}


def output_paths(out: Path) -> dict[str, Path]:
    """The files a matrix run writes into `out`."""
    return {name: out / file for name, file in (
        ("csv", "cells.csv"), ("json", "cells.json"), ("markdown", "summary.md"),
        ("plot", "pareto.png"), ("strip", "strip.png"))}
