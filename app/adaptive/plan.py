"""A decision as a plan of small units of work, and `Work`, which runs them.

Each unit is one of: building a level (tessellating or decimating, loading), its
programs compiled, its buffers uploaded, its first draw (where llvmpipe compiles the
program's variants), a band of a supersampled reference, a part of a probe's render
(the GL thread's: `cpu` False); or a ray-cast reference, a reference's half of ꟻLIP
and its screen footprint, a probe's ꟻLIP and statistics (numpy only: `cpu` True). A
`Work` runs the plan unit by unit; given an executor it hands the CPU units to it (a
viewer's worker thread) and reports itself not `ready()` until that unit is done, so
the thread drawing frames never waits on ꟻLIP. Units are generators of `Unit`s over
a `Levels` (app/adaptive/levels.py); the decision's plan is the session's
(app/adaptive/session.py). A Unit's `like` groups the units that cost alike, for a
caller predicting them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Hashable
from concurrent.futures import Executor, Future
from dataclasses import dataclass

from app.adaptive.choose import Candidate
from app.adaptive.cost import screen_cover, screen_rows
from app.adaptive.error import object_errors, object_region
from app.adaptive.flip import FlipReference, reach
from app.adaptive.levels import Levels, Probe
from app.adaptive.prepare import compile_programs, compiled, upload, warm_up
from app.adaptive.reference import (
    RENDER_PIECE,
    RefImage,
    alone,
    is_analytic,
    raycast_object,
    reference_pieces,
)
from app.render.request import COVERAGE, DrawRequest

WAITING = "waiting"  # Work.peek() while a unit runs on the executor
# A viewer draws a probe in parts (Renderer.render's `part`) of about PART_MS predicted
# CPU milliseconds each, so that no unit outgrows a frame's slice.
PART_MS = 8.0


@dataclass(frozen=True)
class Unit:
    """One unit of work the plan asks for: `run()` does it; `spent` is the cost it counts as;
    `cpu` units touch no GL (an executor may run them on another thread)."""

    kind: str
    object: int
    run: Callable[[], object]
    spent: str
    like: Hashable = None
    cpu: bool = False


@dataclass(frozen=True)
class Step:
    """One unit done (or, `queued`, handed to the executor): its kind, object (-1: the
    session's), the wall ms it took on the calling thread, and the Unit's `like`."""

    kind: str
    object: int
    ms: float
    like: Hashable = None
    queued: bool = False


class Work:
    """A decision in progress: `next()` does one unit and returns its Step; the last one
    raises StopIteration with the plan's result. With an `executor`, CPU units are
    submitted to it instead and the Work is not `ready()` until they are done."""

    def __init__(self, plan: Generator[Unit, None, object], executor: Executor | None = None,
                 finish: Callable[[object, Work], None] | None = None) -> None:
        """`finish(result, work)` is called once with the plan's result, before it is returned
        (a decision takes its cost from the Work there)."""
        self._plan, self._executor, self._finish = plan, executor, finish
        self._next: Unit | None = None
        self._done, self._result = False, None
        self._pending: Future | None = None
        self.spent: dict[str, float] = {}
        self.busy_ms = 0.0      # on the calling thread: units run there and planning
        self.jobs_ms: list[float] = []  # each unit the executor ran: its wall ms there

    def __iter__(self) -> Work:
        return self

    def ready(self) -> bool:
        """False while a unit runs on the executor."""
        return self._pending is None or self._pending.done()

    def peek(self) -> str | None:
        """The kind of the next unit; WAITING while one runs on the executor; None where the
        next `next()` only returns the result (everything is done by then)."""
        if not self.ready():
            return WAITING
        self._collect()
        if self._next is None and not self._done:
            start = time.perf_counter()
            try:
                self._next = next(self._plan)
            except StopIteration as done:
                self._done, self._result = True, done.value
                if self._finish is not None:
                    self._finish(done.value, self)
            finally:
                self.busy_ms += (time.perf_counter() - start) * 1e3
        return None if self._next is None else self._next.kind

    def peek_like(self) -> Hashable:
        """The next unit's `like` (None where it has none, or no unit is next)."""
        return None if self.peek() in (None, WAITING) else self._next.like

    def __next__(self) -> Step:
        kind = self.peek()
        if kind == WAITING:
            raise RuntimeError("a unit is running on the executor: wait until ready()")
        if kind is None:
            raise StopIteration(self._result)
        unit, self._next = self._next, None
        if unit.cpu and self._executor is not None:
            self._pending = self._executor.submit(_timed, unit.run)
            self._pending.spent = unit.spent  # type: ignore[attr-defined]
            return Step(unit.kind, unit.object, 0.0, unit.like, queued=True)
        ms = _timed(unit.run)
        self._count(unit.spent, ms)
        self.busy_ms += ms
        return Step(unit.kind, unit.object, ms, unit.like)

    def _collect(self) -> None:
        """Take the finished executor unit's time (and raise what it raised)."""
        if self._pending is not None and self._pending.done():
            pending, self._pending = self._pending, None
            ms = pending.result()
            self.jobs_ms.append(ms)
            self._count(pending.spent, ms)  # type: ignore[attr-defined]

    def _count(self, spent: str, ms: float) -> None:
        self.spent[spent] = self.spent.get(spent, 0.0) + ms

    def cost_ms(self) -> dict[str, float]:
        """Milliseconds spent per kind of cost, and in all (here and on the executor)."""
        return {**self.spent, "total": self.busy_ms + sum(self.jobs_ms)}

    def close(self) -> None:
        """Abandon the plan (a unit running on the executor finishes there, unused)."""
        self._plan.close()


def _timed(run: Callable[[], object]) -> float:
    start = time.perf_counter()
    run()
    return (time.perf_counter() - start) * 1e3


def run_all(units: Generator[Unit, None, object]) -> object:
    """Every unit of `units` at once, here; what the generator returns."""
    work = Work(units)
    while True:
        try:
            next(work)
        except StopIteration as done:
            return done.value


# ------------------------------------------------------------------ the units


def build_units(levels: Levels, i: int, level: int, spent: str) -> Generator[Unit, None, None]:
    """Object `i`'s `level` built (tessellated or decimated, loaded), if it is not yet;
    then, apart, the bound a Phong program is chosen by (5-10 ms at 65k faces)."""
    if (i, level) in levels.renderers:
        return
    yield Unit("build", i, lambda: levels.renderer(i, level), spent, ("build", i, level))

    def floor() -> None:
        for gpu in levels.renderers[(i, level)].gpu_meshes:
            gpu.interpolation_floor  # noqa: B018

    yield Unit("build", i, floor, spent, ("floor", i, level))


def warm_units(levels: Levels, i: int, c: Candidate, warmed: set) -> Generator[Unit, None, None]:
    """`c`'s programs compiled (where new), its buffers uploaded, its first draw (one face,
    where llvmpipe compiles the programs' variants): each a unit, once per renderer and
    mode (`warmed` remembers)."""
    r = levels.renderers[(i, c.level)]
    request = DrawRequest(c.mode, levels.size, levels.scene.camera)
    if not compiled(r, request):
        yield Unit("compile", i, lambda: compile_programs(r, request), "build", (i, c.level, c.mode))
    if (i, c.level, c.mode) not in warmed:
        warmed.add((i, c.level, c.mode))
        yield Unit("upload", i, lambda: upload(r, request), "build", (i, c.level, c.mode))
        yield Unit("warm-up", i, lambda: warm_up(r, request), "build", (i, c.level, c.mode))


def reference_units(levels: Levels, i: int, bands: bool = False) -> Generator[Unit, None, None]:
    """Object `i`'s reference (alone, at full detail): the ray cast of the rows it reaches
    (a CPU unit), or the supersampled render (with `bands`, a band of rows per unit); then
    its half of ꟻLIP (over where it is, and the filters' reach) and its footprint."""
    if i in levels.references:
        return
    top = levels.top(i)
    yield from build_units(levels, i, top, "reference")
    scene, r = alone(levels.scene, levels.ladders[i][top].object()), levels.renderers[(i, top)]
    made: list[RefImage] = []
    if is_analytic(scene.objects[0]):
        rows = screen_rows(r, scene.camera, levels.size)
        yield Unit("reference", i, lambda: made.append(raycast_object(scene, levels.size, rows)),
                   "reference", ("raycast", i), cpu=True)
    else:
        pieces = reference_pieces(r, levels.size, levels.k, scene.camera,
                                  RENDER_PIECE if bands else 1 << 40)

        def piece() -> None:
            try:
                next(pieces)
            except StopIteration as done:
                made.append(done.value)

        # the first band pays the reference's set-up (a target, a first draw there)
        yield Unit("reference", i, piece, "reference", ("first band", i))
        while not made:
            yield Unit("reference", i, piece, "reference")

    def prepare() -> None:
        ref = made[0]
        levels.flip_references[i] = FlipReference(ref.color, region=_around(ref.covered))
        levels.covers[i] = screen_cover(r, scene.camera, levels.size)
        levels.references[i] = ref

    yield Unit("reference", i, prepare, "reference", ("prepare", i), cpu=True)


def probe_units(levels: Levels, i: int, c: Candidate, warmed: set,
                parts: Callable[[int, Candidate], int] | None = None) -> Generator[Unit, None, None]:
    """Object `i`'s reference (the first time) and Phong at full detail (its floor), then `c`
    rendered and measured (a CPU unit). With `parts`, the render is `parts(i, c)` units of
    a part each, and the reference is made in bands (a viewer's units)."""
    yield from reference_units(levels, i, bands=parts is not None)
    if (i, c) in levels.probes:
        return
    floor = levels.phong_full(i)
    if c != floor:
        yield from probe_units(levels, i, floor, warmed, parts)
    yield from build_units(levels, i, c.level, "probes")
    yield from warm_units(levels, i, c, warmed)
    r, shot = levels.renderers[(i, c.level)], {}

    def render(part: tuple[int, int]) -> None:
        done = r.render(DrawRequest(c.mode, levels.size, levels.scene.camera, outputs={COVERAGE},
                                    part=part))
        if done is not None:  # the last part reads back
            shot["covered"] = done.coverage
            shot["color"] = done.color if not levels.scene.render.samples else r.render(
                DrawRequest(c.mode, levels.size, levels.scene.camera)).color  # as it will show

    n = 1 if parts is None else parts(i, c)
    for k in range(n):
        yield Unit("probe", i, lambda k=k: render((k, n)), "probes", ("probe", i, c.level, c.mode, n))

    def measure() -> None:
        ref = levels.references[i]
        flip = levels.flip_references[i].error_map(shot["color"])
        region = object_region(ref.covered, shot["covered"])
        base = None if c == floor else levels.probes[(i, floor)].tiles
        errors, tiles = object_errors(ref.color, region, shot["color"], flip, base)
        if c == floor:
            errors["local"] = 0.0  # its own floor, by definition
        levels.probes[(i, c)] = Probe(errors, shot["covered"], tiles)

    yield Unit("errors", i, measure, "probes", ("errors", i), cpu=True)


def _around(covered, slack: int = 8) -> tuple[slice, slice] | None:
    """Where candidates of an object covering `covered` are expected to differ from its
    reference, with the filters' reach: its bounding box, `slack` pixels more for a coarse
    level's outline (None: nothing covered, so anything can be anywhere)."""
    rows, cols = covered.any(axis=1).nonzero()[0], covered.any(axis=0).nonzero()[0]
    if len(rows) == 0:
        return None
    m = 2 * (reach() + 1) + slack
    h, w = covered.shape
    return (slice(max(int(rows[0]) - m, 0), min(int(rows[-1]) + m + 1, h)),
            slice(max(int(cols[0]) - m, 0), min(int(cols[-1]) + m + 1, w)))


def part_count(predicted_ms: float) -> int:
    """Parts a probe predicted at `predicted_ms` is drawn in, at about PART_MS each."""
    return max(1, math.ceil(predicted_ms / PART_MS))
