"""A progress bar with an ETA, on stderr.

Cells differ in cost by a factor of a thousand (80 faces at 160x160 against
500k faces at 1920x1080), so the ETA is not cells-left x mean-cell-time:
each cell carries an estimated cost, and the measured seconds per unit of
estimate, so far, turns what is left into seconds.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

_WIDTH = 28
_QUIET_SECONDS = 10.0  # without a terminal, one line at most this often


def clock(seconds: float) -> str:
    """Seconds as m:ss (or h:mm:ss)."""
    s = int(round(seconds))
    h, rest = divmod(s, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """Counts done work against a total estimate; prints a bar with elapsed time and ETA."""

    def __init__(self, costs: list[float], stream: TextIO | None = None) -> None:
        self.costs, self.total = costs, sum(costs)
        self.done_cost, self.done = 0.0, 0
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.perf_counter()
        self._last_print = -_QUIET_SECONDS

    def eta(self) -> float | None:
        """Seconds left, from the measured rate; None before any work is done."""
        if self.done_cost <= 0:
            return None
        elapsed = time.perf_counter() - self.start
        return elapsed / self.done_cost * (self.total - self.done_cost)

    def advance(self, label: str, cost: float | None = None) -> None:
        """Mark the next cell done and redraw; `cost` is what is left of its estimate
        after `credit` (default: all of it)."""
        self.done_cost += self.costs[self.done] if cost is None else cost
        self.done += 1
        self.show(label)

    def credit(self, cost: float, label: str) -> None:
        """Count work done towards cells not finished yet (their timing, say) and redraw."""
        self.done_cost += cost
        self.show(label)

    def show(self, label: str) -> None:
        now = time.perf_counter()
        finished = self.done == len(self.costs)
        if not self.tty and not finished and now - self._last_print < _QUIET_SECONDS:
            return
        self._last_print = now
        filled = int(_WIDTH * self.done_cost / self.total) if self.total else _WIDTH
        eta = self.eta()
        text = (f"[{'#' * filled}{'.' * (_WIDTH - filled)}] {self.done}/{len(self.costs)} cells"
                f"  {clock(now - self.start)} elapsed  ETA {clock(eta) if eta is not None else '?'}"
                f"  {label}")
        end = "\n" if finished or not self.tty else ""
        self.stream.write(("\r\x1b[K" if self.tty else "") + text + end)
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line (after an interruption)."""
        if self.tty and self.done < len(self.costs):
            self.stream.write("\n")
            self.stream.flush()
