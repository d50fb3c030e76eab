"""Running a plan of units: `Work`, one unit per `next()`, CPU units on an executor.

A plan is a generator of `Unit`s (app/adaptive/plan.py makes them). A unit with `cpu`
set touches no GL: given an executor (a viewer's worker thread), `Work` hands it over
and goes on with other lanes' units meanwhile. A plan may yield `Parallel(plans)`: those
plans run as lanes, interleaved a unit at a time, so one object's probe renders on the
drawing thread while another's ꟻLIP runs on the worker; the plan resumes with their
results, in order, once all are done. Without an executor every unit runs here, lane
after lane, which gives the same results: lanes touch different objects.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Hashable
from concurrent.futures import Executor
from dataclasses import dataclass

WAITING = "waiting"  # Work.peek() while every lane waits for the executor


@dataclass(frozen=True)
class Unit:
    """One unit of work the plan asks for: `run()` does it; `spent` is the cost it counts as;
    `cpu` units touch no GL (an executor may run them on another thread). `like` groups
    the units that cost alike."""

    kind: str
    object: int
    run: Callable[[], object]
    spent: str
    like: Hashable = None
    cpu: bool = False


@dataclass(frozen=True)
class Parallel:
    """Plans to run as lanes; the plan yielding this is sent their results, in order."""

    plans: list[Generator]


@dataclass(frozen=True)
class Step:
    """One unit done (or, `queued`, handed to the executor): its kind, object (-1: the
    session's), the wall ms it took on the calling thread, and the Unit's `like`."""

    kind: str
    object: int
    ms: float
    like: Hashable = None
    queued: bool = False


class _Lane:
    """One plan in progress: its next unit, the unit it waits for on the executor."""

    def __init__(self, plan: Generator) -> None:
        self.plan, self.unit, self.pending = plan, None, None
        self.done, self.result = False, None

    def ready(self) -> bool:
        return self.pending is None or self.pending.done()


class Work:
    """A plan in progress: `next()` does one unit and returns its Step; the last one raises
    StopIteration with the plan's result. With an `executor`, CPU units are submitted to
    it, and the Work is not `ready()` while every lane waits for one."""

    def __init__(self, plan: Generator, executor: Executor | None = None,
                 finish: Callable[[object, Work], None] | None = None) -> None:
        """`finish(result, work)` is called once with the plan's result, before it is returned
        (a decision takes its cost from the Work there)."""
        self._root, self._executor, self._finish = _Lane(plan), executor, finish
        self._lanes: list[_Lane] = []
        self._turn = 0
        self.spent: dict[str, float] = {}
        self.busy_ms = 0.0              # on the calling thread: units run there and planning
        self.jobs_ms: list[float] = []  # each unit the executor ran: its wall ms there

    def __iter__(self) -> Work:
        return self

    def ready(self) -> bool:
        """False while every unfinished lane waits for the executor."""
        return self.peek() != WAITING

    def peek(self) -> str | None:
        """The kind of the next unit; WAITING while every lane waits for the executor; None
        where the next `next()` only returns the result."""
        lane = self._lane()
        if lane is None:
            return None if self._root.done else WAITING
        return lane.unit.kind

    def peek_like(self) -> Hashable:
        """The next unit's `like` (None where it has none, or no unit is next)."""
        lane = self._lane()
        return None if lane is None else lane.unit.like

    def __next__(self) -> Step:
        lane = self._lane()
        if lane is None:
            if self._root.done:
                raise StopIteration(self._root.result)
            raise RuntimeError("every lane waits for the executor: wait until ready()")
        unit, lane.unit = lane.unit, None
        if unit.cpu and self._executor is not None:
            lane.pending = self._executor.submit(_timed, unit.run)
            lane.pending.spent = unit.spent  # type: ignore[attr-defined]
            return Step(unit.kind, unit.object, 0.0, unit.like, queued=True)
        ms = _timed(unit.run)
        self._count(unit.spent, ms)
        self.busy_ms += ms
        return Step(unit.kind, unit.object, ms, unit.like)

    def _lane(self) -> _Lane | None:
        """A lane with a unit to run now (lanes in turn), advancing plans as needed; None when
        none has (all done, or waiting)."""
        start = time.perf_counter()
        try:
            while True:
                if not self._lanes:
                    if self._advance(self._root):
                        return self._root
                    if not self._lanes:  # done, waiting, or it has just forked lanes
                        return None
                    continue
                order = self._lanes[self._turn:] + self._lanes[:self._turn]
                for lane in order:
                    if self._advance(lane):
                        self._turn = (self._lanes.index(lane) + 1) % len(self._lanes)
                        return lane
                if not all(lane.done for lane in self._lanes):
                    return None  # every lane waits for the executor
                results, self._lanes = [lane.result for lane in self._lanes], []
                self._resume(self._root, results)
        finally:
            self.busy_ms += (time.perf_counter() - start) * 1e3

    def _advance(self, lane: _Lane, value: object = None) -> bool:
        """Bring `lane` to its next unit (collecting what it waited for); whether it has one."""
        if lane.unit is not None:
            return True
        if lane.done or not lane.ready():
            return False
        if lane.pending is not None:
            pending, lane.pending = lane.pending, None
            ms = pending.result()  # raises what the unit raised
            self.jobs_ms.append(ms)
            self._count(pending.spent, ms)  # type: ignore[attr-defined]
        self._resume(lane, value)
        return lane.unit is not None

    def _resume(self, lane: _Lane, value: object) -> None:
        try:
            item = lane.plan.send(value)
        except StopIteration as done:
            lane.done, lane.result = True, done.value
            if lane is self._root and self._finish is not None:
                self._finish(done.value, self)
            return
        if isinstance(item, Parallel):
            if lane is not self._root or self._lanes:
                raise ValueError("only the top plan may fork lanes, and one set at a time")
            self._lanes, self._turn = [_Lane(p) for p in item.plans], 0
        else:
            lane.unit = item

    def _count(self, spent: str, ms: float) -> None:
        self.spent[spent] = self.spent.get(spent, 0.0) + ms

    def cost_ms(self) -> dict[str, float]:
        """Milliseconds spent per kind of cost, and in all (here and on the executor)."""
        return {**self.spent, "total": self.busy_ms + sum(self.jobs_ms)}

    def close(self) -> None:
        """Abandon the plan (a unit running on the executor finishes there, unused)."""
        for lane in self._lanes:
            lane.plan.close()
        self._root.plan.close()


def _timed(run: Callable[[], object]) -> float:
    start = time.perf_counter()
    run()
    return (time.perf_counter() - start) * 1e3


def run_all(plan: Generator) -> object:
    """Every unit of `plan` at once, here; what it returns."""
    work = Work(plan)
    while True:
        try:
            next(work)
        except StopIteration as done:
            return done.value
