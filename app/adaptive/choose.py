"""The decision, without GL: candidates, budgets, and the searches over them.

Per object a candidate is a (mode, level of detail). Its cost is predicted by the
cost model (app/adaptive/cost.py): arithmetic, so equal inputs give equal orders.
Its error is measured by a probe render against the reference, at the target view
and size, only when a search asks for it:

- error budget: per mode, the lowest level inside the budget, by bisection over the
  levels cheaper than the best found so far (a mode's error falls as its level
  rises; its cost rises); the cheapest of those;
- frame budget: probe what fits alone, then the smallest worst-object error whose
  cheapest picks fit together.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass

from app.errors import ShadelabError
from app.scene.contract import MODES

DEFAULT_BUDGET = 0.05        # mean ꟻLIP over each object's pixels
DEFAULT_LOCAL_BUDGET = 0.1   # its worst tile, above Phong at full detail (app/adaptive/error.py)
SEARCH_ORDER = ("phong", "gouraud", "flat")  # the mode likeliest to meet a tight budget first


@dataclass(frozen=True)
class Candidate:
    """One way to draw one object."""

    mode: str
    level: int
    faces: int


def check_budget(budget: float, option: str = "--budget", default: float = DEFAULT_BUDGET) -> float:
    """An error budget must be a ꟻLIP: finite, above 0, at most 1."""
    if not (isinstance(budget, int | float) and math.isfinite(budget) and 0.0 < budget <= 1.0):
        raise ShadelabError(f"{option} {_typed(budget)}: must be a finite ꟻLIP in (0, 1] "
                            f"(default {default:g})")
    return float(budget)


def check_local_budget(budget: float) -> float:
    """A local bound is checked as an error budget is."""
    return check_budget(budget, "--local-budget", DEFAULT_LOCAL_BUDGET)


def check_frame_budget(ms: float) -> float:
    """A frame budget must be finite milliseconds above 0."""
    if not (isinstance(ms, int | float) and math.isfinite(ms) and ms > 0.0):
        raise ShadelabError(f"--frame-budget {_typed(ms)}: must be finite milliseconds above 0")
    return float(ms)


def _typed(value: object) -> str:
    """A number as a user types it (-5, not -5.0)."""
    return f"{value:g}" if isinstance(value, int | float) else repr(value)


def order_key(c: Candidate, cost: Callable[[Candidate], float]) -> tuple[float, int, int]:
    """Cheapest first; ties broken by mode then level, so equal inputs give equal orders."""
    return cost(c), MODES.index(c.mode), c.level


def cost_order(candidates: list[Candidate], cost: Callable[[Candidate], float]) -> list[Candidate]:
    return sorted(candidates, key=lambda c: order_key(c, cost))


def lowest_within(candidates: list[Candidate], cost: Callable[[Candidate], float]
                  ) -> Generator[Candidate, bool, Candidate | None]:
    """The cheapest candidate inside the budgets: yields the candidates it needs judged and
    is sent whether each is inside; returns the cheapest found inside, or None.

    Per mode (SEARCH_ORDER), a bisection for the lowest level inside, over that mode's
    levels cheaper than the best found so far. Exact where a mode's error does not rise
    with its level; a level probed twice is the caller's to remember."""
    best: Candidate | None = None
    for mode in SEARCH_ORDER:
        bar = order_key(best, cost) if best is not None else (math.inf, 0, 0)
        levels = sorted((c for c in candidates if c.mode == mode and order_key(c, cost) < bar),
                        key=lambda c: c.level)
        lo, hi = 0, len(levels)
        while lo < hi:
            mid = (lo + hi) // 2
            if (yield levels[mid]):
                hi = mid
            else:
                lo = mid + 1
        if lo < len(levels):
            best = levels[lo]
    return best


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
