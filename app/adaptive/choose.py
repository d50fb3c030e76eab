"""The decision, without GL: candidates, a cost model, and the two budgets.

Per object a candidate is a (mode, level of detail). Its cost is predicted by
a per-mode line in face count, fitted through two timed levels (at a fixed
view and size a mode's fragment work is nearly fixed, its vertex work grows
with the faces). Its error is measured by a probe render against the
reference, at the target view and size, only when needed:

- error budget: probe in order of predicted cost, stop at the first within it;
- frame budget: probe what fits alone, then the smallest worst-object error
  whose cheapest picks fit together.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from app.errors import ShadelabError
from app.scene.contract import MODES

DEFAULT_BUDGET = 0.05  # mean ꟻLIP over each object's pixels


@dataclass(frozen=True)
class Candidate:
    """One way to draw one object."""

    mode: str
    level: int
    faces: int


@dataclass(frozen=True)
class CostModel:
    """Predicted frame milliseconds of an object drawn alone: per mode, a + b * faces."""

    lines: dict[str, tuple[float, float]]

    @classmethod
    def through(cls, samples: dict[str, list[tuple[int, float]]]) -> CostModel:
        """The line of each mode through its (faces, ms) samples (least squares; one sample:
        flat)."""
        lines = {}
        for mode, points in samples.items():
            xs, ys = [float(f) for f, _ in points], [ms for _, ms in points]
            mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
            var = sum((x - mx) ** 2 for x in xs)
            slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / var if var else 0.0
            slope = max(slope, 0.0)  # noise must not make more faces cheaper
            lines[mode] = (my - slope * mx, slope)
        return cls(lines)

    def predict(self, c: Candidate) -> float:
        a, b = self.lines[c.mode]
        return a + b * c.faces


def check_budget(budget: float) -> float:
    """An error budget must be a mean ꟻLIP: finite, above 0, at most 1."""
    if not (isinstance(budget, int | float) and math.isfinite(budget) and 0.0 < budget <= 1.0):
        raise ShadelabError(f"--budget {_typed(budget)}: must be a finite mean ꟻLIP in (0, 1] "
                            f"(default {DEFAULT_BUDGET:g})")
    return float(budget)


def check_frame_budget(ms: float) -> float:
    """A frame budget must be finite milliseconds above 0."""
    if not (isinstance(ms, int | float) and math.isfinite(ms) and ms > 0.0):
        raise ShadelabError(f"--frame-budget {_typed(ms)}: must be finite milliseconds above 0")
    return float(ms)


def _typed(value: object) -> str:
    """A number as a user types it (-5, not -5.0)."""
    return f"{value:g}" if isinstance(value, int | float) else repr(value)


def cost_order(candidates: list[Candidate], cost: Callable[[Candidate], float]) -> list[Candidate]:
    """Cheapest first; ties broken by mode then level, so equal inputs give equal orders."""
    return sorted(candidates, key=lambda c: (cost(c), MODES.index(c.mode), c.level))


def cheapest_within(candidates: list[Candidate], cost: Callable[[Candidate], float],
                    error: Callable[[Candidate], float], budget: float
                    ) -> tuple[Candidate, bool]:
    """The cheapest candidate whose error is within `budget`, probing in cost order, and
    True; or, when none is, the most accurate (every candidate probed) and False."""
    probed = []
    for c in cost_order(candidates, cost):
        e = error(c)
        if e <= budget:
            return c, True
        probed.append((e, cost(c), c))
    return min(probed, key=lambda t: (t[0], t[1]))[2], False


def most_accurate_within(options: list[list[tuple[Candidate, float, float]]], frame_budget: float
                         ) -> list[Candidate] | None:
    """Per object, (candidate, cost, error) options in; the picks with the smallest worst
    error whose summed cost fits `frame_budget`, cheapest for that error; None if none fits."""
    for limit in sorted({e for opts in options for _, _, e in opts}):
        picks = []
        for opts in options:
            fitting = [(cost, c) for c, cost, e in opts if e <= limit]
            if not fitting:
                break
            picks.append(min(fitting, key=lambda t: (t[0], MODES.index(t[1].mode), t[1].level)))
        if len(picks) == len(options) and sum(cost for cost, _ in picks) <= frame_budget:
            return [c for _, c in picks]
    return None
