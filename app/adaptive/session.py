"""Adaptive quality on a GL context: levels, references, probes and the decision.

A Session holds one scene at one image size. Everything is built on first
use and kept for the session: a level's renderer (decimating and uploading it)
when it is first timed or probed, an object's reference when its first probe
is measured. `release()` frees them all: a new scene is a new Session.

Frame times come from a `Timer` the caller gives (the benchmarks' interleaved
loop from the command line, a viewer its own frames): given renderers and
modes, the median milliseconds of a frame of each, at the session's size.

`decide()` runs the decision at once; `steps()` is the same decision as a
generator that does one unit of work per `next()` (one object's timing block,
one reference, or one probe: a render and its ꟻLIP), so a viewer can spread it
over frames. `set_view()` moves the camera (or resizes) and keeps the levels.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Generator, Hashable, Iterator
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
from app.adaptive.error import flip_map, object_errors
from app.adaptive.ladder import Level, ladder
from app.adaptive.reference import SUPERSAMPLING, RefImage, alone, reference, with_camera
from app.errors import ShadelabError
from app.render.renderer import Renderer
from app.scene.contract import MODES, Camera, Scene

Timer = Callable[[dict[Hashable, Renderer], tuple[str, ...]], dict[Hashable, dict[str, float]]]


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
    predicted_frame_ms: float  # the objects' frames alone, summed (each counts a clear)
    cost_ms: dict[str, float] = field(default_factory=dict)  # reference, timing, probes, total

    @property
    def modes(self) -> tuple[str, ...]:
        return tuple(c.mode for c in self.choices)

    def as_dict(self) -> dict:
        return {"budget": self.budget, "predicted_frame_ms": self.predicted_frame_ms,
                "decision_ms": self.cost_ms, "objects": [asdict(c) for c in self.choices]}


@dataclass(frozen=True)
class Step:
    """One unit of a decision's work, done: "timing", "reference" or "probe" of an object."""

    kind: str
    object: int
    ms: float  # wall milliseconds it took


class Session:
    """One scene at one size: its ladders, the renderers and references built so far."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, size: tuple[int, int],
                 timer: Timer | None, k: int = SUPERSAMPLING) -> None:
        """`timer` may be None where nothing is decided (errors and references only)."""
        self.ctx, self.size, self.timer, self.k = ctx, tuple(size), timer, k
        self.scene = with_camera(ctx, scene)
        self.ladders: list[list[Level]] = [ladder(obj) for obj in self.scene.objects]
        self.renderers: dict[tuple[int, int], Renderer] = {}
        self._references: dict[int, RefImage] = {}
        self._errors: dict[tuple[int, Candidate], dict] = {}
        self._covered: dict[tuple[int, Candidate], np.ndarray] = {}
        self.spent = {"reference": 0.0, "timing": 0.0, "probes": 0.0}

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
        for r in self.renderers.values():
            r.camera = self.scene.camera
        self._references.clear()
        self._errors.clear()
        self._covered.clear()

    def renderer(self, i: int, level: int) -> Renderer:
        """Object `i` alone at `level`, loaded (and decimated) the first time it is asked for."""
        key = (i, level)
        if key not in self.renderers:
            r = Renderer(self.ctx)
            r.load(alone(self.scene, self.ladders[i][level].object()))
            self.renderers[key] = r
        return self.renderers[key]

    def reference(self, i: int) -> RefImage:
        """Object `i` alone at full detail, as the reference sees it."""
        if i not in self._references:
            start = time.perf_counter()
            solo = alone(self.scene, self.ladders[i][-1].object())
            self._references[i] = reference(self.ctx, solo, self.size, self.k)
            self.spent["reference"] += (time.perf_counter() - start) * 1e3
        return self._references[i]

    def errors(self, i: int, c: Candidate) -> dict:
        """Object `i` drawn alone as `c`, against its reference: ꟻLIP, mean/max abs, PSNR."""
        key = (i, c)
        if key not in self._errors:
            ref = self.reference(i)
            start = time.perf_counter()
            r = self.renderer(i, c.level)
            targets = r.render_targets(c.mode, self.size)
            color = self._as_shown(r, c.mode, targets.color)
            self._errors[key] = object_errors(ref.color, ref.covered, color, targets.covered)
            self._covered[key] = targets.covered
            self.spent["probes"] += (time.perf_counter() - start) * 1e3
        return self._errors[key]

    def _as_shown(self, r: Renderer, mode, single_sample: np.ndarray) -> np.ndarray:
        """The colour the final image would have: with the scene's multisampling, if any
        (the float targets that give coverage have none)."""
        return r.render(mode, self.size) if self.scene.render.samples else single_sample

    def error(self, i: int, c: Candidate) -> float:
        return self.errors(i, c)["flip"]

    def probes(self, i: int) -> int:
        return sum(1 for j, _ in self._errors if j == i)

    def cost_model(self, i: int) -> CostModel:
        """Object `i`'s cost line per mode, through its coarsest and finest levels, timed."""
        ends = sorted({0, len(self.ladders[i]) - 1})
        start = time.perf_counter()
        times = self.timer({lv: self.renderer(i, lv) for lv in ends}, MODES)
        self.spent["timing"] += (time.perf_counter() - start) * 1e3
        faces = {lv: self.ladders[i][lv].faces for lv in ends}
        return CostModel.through({m: [(faces[lv], times[lv][m]) for lv in ends] for m in MODES})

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
              fallback: bool = False) -> Generator[Step, None, Decision]:
        """`decide()` one unit of work per `next()`: yields each Step done, returns the
        Decision. The last `next()` only chooses (no render). With `fallback`, a frame budget
        no choice fits gives each object its cheapest candidate (`within_budget` false)
        instead of an error. Budgets are checked on the first `next()`."""
        before, busy = dict(self.spent), 0.0
        work = self._work(budget, frame_budget, fallback)
        while True:
            start = time.perf_counter()
            try:
                kind, i = next(work)
            except StopIteration as done:
                decision = done.value
                busy += (time.perf_counter() - start) * 1e3
                decision.cost_ms = {k: self.spent[k] - before[k] for k in self.spent}
                decision.cost_ms["total"] = busy
                return decision
            ms = (time.perf_counter() - start) * 1e3
            busy += ms
            yield Step(kind, i, ms)

    def _work(self, budget: float | None, frame_budget: float | None, fallback: bool
              ) -> Generator[tuple[str, int], None, Decision]:
        """The decision's units of work, each followed by a yield of what it was."""
        if frame_budget is None:
            budget = check_budget(DEFAULT_BUDGET if budget is None else budget)
        else:
            frame_budget = check_frame_budget(frame_budget)
        models = []
        for i in range(len(self.ladders)):
            models.append(self.cost_model(i))
            yield "timing", i
        if frame_budget is None:
            for i, model in enumerate(models):
                for c in cost_order(self.candidates(i), model.predict):  # cheapest_within's order
                    yield from self._probe(i, c)
                    if self.error(i, c) <= budget:
                        break
            # every error needed is measured: choosing renders nothing more
            choices = [self._within_error(i, models[i], budget) for i in range(len(models))]
            about = {"kind": "error", "flip": budget}
        else:
            for i, cands in enumerate(self._fitting(models, frame_budget, fallback)):
                for c in cands:
                    yield from self._probe(i, c)
            choices = self._within_frame(models, frame_budget, fallback)
            about = {"kind": "frame", "ms": frame_budget}
        return Decision(choices, about, sum(c.predicted_ms for c in choices))

    def _probe(self, i: int, c: Candidate) -> Iterator[tuple[str, int]]:
        """Object `i`'s reference (the first time), then `c`'s error, each a unit of work."""
        if i not in self._references:
            self.reference(i)
            yield "reference", i
        if (i, c) not in self._errors:
            self.errors(i, c)
            yield "probe", i

    def _choice(self, i: int, c: Candidate, model: CostModel, within: bool) -> Choice:
        lv = self.ladders[i][c.level]
        return Choice(i, self.scene.objects[i].mesh, c.mode, c.level, lv.label, c.faces,
                      self.error(i, c), model.predict(c), within, self.probes(i))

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

    def _within_frame(self, models: list[CostModel], frame_ms: float, fallback: bool = False
                      ) -> list[Choice]:
        fitting = self._fitting(models, frame_ms, fallback)
        options = [[(c, models[i].predict(c), self.error(i, c)) for c in fits]
                   for i, fits in enumerate(fitting)]
        picks = most_accurate_within(options, frame_ms)
        if picks is not None:
            return [self._choice(i, c, models[i], True) for i, c in enumerate(picks)]
        if not fallback:
            least = sum(min(cost for _, cost, _ in opts) for opts in options)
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
        r = Renderer(self.ctx)
        try:
            r.load(self.chosen_scene(decision))
            targets = r.render_targets(decision.modes, self.size)
            color = self._as_shown(r, decision.modes, targets.color)
        finally:
            r.release()
        flip = flip_map(ref.color, color)
        per_object = []
        for c in decision.choices:
            cand = Candidate(c.mode, c.level, c.faces)
            mask = self.reference(c.object).covered | self._covered[(c.object, cand)]
            per_object.append(float(flip[mask].mean()) if mask.any() else 0.0)
        return {"objects": per_object, "reference": ref.kind,
                "image": object_errors(ref.color, ref.covered, color, targets.covered)}

    def release(self) -> None:
        """Free every renderer (meshes, targets, programs) this session built."""
        for r in self.renderers.values():
            r.release()
        self.renderers.clear()
