"""Adaptive quality on a GL context: levels, references, probes and the decision.

A Session holds one scene at one image size. Everything is built on first
use and kept for the session: a level's renderer (decimating and uploading it)
when it is first timed or probed, an object's reference when its first probe
is measured. `release()` frees them all: a new scene is a new Session.

Frame times come from a `Timer` the caller gives (the benchmarks' interleaved
loop from the command line, a viewer its own frames): given renderers and
modes, the median milliseconds of a frame of each, at the session's size.

`decide()` runs the decision at once; `steps()` is the same decision as an
iterator that does one small unit of work per `next()`, so a viewer can spread
it over frames: building a level, compiling, uploading or first drawing it in a
mode, one timed frame or part of one (with `timing_frames`; else one timing
block per object), one band of a reference, a part of a probe's render, one
tile of its ꟻLIP, or its error statistics. `Work.peek()` names the next unit
before it runs, so a caller can leave it for the next frame; a Unit's `like`
groups the units that cost alike, for a caller that predicts them. Both run the same plan (`_work`), so
they make the same decision. `set_view()` moves the camera (or resizes) and
keeps the levels.
"""

from __future__ import annotations

import copy
import math
import statistics
import time
from collections.abc import Callable, Generator, Hashable
from dataclasses import asdict, dataclass, field, replace

import moderngl
import numpy as np

from app.adaptive.choose import (
    DEFAULT_BUDGET,
    Candidate,
    CostModel,
    cheapest_within,
    check_budget,
    check_frame_budget,
    cost_order,
    most_accurate_within,
)
from app.adaptive.error import flip_map, flip_tile, flip_tiles, object_errors, warm_up_flip
from app.adaptive.ladder import Level, ladder
from app.adaptive.prepare import compile_programs, compiled, upload, warm_up
from app.adaptive.reference import (
    SUPERSAMPLING,
    RefImage,
    alone,
    is_analytic,
    reference,
    reference_pieces,
    with_camera,
)
from app.errors import ShadelabError
from app.reference.raycast import warm_up as raycast_warm_up
from app.render.renderer import Renderer
from app.render.request import COVERAGE, DrawRequest
from app.scene.contract import MODES, Camera, Scene

# Given renderers, modes and the camera (and a `part`, Renderer.draw's), the median ms of a
# frame of each renderer in each mode at the session's size.
Timer = Callable[..., dict[Hashable, dict[str, float]]]

# The two-point cost line can order two candidates wrongly (two modes at one level, where
# fragment work dominates; a small object's Phong at a low level, by up to 1.2x in bench
# auto): of those predicted within this factor of the first candidate inside the error
# budget, each mode's lowest level inside it is found by probing and timed directly.
REFINE = 2.0
# Those are timed this many times over (the cost line's ends once): two candidates within
# 10 % of each other are a coin toss in one timing of 7 frames on a shared llvmpipe host.
REFINE_REPEATS = 3
# Of those timed within this share of the cheapest, the most accurate is chosen: frames that
# close are a tie the next run's timing may break the other way, and the error is not noisy.
TIE = 0.05
# A viewer's timed frames and probes are drawn in parts (Renderer.draw's `part`) of about
# PART_MS each, once a frame of that candidate is timed; before, FACES_PER_PART faces each.
PART_MS = 8.0
FACES_PER_PART = 16384


@dataclass
class Choice:
    """What one object is drawn with, and what that is predicted to give."""

    object: int
    mesh: str
    mode: str
    level: int
    lod: str
    faces: int
    predicted_error: float
    predicted_ms: float  # the object drawn alone
    within_budget: bool
    probes: int          # error probes this object's decision rendered


@dataclass
class Decision:
    """Every object's choice, the budget it answers and what deciding cost."""

    choices: list[Choice]
    budget: dict
    predicted_frame_ms: float  # the objects' frames alone summed, less the shared overhead
    cost_ms: dict[str, float] = field(default_factory=dict)  # reference, timing, probes, total

    @property
    def modes(self) -> tuple[str, ...]:
        return tuple(c.mode for c in self.choices)

    def as_dict(self) -> dict:
        return {"budget": self.budget, "predicted_frame_ms": self.predicted_frame_ms,
                "decision_ms": self.cost_ms, "objects": [asdict(c) for c in self.choices]}


@dataclass(frozen=True)
class Step:
    """One unit of a decision's work, done (a Unit's kind: "build", "compile", "upload",
    "warm-up", "timing", "reference", "probe", "flip" or "errors", of an object; -1 for
    the session's first calls)."""

    kind: str
    object: int
    ms: float  # wall milliseconds it took
    like: Hashable = None  # the Unit's


@dataclass(frozen=True)
class Unit:
    """One unit of work the plan asks for: `run()` does it; `spent` is the cost it counts as."""

    kind: str
    object: int
    run: Callable[[], object]
    spent: str
    # units that cost alike: a timed frame's (object, level, mode, parts); None for no finer
    # grouping than the kind (a caller predicting a unit's cost groups by this)
    like: Hashable = None


class Work:
    """A decision in progress: `next()` does one unit and returns its Step; the last one
    raises StopIteration with the Decision. `peek()` says what the next unit is."""

    def __init__(self, session: Session, plan: Generator[Unit, None, Decision]) -> None:
        self.session, self._plan = session, plan
        self._before, self.busy = dict(session.spent), 0.0
        self._next: Unit | None = None
        self._decision: Decision | None = None

    def __iter__(self) -> Work:
        return self

    def peek(self) -> str | None:
        """The kind of the next unit, or None where the next `next()` only returns the
        decision (the choosing is done by then)."""
        if self._next is None and self._decision is None:
            start = time.perf_counter()
            try:
                self._next = next(self._plan)
            except StopIteration as done:
                self._decision = done.value
            finally:
                self.busy += (time.perf_counter() - start) * 1e3
        return None if self._next is None else self._next.kind

    def peek_like(self) -> Hashable:
        """The next unit's `like` (None where it has none, or no unit is next)."""
        self.peek()
        return None if self._next is None else self._next.like

    def __next__(self) -> Step:
        if self.peek() is None:
            decision = self._decision
            decision.cost_ms = {k: self.session.spent[k] - self._before[k] for k in self.session.spent}
            decision.cost_ms["total"] = self.busy
            raise StopIteration(decision)
        unit, self._next = self._next, None
        ms = self.session._do(unit)
        self.busy += ms
        return Step(unit.kind, unit.object, ms, unit.like)

    def close(self) -> None:
        self._plan.close()


class Session:
    """One scene at one size: its ladders, the renderers and references built so far."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, size: tuple[int, int],
                 timer: Timer | None, k: int = SUPERSAMPLING, timing_frames: int | None = None,
                 shader_dir=None) -> None:
        """`timer` may be None where nothing is decided (errors and references only). With
        `timing_frames`, each (level, mode) is timed that many times, one timer call of one
        renderer and mode each (a unit of work: a viewer's timer draws one frame), and the
        cost line goes through the medians; without, one timer call per object. Its
        renderers draw with `shader_dir`'s programs (the viewer's, where it has its own)."""
        self.ctx, self.size, self.timer, self.k = ctx, tuple(size), timer, k
        self.shader_dir = shader_dir
        self.timing_frames = timing_frames
        self.scene = with_camera(ctx, scene)
        self.ladders: list[list[Level]] = [ladder(obj) for obj in self.scene.objects]
        self.renderers: dict[tuple[int, int], Renderer] = {}
        self._references: dict[int, RefImage] = {}
        self._errors: dict[tuple[int, Candidate], dict] = {}
        self._covered: dict[tuple[int, Candidate], np.ndarray] = {}
        self.spent = {"reference": 0.0, "timing": 0.0, "probes": 0.0}
        self._warm = False  # the first-call costs paid (_first_calls)
        self._warmed: dict[tuple[int, int], set[str]] = {}  # (object, level): modes drawn once
        self._frame_ms: dict[tuple[int, int, str], float] = {}  # (object, level, mode): last
        self._overhead = 0.0  # ms of a one-face frame (_time_overhead), 0 where not timed

    # ------------------------------------------------------------ building blocks

    def candidates(self, i: int) -> list[Candidate]:
        return [Candidate(mode, lv.index, lv.faces) for lv in self.ladders[i] for mode in MODES]

    def full_detail(self) -> Scene:
        """The scene with every object at its top level: what references are made of."""
        return replace(self.scene, objects=[lad[-1].object() for lad in self.ladders])

    def set_view(self, camera: Camera, size: tuple[int, int]) -> None:
        """Another camera or size for the same scene: the levels built so far stay (their
        renderers follow the camera); references and probes, which depend on it, go."""
        self.scene = replace(self.scene, camera=copy.deepcopy(camera))
        self.size = tuple(size)
        self._references.clear()
        self._errors.clear()
        self._covered.clear()

    def renderer(self, i: int, level: int) -> Renderer:
        """Object `i` alone at `level`, loaded (and decimated) the first time it is asked for."""
        key = (i, level)
        if key not in self.renderers:
            r = Renderer(self.ctx, self.shader_dir)
            try:
                r.load(alone(self.scene, self.ladders[i][level].object()))
            except BaseException:
                r.release()  # else it holds the context's shared programs
                raise
            self.renderers[key] = r
        return self.renderers[key]

    def reference(self, i: int) -> RefImage:
        """Object `i` alone at full detail, as the reference sees it."""
        self._run(self._reference_units(i))
        return self._references[i]

    def errors(self, i: int, c: Candidate) -> dict:
        """Object `i` drawn alone as `c`, against its reference: ꟻLIP, mean/max abs, PSNR."""
        self._run(self._probe_units(i, c))
        return self._errors[(i, c)]

    def _as_shown(self, r: Renderer, mode, single_sample: np.ndarray) -> np.ndarray:
        """The colour the final image would have: with the scene's multisampling, if any
        (the float targets that give coverage have none)."""
        if not self.scene.render.samples:
            return single_sample
        return r.render(self._request(mode)).color

    def _request(self, modes, **fields) -> DrawRequest:
        """A draw of `modes` at the session's size and camera."""
        return DrawRequest(modes, self.size, self.scene.camera, **fields)

    def error(self, i: int, c: Candidate) -> float:
        return self.errors(i, c)["flip"]

    def probes(self, i: int) -> int:
        return sum(1 for j, _ in self._errors if j == i)

    def cost_model(self, i: int) -> CostModel:
        """Object `i`'s cost line per mode, through its coarsest and finest levels, timed."""
        return self._run(self._timing_units(i))

    # ------------------------------------------------------------ units of work

    def _run(self, units: Generator[Unit, None, object]) -> object:
        """Every unit of `units` at once; what the generator returns."""
        while True:
            try:
                unit = next(units)
            except StopIteration as done:
                return done.value
            self._do(unit)

    def _do(self, unit: Unit) -> float:
        """Run `unit`; the wall milliseconds it took, counted in `spent`."""
        start = time.perf_counter()
        unit.run()
        ms = (time.perf_counter() - start) * 1e3
        self.spent[unit.spent] += ms
        return ms

    def _build_unit(self, i: int, level: int, spent: str) -> Generator[Unit, None, None]:
        """Building (decimating, loading) object `i`'s `level`, if it is not built yet."""
        if (i, level) in self.renderers:
            return
        # costs first seen: units like no other. Then what choosing a Phong program reads
        # (GpuMesh.interpolation_floor, 5-10 ms at 65k faces), apart and once.
        yield Unit("build", i, lambda: self.renderer(i, level), spent, ("build", i, level))

        def floor() -> None:
            for gpu in self.renderers[(i, level)].gpu_meshes:
                gpu.interpolation_floor  # noqa: B018

        yield Unit("build", i, floor, spent, ("floor", i, level))

    def _timing_units(self, i: int) -> Generator[Unit, None, CostModel]:
        """Object `i`'s cost line per mode, through its coarsest and finest levels timed in
        every mode (`_measure_units`)."""
        ends = sorted({0, len(self.ladders[i]) - 1})
        ms = yield from self._measure_units(
            i, [Candidate(m, lv, self.ladders[i][lv].faces) for lv in ends for m in MODES])
        return CostModel.through({m: [(c.faces, t) for c, t in ms.items() if c.mode == m]
                                  for m in MODES})

    def _measure_units(self, i: int, cands: list[Candidate], repeats: int = 1
                       ) -> Generator[Unit, None, dict[Candidate, float]]:
        """Object `i` drawn as each of `cands`, timed: the median ms of each. `repeats` timer
        calls for all; or with `timing_frames` (times `repeats`), per candidate its warm-up
        units (`_warm_up_units`: its first draw's costs, apart from a timed frame's), then
        the frames, candidates interleaved, each in `_parts` (a unit a part)."""
        levels = sorted({c.level for c in cands})
        for lv in levels:
            yield from self._build_unit(i, lv, "timing")
        samples: dict[Candidate, list[float]] = {c: [] for c in cands}
        if self.timing_frames is None:
            def block() -> None:
                modes = tuple(m for m in MODES if any(c.mode == m for c in cands))
                times = self.timer({lv: self.renderers[(i, lv)] for lv in levels}, modes,
                                   self.scene.camera)
                for c in cands:
                    samples[c].append(times[c.level][c.mode])

            for _ in range(repeats):
                yield Unit("timing", i, block, "timing")
            return {c: statistics.median(ms) for c, ms in samples.items()}
        for c in cands:
            yield from self._warm_up_units(i, c)
        for _ in range(self.timing_frames * repeats):
            for c in cands:
                n, parts = self._parts(i, c), []
                for k in range(n):
                    yield Unit("timing", i, lambda c=c, k=k, n=n, parts=parts: parts.append(
                        self._time_part(i, c, (k, n))), "timing", (i, c.level, c.mode, n))
                samples[c].append(sum(parts))
                self._frame_ms[(i, c.level, c.mode)] = samples[c][-1]
        return {c: statistics.median(ms) for c, ms in samples.items()}

    def _time_part(self, i: int, c: Candidate, part: tuple[int, int]) -> float:
        """The ms of `part` of a frame of object `i` drawn as `c` (the timer's)."""
        r = self.renderers[(i, c.level)]
        extra = {} if part == (0, 1) else {"part": part}
        return self.timer({c.level: r}, (c.mode,), self.scene.camera, **extra)[c.level][c.mode]

    def _parts(self, i: int, c: Candidate) -> int:
        """How many parts a frame (or probe) of object `i` drawn as `c` is drawn in: from its
        last timed frame, PART_MS a part; never timed, FACES_PER_PART faces a part. One
        without `timing_frames`: nothing is spread over frames."""
        if self.timing_frames is None:
            return 1
        ms = self._frame_ms.get((i, c.level, c.mode))
        if ms is not None:
            return max(1, math.ceil(ms / PART_MS))
        return max(1, math.ceil(self.ladders[i][c.level].faces / FACES_PER_PART))

    def _warm_up_units(self, i: int, c: Candidate) -> Generator[Unit, None, None]:
        """`c`'s programs compiled (a unit, where they are new), its buffers uploaded (a unit:
        the flat layout is built then), then its first draw (a unit: one face, where llvmpipe
        compiles the programs' variants)."""
        r, request = self.renderers[(i, c.level)], self._request(c.mode)
        if not compiled(r, request):
            yield Unit("compile", i, lambda: compile_programs(r, request), "timing",
                       (i, c.level, c.mode))
        if c.mode not in self._warmed.setdefault((i, c.level), set()):
            self._warmed[(i, c.level)].add(c.mode)
            yield Unit("upload", i, lambda: upload(r, request), "timing", (i, c.level, c.mode))
            yield Unit("warm-up", i, lambda: warm_up(r, request), "timing", (i, c.level, c.mode))

    def _refine_units(self, i: int, model: CostModel, budget: float
                      ) -> Generator[Unit, None, tuple[Candidate, float] | None]:
        """The first candidate inside `budget` in predicted-cost order (probing up to it),
        then per mode the lowest level inside the budget among those predicted within REFINE
        of it (probed level by level, up to the first inside: a level above it in the same
        mode only costs more); where more than one is inside the budget, the cheapest of them
        by direct timing (of those within TIE of it, the most accurate) and its ms (else
        None)."""
        order = cost_order(self.candidates(i), model.predict)  # cheapest_within's order
        first = None
        for c in order:
            yield from self._probe_units(i, c)
            if self.error(i, c) <= budget:
                first = c
                break
        if first is None:
            return None
        rest = order[order.index(first) + 1:]
        near = [c for c in rest if model.predict(c) <= REFINE * model.predict(first)]
        inside = [first]
        for mode in MODES:
            for c in sorted((c for c in near if c.mode == mode), key=lambda c: c.level):
                if any(o.mode == mode and o.level < c.level for o in inside):
                    break  # this mode's lowest level inside is already in
                yield from self._probe_units(i, c)
                if self.error(i, c) <= budget:
                    inside.append(c)
                    break
        if len(inside) == 1:
            return None
        measured = yield from self._measure_units(i, inside, REFINE_REPEATS)
        cheapest = min(measured[c] for c in inside)
        tied = [c for c in inside if measured[c] <= (1 + TIE) * cheapest]
        best = min(tied, key=lambda c: (self.error(i, c), measured[c]))
        return best, measured[best]

    def _first_calls(self) -> Generator[Unit, None, None]:
        """numpy's and ꟻLIP's first-call costs (25-35 ms each on llvmpipe's host), once per
        session and each a unit of its own, so that no band or tile (sized to fit a frame's
        slice) carries them."""
        if self._warm:
            return
        self._warm = True
        if any(is_analytic(obj) for obj in self.scene.objects):
            yield Unit("warm-up", -1, raycast_warm_up, "reference")
        yield Unit("warm-up", -1, warm_up_flip, "probes")

    def _reference_units(self, i: int) -> Generator[Unit, None, None]:
        """Object `i`'s reference (alone, at full detail), a band of rows per unit."""
        if i in self._references:
            return
        top = len(self.ladders[i]) - 1
        yield from self._build_unit(i, top, "reference")
        pieces = reference_pieces(self.renderers[(i, top)], self.size, self.k, self.scene.camera)
        made: list[RefImage] = []

        def piece() -> None:
            try:
                next(pieces)
            except StopIteration as done:
                made.append(done.value)

        # the first band pays the reference's set-up (a target, a first draw there)
        yield Unit("reference", i, piece, "reference", ("first band", i))
        while not made:
            yield Unit("reference", i, piece, "reference")
        self._references[i] = made[0]

    def _probe_units(self, i: int, c: Candidate) -> Generator[Unit, None, None]:
        """Object `i`'s reference (the first time), then `c` rendered (one unit) and its
        ꟻLIP against the reference, a tile per unit (equal to the whole image's map)."""
        yield from self._reference_units(i)
        key = (i, c)
        if key in self._errors:
            return
        yield from self._build_unit(i, c.level, "probes")

        ref = self._references[i]
        shot: dict[str, object] = {}

        def render(part: tuple[int, int]) -> None:  # the last part finds where ꟻLIP is > 0
            r = self.renderers[(i, c.level)]
            done = r.render(self._request(c.mode, outputs={COVERAGE}, part=part))
            if done is not None:
                color, shot["covered"] = done.color, done.coverage
                shot["color"] = self._as_shown(r, c.mode, color)
                shot["tiles"] = flip_tiles(ref.color, shot["color"])

        n = self._parts(i, c)
        for k in range(n):
            yield Unit("probe", i, lambda k=k: render((k, n)), "probes")
        flip = np.zeros(self.size[::-1], np.float32)

        def tile(t: tuple[slice, slice]) -> None:
            flip[t] = flip_tile(ref.color, shot["color"], t)

        def errors() -> None:
            self._errors[key] = object_errors(ref.color, ref.covered, shot["color"],
                                              shot["covered"], flip)
            self._covered[key] = shot["covered"]

        for t in shot["tiles"]:  # a tile costs as its size: the region's edges are narrower
            size = (t[0].stop - t[0].start, t[1].stop - t[1].start)
            yield Unit("flip", i, lambda t=t: tile(t), "probes", size)
        yield Unit("errors", i, errors, "probes")

    # ------------------------------------------------------------ deciding

    def decide(self, budget: float | None = None, frame_budget: float | None = None) -> Decision:
        """Per object, the cheapest choice within the error `budget` (default 0.05), or with
        `frame_budget` (ms) the most accurate whose frame fits. Mesh levels' face counts are
        the decimation's targets. All of `steps()` at once."""
        work = self.steps(budget, frame_budget)
        while True:
            try:
                next(work)
            except StopIteration as done:
                return done.value

    def steps(self, budget: float | None = None, frame_budget: float | None = None,
              fallback: bool = False) -> Work:
        """`decide()` one unit of work per `next()`: each returns the Step done, and the last
        raises StopIteration with the Decision. With `fallback`, a frame budget no choice
        fits gives each object its cheapest candidate (`within_budget` false) instead of an
        error. Budgets are checked on the first `next()` (or `peek()`)."""
        return Work(self, self._work(budget, frame_budget, fallback))

    def _work(self, budget: float | None, frame_budget: float | None, fallback: bool
              ) -> Generator[Unit, None, Decision]:
        """The decision's plan: the units of work it needs, in order, then the choice."""
        if frame_budget is None:
            budget = check_budget(DEFAULT_BUDGET if budget is None else budget)
        else:
            frame_budget = check_frame_budget(frame_budget)
        yield from self._first_calls()
        models = []
        for i in range(len(self.ladders)):
            models.append((yield from self._timing_units(i)))
        if len(models) > 1 and hasattr(self.timer, "overhead"):
            yield Unit("timing", -1, self._time_overhead, "timing", "overhead")
        if frame_budget is None:
            refined = []
            for i, model in enumerate(models):
                refined.append((yield from self._refine_units(i, model, budget)))
            # every error needed is measured: choosing renders nothing more
            choices = [self._choice(i, r[0], models[i], True, r[1]) if r is not None
                       else self._within_error(i, models[i], budget)
                       for i, r in enumerate(refined)]
            about = {"kind": "error", "flip": budget}
        else:
            for i, cands in enumerate(self._fitting(models, frame_budget, fallback)):
                for c in cands:
                    yield from self._probe_units(i, c)
            choices = self._within_frame(models, frame_budget, fallback)
            about = {"kind": "frame", "ms": frame_budget}
        return Decision(choices, about, self._frame_ms_of(choices))

    def _choice(self, i: int, c: Candidate, model: CostModel, within: bool,
                ms: float | None = None) -> Choice:
        """`c` as object `i`'s choice; its predicted ms from `model` unless timed directly."""
        lv = self.ladders[i][c.level]
        return Choice(i, self.scene.objects[i].mesh, c.mode, c.level, lv.label, c.faces,
                      self.error(i, c), model.predict(c) if ms is None else ms, within,
                      self.probes(i))

    def _within_error(self, i: int, model: CostModel, budget: float) -> Choice:
        c, within = cheapest_within(self.candidates(i), model.predict,
                                    lambda c: self.error(i, c), budget)
        return self._choice(i, c, model, within)

    def _fitting(self, models: list[CostModel], frame_ms: float, fallback: bool
                 ) -> list[list[Candidate]]:
        """Per object, the candidates whose frame fits `frame_ms` alone (with `fallback`,
        the cheapest when none does)."""
        fitting = []
        for i, model in enumerate(models):
            cands = self.candidates(i)
            fits = [c for c in cands if model.predict(c) <= frame_ms]
            if not fits and not fallback:
                cheapest = min(model.predict(c) for c in cands)
                raise ShadelabError(f"--frame-budget {frame_ms:g}: object[{i}] alone is predicted "
                                    f"at {cheapest:.2f} ms at best")
            fitting.append(fits or cost_order(cands, model.predict)[:1])
        return fitting

    def _time_overhead(self) -> None:
        """The ms every frame costs however little it draws (one face of object 0's coarsest
        level: the draw's set-up, the tiles' flush), which each object's frame alone counts
        once and the whole frame once in all: the timer's, where it has one."""
        self._overhead = max(0.0, float(self.timer.overhead(self.renderers[(0, 0)],
                                                            self.scene.camera)))

    def _frame_ms_of(self, choices: list[Choice]) -> float:
        """The frame of `choices`, predicted: their frames alone summed, less the overhead
        all but one of them count twice."""
        return sum(c.predicted_ms for c in choices) - max(len(choices) - 1, 0) * self._overhead

    def _within_frame(self, models: list[CostModel], frame_ms: float, fallback: bool = False
                      ) -> list[Choice]:
        fitting = self._fitting(models, frame_ms, fallback)
        options = [[(c, models[i].predict(c), self.error(i, c)) for c in fits]
                   for i, fits in enumerate(fitting)]
        shared = max(len(options) - 1, 0) * self._overhead  # counted twice in the sum
        picks = most_accurate_within(options, frame_ms + shared)
        if picks is not None:
            return [self._choice(i, c, models[i], True) for i, c in enumerate(picks)]
        if not fallback:
            least = sum(min(cost for _, cost, _ in opts) for opts in options) - shared
            raise ShadelabError(f"--frame-budget {frame_ms:g}: the cheapest choices together are "
                                f"predicted at {least:.2f} ms")
        cheapest = [cost_order(fits, models[i].predict)[0] for i, fits in enumerate(fitting)]
        return [self._choice(i, c, models[i], False) for i, c in enumerate(cheapest)]

    # ------------------------------------------------------------ the result

    def chosen_scene(self, decision: Decision) -> Scene:
        """The scene with every object at its chosen level (draw it with `decision.modes`)."""
        objects = [self.ladders[c.object][c.level].object() for c in decision.choices]
        return replace(self.scene, objects=objects)

    def verify(self, decision: Decision) -> dict:
        """The chosen image (no multisampling) against the whole scene's reference: ꟻLIP
        over each object's pixels (its own or its reference's, drawn alone) and the image's."""
        ref = reference(self.ctx, self.full_detail(), self.size, self.k)
        r = Renderer(self.ctx, self.shader_dir)
        try:
            r.load(self.chosen_scene(decision))
            shot = r.render(self._request(decision.modes, outputs={COVERAGE}))
            color, covered = self._as_shown(r, decision.modes, shot.color), shot.coverage
        finally:
            r.release()
        flip = flip_map(ref.color, color)
        per_object = []
        for c in decision.choices:
            cand = Candidate(c.mode, c.level, c.faces)
            mask = self.reference(c.object).covered | self._covered[(c.object, cand)]
            per_object.append(float(flip[mask].mean()) if mask.any() else 0.0)
        return {"objects": per_object, "reference": ref.kind,
                "image": object_errors(ref.color, ref.covered, color, covered)}

    def release(self) -> None:
        """Free every renderer (meshes, targets, programs) this session built."""
        for r in self.renderers.values():
            r.release()
        self.renderers.clear()
