"""Auto quality in the viewer (key A): each object's mode and level of detail, chosen as it
is drawn.

While the camera moves (it changed within the last STILL_AFTER seconds) the
choice answers the frame-time budget; once it is still, the error budget at the
view it rests at (VTK's interactive and still update rates). Deciding is spread
over frames: `update()` runs units of the session's decision (a build, a timed
frame or part of one, a band of a reference, a part of a probe, a ꟻLIP tile:
app/adaptive/session.py `Session.steps`) while the next is predicted to fit the
frame's slice, at least one, and the last complete choice is drawn meanwhile.
The levels live in one Session per scene; a new scene releases them. Auto works
single-sampled: its timings, its probes and the choice the viewer draws (the view's
multisampling is off while it is on).
"""

from __future__ import annotations

import collections
import copy
import statistics
import time
from collections.abc import Hashable
from dataclasses import dataclass, replace

import moderngl

from app.adaptive.choose import DEFAULT_BUDGET
from app.adaptive.session import Decision, Session, Step, Timer, Work
from app.errors import ShadelabError
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.contract import MODES, Camera, Scene
from app.viewer.options import DEFAULT_FRAME_BUDGET
from app.viewer.scene_file import Notes

AUTO_OBJECTS = 4             # per-object lines of the HUD's details; more objects are counted
STILL_AFTER = 0.3            # seconds without a camera change before the error budget applies
TIMING_FRAMES = 3            # timed frames per (level, mode), each a unit of work of its own
# Of what the rest of a frame (drawing, the HUD, swapping: measured between updates) leaves
# of the frame budget, what a frame may spend deciding: half while the camera moves, three
# quarters once it is still (nobody is steering; the quarter left absorbs a unit that runs
# past its prediction); never under SLICE_FLOOR of the budget, so deciding goes on when the
# frame alone fills it.
SLICE_SHARE = {"moving": 0.5, "still": 0.75}
SLICE_FLOOR = 0.25
REST_FRAMES = 5              # the rest of a frame is the median of the last this many
PREDICT_FROM = 4             # a unit is predicted from the last this many of its kind


class OwnFrames:
    """A Timer on the viewer's context: each renderer in each mode drawn `frames` times
    offscreen at `size` (clear, draw, finish); the median wall ms of each. With `part`
    (Renderer.draw's), one part of one frame: part 0 clears, and the parts of a frame,
    timed in a row, sum to it. The session warms each renderer up (its first draw in a
    mode) before timing it."""

    def __init__(self, ctx: moderngl.Context, frames: int = 1) -> None:
        self.ctx, self.frames = ctx, frames
        self.size = (1, 1)
        self._fbo: tuple | None = None  # (size, framebuffer, its renderbuffers)

    def __call__(self, renderers: dict[Hashable, Renderer], modes: tuple, camera: Camera | None = None,
                 part: tuple[int, int] = (0, 1)) -> dict[Hashable, dict[str, float]]:
        if part != (0, 1) and self.frames != 1:
            raise ValueError("a part of a frame is timed once: frames must be 1")
        fbo = self._framebuffer()
        return {key: {m: self._median(fbo, r, DrawRequest(m, self.size, camera, part=part))
                      for m in modes}
                for key, r in renderers.items()}

    def overhead(self, renderer: Renderer, camera: Camera | None = None) -> float:
        """The median ms of a frame drawing one face of each of `renderer`'s objects at
        `size`: what every frame costs however little it draws."""
        faces = max(1, min(g.face_count for g in renderer.gpu_meshes))
        request = DrawRequest(MODES[0], self.size, camera, part=(0, faces))
        return self._median(self._framebuffer(), renderer, request, frames=5)

    def _framebuffer(self) -> moderngl.Framebuffer:
        """One offscreen framebuffer at `size`, kept while the size stays."""
        if self._fbo is None or self._fbo[0] != self.size:
            self.release()
            parts = [self.ctx.renderbuffer(self.size, 4), self.ctx.depth_renderbuffer(self.size)]
            self._fbo = (self.size, self.ctx.framebuffer([parts[0]], parts[1]), parts)
        return self._fbo[1]

    def release(self) -> None:
        if self._fbo is not None:
            for obj in (self._fbo[1], *self._fbo[2]):
                obj.release()
        self._fbo = None

    def _median(self, fbo: moderngl.Framebuffer, r: Renderer, request: DrawRequest,
                frames: int | None = None) -> float:
        fbo.use()
        times = []
        for _ in range(frames or self.frames):
            start = time.perf_counter()
            if request.part[0] == 0:
                fbo.clear(depth=1.0)
            r.draw(request)
            self.ctx.finish()
            times.append((time.perf_counter() - start) * 1e3)
        return statistics.median(times)


@dataclass(frozen=True)
class Target:
    """What a decision answers: its budget kind, the scene's edits, and (error) the view."""

    kind: str        # "frame" | "error"
    edits: str
    view: tuple      # the camera and size for "error"; the size only for "frame"


@dataclass(frozen=True)
class AutoText:
    """What the HUD says of auto quality: `summary`, at most two lines (the budget in force,
    the choice drawn, the work in progress; a failure), and `details`, a line per object."""

    summary: tuple[str, ...]
    details: tuple[str, ...] = ()


def auto_text(auto: AutoQuality, single_view: bool) -> AutoText:
    """The HUD's auto lines, written here only (the HUD places them, never rewords them)."""
    if not single_view:
        return AutoText(("auto (A): paused (single view only)",))
    budget = (f"frame budget {auto.frame_budget:g} ms (moving)" if auto.moving
              else f"FLIP budget {auto.budget:g} (still)")
    d = auto.decision
    drawn = f", {d.budget['kind']} choice {d.predicted_frame_ms:.1f} ms" if d else ", no choice yet"
    if d is not None and auto.deciding:  # the details are the last choice, not this view's
        drawn = f", drawing the last {d.budget['kind']} choice ({d.predicted_frame_ms:.1f} ms)"
    work = ""
    if auto.deciding:
        last = auto.steps[-1] if auto.steps else None
        work = f", deciding: step {len(auto.steps)}" + (f" {last.kind} {last.ms:.0f} ms"
                                                         if last else "")
    summary = [f"auto (A): {budget}{drawn}{work}"]
    if auto.message:
        summary.append("!" + auto.message)  # the HUD's error prefix (app/viewer/text.py)
    details = [_choice_line(ch) for ch in d.choices[:AUTO_OBJECTS]] if d else []
    if d is not None and len(d.choices) > AUTO_OBJECTS:
        details.append(f"  ... {len(d.choices) - AUTO_OBJECTS} more objects")
    return AutoText(tuple(summary), tuple(details))


def _choice_line(ch) -> str:
    names = {"flat": "flat", "gouraud": "Gouraud", "phong": "Phong"}
    over = "" if ch.within_budget else " over budget"
    return (f"  {ch.object} {ch.mesh.split('/')[-1]}: {names[ch.mode]}, {ch.lod}, "
            f"{ch.faces:,} f, FLIP {ch.predicted_error:.3f}, {ch.predicted_ms:.1f} ms{over}")


def _budget_text(budget: dict) -> str:
    if budget["kind"] == "frame":
        return f"frame budget {budget['ms']:g} ms, camera moving"
    return f"error budget: mean FLIP {budget['flip']:g}, camera still"


def view_key(camera: Camera, size: tuple[int, int]) -> tuple:
    return (tuple(camera.eye), tuple(camera.target), tuple(camera.up), camera.fov_y,
            camera.near, camera.far, tuple(size))


def edits_key(scene: Scene) -> str:
    """The lights and materials the viewer edits in place (a probe depends on them)."""
    return repr((scene.lights, [o.material for o in scene.objects]))


class AutoQuality:
    """The viewer's side of adaptive quality: the session, the decision in progress (a
    slice of each frame), and the renderer drawing the last complete decision."""

    def __init__(self, ctx: moderngl.Context, shader_dir=None, budget: float = DEFAULT_BUDGET,
                 frame_budget: float = DEFAULT_FRAME_BUDGET) -> None:
        self.ctx, self.shader_dir = ctx, shader_dir
        self.budget, self.frame_budget = budget, frame_budget
        self.own_timer = OwnFrames(ctx)
        self.timer: Timer = self.own_timer  # tests give a deterministic one
        self.session: Session | None = None
        self.decision: Decision | None = None  # the one drawn
        self.renderer: Renderer | None = None  # draws `decision`
        self.moving = False
        self.message = ""
        self.steps: list[Step] = []  # of the decision in progress (or the last one)
        self.frame_steps = 0         # units of work the last update did
        self.frame_ms: list[float] = []  # deciding ms of each frame of that decision
        # a unit kind's last PREDICT_FROM costs: the next is predicted at their maximum
        self._recent: dict[Hashable, collections.deque[float]] = {}  # by kind, (kind, like)
        self._scene: Scene | None = None
        self._work: Work | None = None
        self._working_for: Target | None = None
        self._done: dict[Target, Decision | None] = {}  # None: that decision failed
        self._drawn_levels: tuple | None = None
        self._view: tuple | None = None
        self._moved_at = float("-inf")
        self._last_update: tuple[float, float] | None = None  # (perf_counter, its ms)
        self._rest_ms: collections.deque[float] = collections.deque(maxlen=REST_FRAMES)

    @property
    def deciding(self) -> str | None:
        """The budget kind of the decision in progress, if any."""
        return self._working_for.kind if self._work is not None else None

    @property
    def slice_ms(self) -> float:
        """What a frame may spend deciding: its share of what the rest of the frame leaves of
        the budget (the share left over absorbs a unit that runs past its prediction), at
        least SLICE_FLOOR of the budget."""
        share = SLICE_SHARE["moving" if self.moving else "still"]
        rest = statistics.median(self._rest_ms) if self._rest_ms else 0.0
        return max(SLICE_FLOOR * self.frame_budget, share * (self.frame_budget - rest))

    def update(self, scene: Scene, camera: Camera, size: tuple[int, int], now: float) -> None:
        """Before a frame: note camera motion, then do this frame's slice of deciding work
        (the wall time since the last update, less that update's own, is the rest of a
        frame: what the slice leaves room for)."""
        start = time.perf_counter()
        if self._last_update is not None:
            self._rest_ms.append(max(0.0, (start - self._last_update[0]) * 1e3
                                     - self._last_update[1]))
        try:
            self._update(scene, camera, size, now)
        finally:
            self._last_update = (start, (time.perf_counter() - start) * 1e3)

    def _update(self, scene: Scene, camera: Camera, size: tuple[int, int], now: float) -> None:
        self.frame_steps = 0
        if scene is not self._scene:
            self.release()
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
                # single-sampled: what auto times, probes and the viewer then draws
                one_sample = replace(scene.render, samples=0)
                self.session = Session(self.ctx, replace(scene, camera=copy.deepcopy(camera),
                                                         render=one_sample),
                                       size, self.timer, timing_frames=TIMING_FRAMES,
                                       shader_dir=self.shader_dir)
            except ShadelabError as exc:
                self._fail(target, exc)
            return
        self.session.set_view(camera, size)
        self.own_timer.size = tuple(size)
        kwargs = {"frame_budget": self.frame_budget} if target.kind == "frame" else \
            {"budget": self.budget}
        self._work, self._working_for = self.session.steps(fallback=True, **kwargs), target
        self.steps, self.frame_ms, self.frame_steps = [], [], 0
        self._step(target)

    def _step(self, target: Target) -> None:
        """Units of work until the slice is spent (at least one); the decision once done."""
        start = time.perf_counter()
        try:
            self._slice(start)
        except StopIteration as done:
            self._stop_work()
            for old in [t for t in self._done if t.kind == "error"]:  # one still view kept
                del self._done[old]
            self._done[target] = done.value
            self.message = ""
            self._draw(done.value)
        except ShadelabError as exc:
            self._fail(target, exc)
        finally:
            self.frame_ms.append((time.perf_counter() - start) * 1e3)

    def _slice(self, start: float) -> None:
        """Run units while the next one is predicted to fit the slice; the first always runs
        (StopIteration: the decision is complete, in a frame that did nothing else)."""
        while True:
            kind = self._work.peek()
            if self.frame_steps:
                left = self.slice_ms - (time.perf_counter() - start) * 1e3
                if kind is None or self._prediction(kind, self._work.peek_like()) > left:
                    return
            step = next(self._work)
            self.frame_steps += 1
            self.steps.append(step)
            for group in {step.kind, (step.kind, step.like)}:
                self._recent.setdefault(group, collections.deque(maxlen=PREDICT_FROM)
                                        ).append(step.ms)

    def _prediction(self, kind: str, like) -> float:
        """What the next unit is predicted to take: the most the last few units alike took
        (a timed frame: the same object, level and mode's; else its kind's: a band across
        the object's middle costs more than one above it); unknown before the first."""
        if like is not None:
            recent = self._recent.get((kind, like))  # a frame never timed: unknown
        else:
            recent = self._recent.get(kind)
        return max(recent) if recent else float("inf")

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
            line = f"auto: {c.mode}, level {c.lod!r} ({c.faces} faces), predicted FLIP " \
                   f"{c.predicted_error:.3f}"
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

    def release(self) -> None:
        """Free the levels, references and drawn renderer (the scene changed, or auto is off)."""
        self._stop_work()
        if self.renderer is not None:
            self.renderer.release()
        if self.session is not None:
            self.session.release()
        self.own_timer.release()
        self.session, self.renderer, self.decision, self._scene = None, None, None, None
        self._drawn_levels, self._done, self.steps, self.frame_ms = None, {}, [], []
        self._view, self._moved_at, self.moving = None, float("-inf"), False
        self._last_update = None
        self._rest_ms.clear()
