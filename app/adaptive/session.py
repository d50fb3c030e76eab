"""Adaptive quality on a GL context: per object, the (mode, level) a budget asks for.

A Session holds one scene at one image size: its caches (app/adaptive/levels.py),
the cost model its costs come from (app/adaptive/cost.py: no frame is timed while
deciding, so the same inputs give the same choice on a loaded machine), and the
decision's plan. `decide()` runs the decision at once; `steps()` is the same plan
as a `Work` (app/adaptive/work.py) that does one unit per `next()`, so a viewer can
spread it over frames and hand its CPU units to a worker thread. `set_view()` moves
the camera (or resizes) and keeps the levels. docs/adaptive.md has the rationale.
"""

from __future__ import annotations

from collections.abc import Generator
from concurrent.futures import Executor
from dataclasses import replace

import moderngl
import numpy as np

from app.adaptive.choose import (
    DEFAULT_BUDGET,
    DEFAULT_LOCAL_BUDGET,
    Candidate,
    check_budget,
    check_frame_budget,
    check_local_budget,
    cost_order,
    lowest_within,
    most_accurate_within,
)
from app.adaptive.cost import DEFAULT, CostModel
from app.adaptive.decision import Choice, Decision
from app.adaptive.levels import Levels
from app.adaptive.plan import part_count, probe_units, reference_units
from app.adaptive.reference import SUPERSAMPLING
from app.adaptive.work import Parallel, Unit, Work, run_all
from app.errors import ShadelabError
from app.scene.contract import Camera, Scene


class Session:
    """One scene at one size: what is built and measured, and the decisions made from it."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, size: tuple[int, int],
                 model: CostModel | None = None, k: int = SUPERSAMPLING, shader_dir=None,
                 parts: bool = False) -> None:
        """`model`: the cost model (None: DEFAULT). With `parts`, probes of heavy levels are
        drawn in parts (units of about PART_MS each: a viewer's). Renderers draw with
        `shader_dir`'s programs (the viewer's, where it has its own)."""
        self.levels = Levels(ctx, scene, size, k, shader_dir)
        self.model = model or DEFAULT
        self.parts = parts
        self._warmed: set = set()

    # ------------------------------------------------------------ what is built

    @property
    def scene(self) -> Scene:
        return self.levels.scene

    @property
    def ladders(self) -> list:
        return self.levels.ladders

    @property
    def renderers(self) -> dict:
        return self.levels.renderers

    def candidates(self, i: int) -> list[Candidate]:
        return self.levels.candidates(i)

    def renderer(self, i: int, level: int):
        return self.levels.renderer(i, level)

    def set_view(self, camera: Camera, size: tuple[int, int]) -> None:
        self.levels.set_view(camera, size)

    def full_detail(self) -> Scene:
        return self.levels.full_detail()

    def reference(self, i: int):
        """Object `i` alone at full detail, as the reference sees it."""
        run_all(reference_units(self.levels, i, bands=self.parts))
        return self.levels.references[i]

    def errors(self, i: int, c: Candidate) -> dict:
        """Object `i` drawn alone as `c` against its reference: "flip" (mean ꟻLIP), "local",
        mean/max abs, PSNR."""
        run_all(self._probe(i, c))
        return self.levels.probes[(i, c)].errors

    def error(self, i: int, c: Candidate) -> float:
        return self.errors(i, c)["flip"]

    def predicted_ms(self, i: int, c: Candidate) -> float:
        """Object `i` drawn alone as `c`, by the cost model (its reference made first)."""
        run_all(reference_units(self.levels, i, bands=self.parts))
        return self.model.alone_ms(self.levels.size, self.levels.work(i, c))

    def _probe(self, i: int, c: Candidate) -> Generator[Unit, None, None]:
        return probe_units(self.levels, i, c, self._warmed, self._parts if self.parts else None)

    def _parts(self, i: int, c: Candidate) -> int:
        return part_count(self.predicted_ms(i, c))

    # ------------------------------------------------------------ deciding

    def decide(self, budget: float | None = None, local_budget: float | None = None,
               frame_budget: float | None = None) -> Decision:
        """Per object, the cheapest choice within the error budgets (mean ꟻLIP `budget`,
        default 0.05; worst tile `local_budget`, default 0.1), or with `frame_budget` (ms)
        the most accurate whose frame fits. All of `steps()` at once."""
        work = self.steps(budget, local_budget, frame_budget)
        while True:
            try:
                next(work)
            except StopIteration as done:
                return done.value

    def steps(self, budget: float | None = None, local_budget: float | None = None,
              frame_budget: float | None = None, fallback: bool = False,
              executor: Executor | None = None) -> Work:
        """`decide()` one unit of work per `next()` (CPU units on `executor`, if given); the
        last raises StopIteration with the Decision. With `fallback`, a frame budget no
        choice fits gives each object its cheapest candidate (`within_budget` false)
        instead of an error. Budgets are checked on the first `next()` (or `peek()`)."""
        def cost(decision: Decision, work: Work) -> None:
            decision.cost_ms = work.cost_ms()

        return Work(self._plan(budget, local_budget, frame_budget, fallback), executor, cost)

    def _plan(self, budget, local_budget, frame_budget, fallback: bool
              ) -> Generator[Unit | Parallel, list, Decision]:
        """The decision's units, then the Decision: each object's its own lane (its units
        interleaved with the others', so one renders while another's ꟻLIP runs)."""
        if frame_budget is None:
            budget = check_budget(DEFAULT_BUDGET if budget is None else budget)
            local_budget = check_local_budget(DEFAULT_LOCAL_BUDGET if local_budget is None
                                              else local_budget)
        else:
            frame_budget = check_frame_budget(frame_budget)
        objects = range(len(self.ladders))
        if frame_budget is None:
            choices = yield Parallel([self._search(i, budget, local_budget) for i in objects])
            about = {"kind": "error", "flip": budget, "local": local_budget}
        else:
            choices = yield from self._within_frame(frame_budget, fallback)
            about = {"kind": "frame", "ms": frame_budget}
        return self._decision(choices, about)

    def _inside(self, i: int, c: Candidate, budget: float, local_budget: float) -> bool:
        e = self.levels.probes[(i, c)].errors
        return e["flip"] <= budget and e["local"] <= local_budget

    def _search(self, i: int, budget: float, local_budget: float
                ) -> Generator[Unit, None, Choice]:
        """Object `i`'s cheapest candidate inside both budgets (choose.lowest_within), each
        candidate it asks about probed; none inside: the most accurate probed (Phong at full
        detail always is)."""
        yield from self._probe(i, self.levels.phong_full(i))
        search = lowest_within(self.candidates(i), lambda c: self.predicted_ms(i, c))
        try:
            c = next(search)
            while True:
                yield from self._probe(i, c)
                c = search.send(self._inside(i, c, budget, local_budget))
        except StopIteration as done:
            best = done.value
        if best is not None:
            return self._choice(i, best, True)
        probed = [c for j, c in self.levels.probes if j == i]
        most = min(probed, key=lambda c: (self.error(i, c), self.predicted_ms(i, c)))
        return self._choice(i, most, False)

    def _fitting(self, i: int, frame_ms: float, fallback: bool
                 ) -> Generator[Unit, None, list[Candidate]]:
        """Object `i`'s candidates whose frame alone fits (with `fallback`, the cheapest where
        none does), each probed."""
        yield from reference_units(self.levels, i, bands=self.parts)
        cands = self.candidates(i)
        fits = [c for c in cands if self.predicted_ms(i, c) <= frame_ms]
        if not fits and not fallback:
            cheapest = min(self.predicted_ms(i, c) for c in cands)
            raise ShadelabError(f"--frame-budget {frame_ms:g}: object[{i}] alone is predicted "
                                f"at {cheapest:.2f} ms at best")
        fits = fits or cost_order(cands, lambda c: self.predicted_ms(i, c))[:1]
        for c in fits:
            yield from self._probe(i, c)
        return fits

    def _within_frame(self, frame_ms: float, fallback: bool
                      ) -> Generator[Unit | Parallel, list, list[Choice]]:
        """Per object the candidates whose frame alone fits, each probed (a lane each); then
        the picks with the smallest worst error whose frame fits."""
        fitting = yield Parallel([self._fitting(i, frame_ms, fallback)
                                  for i in range(len(self.ladders))])
        shared = self.model.frame_ms(self.levels.size, [])  # what every frame costs once
        options = [[(c, self.predicted_ms(i, c) - shared, self.error(i, c)) for c in fits]
                   for i, fits in enumerate(fitting)]
        picks = most_accurate_within(options, frame_ms - shared)
        if picks is not None:
            return [self._choice(i, c, True) for i, c in enumerate(picks)]
        if not fallback:
            least = shared + sum(min(cost for _, cost, _ in opts) for opts in options)
            raise ShadelabError(f"--frame-budget {frame_ms:g}: the cheapest choices together are "
                                f"predicted at {least:.2f} ms")
        cheapest = [cost_order(fits, lambda c, i=i: self.predicted_ms(i, c))[0]
                    for i, fits in enumerate(fitting)]
        return [self._choice(i, c, False) for i, c in enumerate(cheapest)]

    def _choice(self, i: int, c: Candidate, within: bool) -> Choice:
        lv, errors = self.ladders[i][c.level], self.errors(i, c)
        return Choice(i, self.scene.objects[i].mesh, c.mode, c.level, lv.label, c.faces,
                      errors["flip"], errors["local"], self.predicted_ms(i, c),
                      self.predicted_ms(i, self.levels.phong_full(i)), within,
                      self.levels.probes_of(i))

    def _decision(self, choices: list[Choice], about: dict) -> Decision:
        size, levels = self.levels.size, self.levels
        chosen = [levels.work(c.object, Candidate(c.mode, c.level, c.faces)) for c in choices]
        full = [levels.work(i, levels.phong_full(i)) for i in range(len(choices))]
        return Decision(choices, about, self.model.frame_ms(size, chosen),
                        self.model.frame_ms(size, full), self.model.source)

    # ------------------------------------------------------------ the result

    def chosen_scene(self, decision: Decision) -> Scene:
        """The scene with every object at its chosen level (draw it with `decision.modes`)."""
        return chosen_scene(self.scene, self.ladders, decision)

    def object_regions(self, decision: Decision) -> list[np.ndarray]:
        """Each object's pixels, drawn alone: its reference's and its chosen probe's."""
        out = []
        for c in decision.choices:
            probe = self.levels.probes.get((c.object, Candidate(c.mode, c.level, c.faces)))
            ref = self.levels.references[c.object].covered
            out.append(ref | probe.covered if probe is not None else ref)
        return out

    def release(self) -> None:
        """Free every renderer (meshes, targets, programs) this session built."""
        self.levels.release()


def chosen_scene(scene: Scene, ladders: list, decision: Decision) -> Scene:
    """`scene` with every object at the level `decision` chose for it."""
    return replace(scene, objects=[ladders[c.object][c.level].object() for c in decision.choices])


def phong_full_scene(scene: Scene, ladders: list) -> Scene:
    """`scene` with every object at its full-detail level."""
    return replace(scene, objects=[lad[-1].object() for lad in ladders])


__all__ = ["Candidate", "Choice", "Decision", "Session", "chosen_scene", "phong_full_scene"]
