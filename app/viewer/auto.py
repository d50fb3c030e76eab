"""Auto quality in the viewer (key A): each object's mode and level of detail, chosen as it
is drawn.

While the camera moves (it changed within the last STILL_AFTER seconds) the choice
answers the frame-time budget; once it is still, the error budgets at the view it
rests at (VTK's interactive and still update rates). Deciding is spread over frames:
`update()` runs the session's GL units (a build, an upload, a reference band, a part of
a probe: app/adaptive/plan.py) out of a credit of SHARE of each frame's own time, and
hands the CPU-only units (ray casts, ꟻLIP, statistics) to a worker thread, so a frame
never waits for them; the last complete choice is drawn meanwhile. A frame that shows a
held still view (app/viewer/held_view.py) hands deciding the time its redraw would have
taken (`spare_ms`). The levels live in one Session per scene; a new scene releases them.
What the HUD says of all this is app/viewer/auto_text.py.
"""

from __future__ import annotations

import collections
import copy
import math
import statistics
import time
from collections.abc import Callable
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, fields, replace

import moderngl
import numpy as np

from app.adaptive.choose import DEFAULT_BUDGET, DEFAULT_LOCAL_BUDGET
from app.adaptive.cost import CostModel, load_model
from app.adaptive.decision import Decision
from app.adaptive.session import Session
from app.adaptive.timing import single_sampled
from app.adaptive.work import Step, Work
from app.errors import ShadelabError
from app.render.renderer import Renderer
from app.scene.contract import MODES, Camera, Scene
from app.viewer.options import DEFAULT_FRAME_BUDGET
from app.viewer.scene_file import Notes

STILL_AFTER = 0.3   # seconds without a camera change before the error budgets apply
# Deciding's GL units may take, on average, this share of what a frame costs without them
# (drawing, the HUD, swapping: measured between updates), so the frame rate keeps at least
# 1 / (1 + SHARE) = 87 % of its value without auto, less what the worker's CPU takes. A
# unit runs while the credit is positive; one that overruns it is paid back by the next frames.
SHARE = 0.15
REST_FRAMES = 5     # the rest of a frame is the median of the last this many
CREDIT_FRAMES = 3   # the most frames' credit that saves up


def worker() -> Executor:
    """The thread the CPU-only units run on: one, at the drawing's priority (a lower one
    kept the frame rate no better and let a loaded machine starve it: docs/adaptive.md)."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="auto-worker")


@dataclass(frozen=True)
class Target:
    """What a decision answers: its budget kind, the scene's edits, and (error) the view."""

    kind: str        # "frame" | "error"
    edits: tuple
    view: tuple      # the camera and size for "error"; the size only for "frame"


def view_key(camera: Camera, size: tuple[int, int]) -> tuple:
    return (tuple(camera.eye), tuple(camera.target), tuple(camera.up), camera.fov_y,
            camera.near, camera.far, tuple(size))


def edits_key(scene: Scene) -> tuple:
    """The lights and materials the viewer edits in place (a probe depends on them): their
    fields' values, arrays as bytes (repr of the arrays cost milliseconds every frame)."""
    return tuple(_values(x) for x in (*scene.lights, *(o.material for o in scene.objects)))


def _values(item: object) -> tuple:
    return tuple(np.asarray(v).tobytes() if isinstance(v, np.ndarray) else v
                 for v in (getattr(item, f.name) for f in fields(item)))


class AutoQuality:
    """The viewer's side of adaptive quality: the session, the decision in progress (GL
    units out of each frame's credit, CPU units on the worker), and the renderer drawing
    the last complete decision."""

    def __init__(self, ctx: moderngl.Context, shader_dir=None, budget: float = DEFAULT_BUDGET,
                 frame_budget: float = DEFAULT_FRAME_BUDGET, local_budget: float = DEFAULT_LOCAL_BUDGET,
                 model: CostModel | None = None, executor: Executor | None = None,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        """`executor` runs the CPU units (None: a worker thread of its own, made when first
        needed); `clock` (seconds) measures the frame's own time the credit is a share of."""
        self.ctx, self.shader_dir = ctx, shader_dir
        self.budget, self.frame_budget, self.local_budget = budget, frame_budget, local_budget
        self.model = model or load_model(ctx.info["GL_RENDERER"])
        self._executor, self._own_executor, self.clock = executor, executor is None, clock
        self.session: Session | None = None
        self.decision: Decision | None = None  # the one drawn
        self.renderer: Renderer | None = None  # draws `decision`
        self.moving = False
        self.message = ""
        self.steps: list[Step] = []      # of the decision in progress (or the last one)
        self.frame_steps = 0             # units of work the last update did
        self.frame_ms: list[float] = []  # deciding ms of each frame of that decision
        self.credit = 0.0                # ms of GL units the next frames may still spend
        self._scene: Scene | None = None
        self._work: Work | None = None
        self._working_for: Target | None = None
        self._done: dict[Target, Decision | None] = {}  # None: that decision failed
        self._drawn_levels: tuple | None = None
        self._view: tuple | None = None
        self._moved_at = float("-inf")
        self._last_update: tuple[float, float] | None = None  # (clock, its ms)
        self._rest_ms: collections.deque[float] = collections.deque(maxlen=REST_FRAMES)
        self.spare_ms = 0.0

    @property
    def deciding(self) -> str | None:
        """The budget kind of the decision in progress, if any."""
        return self._working_for.kind if self._work is not None else None

    @property
    def waiting(self) -> bool:
        """Whether the decision in progress waits for the worker."""
        return self._work is not None and not self._work.ready()

    @property
    def rest_known(self) -> bool:
        """Whether `rest_ms` is a median of REST_FRAMES measured frames yet."""
        return len(self._rest_ms) == REST_FRAMES

    @property
    def update_ms(self) -> float:
        """What the last `update()` took (its GL units of deciding), by its clock."""
        return self._last_update[1] if self._last_update is not None else 0.0

    @property
    def rest_ms(self) -> float:
        """What a frame costs besides deciding (median of the last few; the frame budget
        before one is measured)."""
        return statistics.median(self._rest_ms) if self._rest_ms else self.frame_budget

    def executor(self) -> Executor:
        if self._executor is None:
            self._executor = worker()
        return self._executor

    def update(self, scene: Scene, camera: Camera, size: tuple[int, int], now: float,
               spare_ms: float = 0.0) -> None:
        """Before a frame: note camera motion, then spend this frame's credit on deciding
        (the clock since the last update, less that update's own, is the rest of a frame),
        plus `spare_ms` the frame does not spend on drawing."""
        start = self.clock()
        if self._last_update is not None:
            self._rest_ms.append(max(0.0, (start - self._last_update[0]) * 1e3 - self._last_update[1]))
        self.spare_ms = spare_ms
        try:
            self._update(scene, camera, size, now)
        finally:
            self._last_update = (start, (self.clock() - start) * 1e3)

    def _update(self, scene: Scene, camera: Camera, size: tuple[int, int], now: float) -> None:
        self.frame_steps = 0
        if scene is not self._scene:
            self.release(keep_worker=True)
            self._scene = scene
        view = view_key(camera, size)
        if self._view is not None and view != self._view:
            self._moved_at = now
        self._view = view
        self.moving = now - self._moved_at < STILL_AFTER
        target = self._target(scene, view)
        if target in self._done:
            self._stop_work()
            if self._done[target] is not None and self._done[target] is not self.decision:
                self._draw(self._done[target])
            return
        if self._working_for != target:
            self._start(scene, camera, size, target)
        else:
            self._step(target)

    def _target(self, scene: Scene, view: tuple) -> Target:
        if self.moving:  # frame time barely depends on the view: one choice per size
            return Target("frame", edits_key(scene), view[-1:])
        return Target("error", edits_key(scene), view)

    def _start(self, scene: Scene, camera: Camera, size: tuple[int, int], target: Target) -> None:
        """A new decision at this view; the session is made first, in a frame of its own."""
        self._stop_work()
        self.frame_steps = 1
        if self.session is None:
            try:
                # single-sampled, as the viewer draws auto's choice (app/viewer/compose.py)
                seen = single_sampled(replace(scene, camera=copy.deepcopy(camera)))
                self.session = Session(self.ctx, seen, size,
                                       self.model, shader_dir=self.shader_dir, parts=True)
            except ShadelabError as exc:
                self._fail(target, exc)
            return
        self.session.set_view(camera, size)
        kwargs = ({"frame_budget": self.frame_budget} if target.kind == "frame" else
                  {"budget": self.budget, "local_budget": self.local_budget})
        self._work = self.session.steps(fallback=True, executor=self.executor(), **kwargs)
        self._working_for = target
        self.steps, self.frame_ms, self.frame_steps = [], [], 0
        self.credit = SHARE * self.rest_ms
        self._step(target)

    def _step(self, target: Target) -> None:
        """GL units while the credit lasts and the worker is not busy; the decision once done."""
        start = self.clock()
        # waiting for the worker saves up at most a few frames' credit: no burst of units;
        # a held view's spare time is this frame's only
        share = SHARE * self.rest_ms
        self.credit = min(self.credit + share, CREDIT_FRAMES * share) + self.spare_ms
        try:
            ran = 0
            while self.credit > 0 and self._work.ready():
                if ran and self._predict(self._work.peek(), self._work.peek_like()) > self.credit:
                    break  # it would overrun this frame's credit: the next frame starts with it
                step = next(self._work)
                ran += 1
                self.frame_steps += 1
                self.steps.append(step)
                self.credit -= step.ms
        except StopIteration as done:
            self._stop_work()
            for old in [t for t in self._done if t.kind == "error"]:  # one still view kept
                del self._done[old]
            self._done[target] = done.value
            self.message = ""
            self.credit = 0.0
            self._draw(done.value)
        except ShadelabError as exc:
            self._fail(target, exc)
        finally:
            self.frame_ms.append((self.clock() - start) * 1e3)

    def _predict(self, kind: str | None, like: object) -> float:
        """A unit's ms on this thread: the most the last 4 like it took (else of its kind;
        inf when none has run yet: a build, a compile)."""
        same = [s.ms for s in self.steps if s.kind == kind and s.like == like][-4:] or \
            [s.ms for s in self.steps if s.kind == kind][-4:]
        return max(same) if same else math.inf

    def _fail(self, target: Target, exc: ShadelabError) -> None:
        self._stop_work()
        self._done[target] = None
        self.message = f"auto: {exc}"

    def _stop_work(self) -> None:
        if self._work is not None:
            self._work.close()
        self._work, self._working_for = None, None

    def _draw(self, decision: Decision) -> None:
        """Draw `decision` from now on; a renderer is loaded only when its levels change, and
        draws the session's own meshes of them (the session outlives it: `release`)."""
        levels = tuple(c.level for c in decision.choices)
        if levels != self._drawn_levels:
            r = Renderer(self.ctx, self.shader_dir)
            try:  # the session's levels, built, uploaded and drawn already: nothing to build
                built = [self.session.renderer(c.object, c.level).gpu_meshes[0]
                         for c in decision.choices]
                r.load(self.session.chosen_scene(decision), borrow=built)
            except ShadelabError as exc:
                r.release()
                self.message = f"auto: {exc}"
                return
            if self.renderer is not None:
                self.renderer.release()
            self.renderer, self._drawn_levels = r, levels
        self.decision = decision

    def drawn_scene(self, scene: Scene) -> tuple[Scene, str, Notes] | None:
        """What `E` saves while a decision is drawn: `scene` with each built-in at its chosen
        tessellation (a mesh file stays the file: the format has no decimation field, so
        its level is a comment), the scene's mode (the objects' own where they agree,
        else the most common, ties to the most accurate) and a comment per object."""
        if self.drawing() is None:
            return None
        modes = self.decision.modes
        mode = max(MODES, key=lambda m: (modes.count(m), MODES.index(m)))
        objects, notes = [], Notes(header=[
            f"Auto quality (A) chose each object's mode and level of detail "
            f"({_budget_text(self.decision.budget)}), as drawn; [render] mode is {mode}."])
        for c, obj in zip(self.decision.choices, scene.objects, strict=True):
            level = self.session.ladders[c.object][c.level]
            keep = obj.mesh_path() is not None  # decimated copies live in a cache
            objects.append(obj if keep else replace(obj, params=level.object().params))
            line = (f"auto: {c.mode}, level {c.lod!r} ({c.faces} faces), predicted FLIP "
                    f"{c.predicted_error:.3f}, worst tile {c.predicted_local:.3f}")
            more = ([f"this object was drawn in {c.mode}: the format has one mode per scene"]
                    if c.mode != mode else [])
            if keep and c.level != len(self.session.ladders[c.object]) - 1:
                more.append(f"drawn decimated ({c.lod} of its faces, fast-simplification); the "
                            "format has no decimation field, so this file draws the full mesh")
            notes.objects.append([line, *more])
        return replace(scene, objects=objects), mode, notes

    def drawing(self) -> tuple[Renderer, tuple[str, ...]] | None:
        """The renderer and per-object modes to draw, once a decision is complete."""
        if self.renderer is None or self.decision is None:
            return None
        return self.renderer, self.decision.modes

    def release(self, keep_worker: bool = False) -> None:
        """Free the levels, references and drawn renderer (the scene changed, or auto is off);
        and, unless `keep_worker`, stop a worker thread of its own."""
        self._stop_work()
        if self.renderer is not None:
            self.renderer.release()
        if self.session is not None:
            self.session.release()
        if not keep_worker and self._own_executor and self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)  # never block a frame
            self._executor = None
        self.session, self.renderer, self.decision, self._scene = None, None, None, None
        self._drawn_levels, self._done, self.steps, self.frame_ms = None, {}, [], []
        self._view, self._moved_at, self.moving = None, float("-inf"), False
        self._last_update, self.credit = None, 0.0
        self._rest_ms.clear()


def _budget_text(budget: dict) -> str:
    if budget["kind"] == "frame":
        return f"frame budget {budget['ms']:g} ms, camera moving"
    return f"error budget: mean FLIP {budget['flip']:g}, worst tile {budget['local']:g}, camera still"
