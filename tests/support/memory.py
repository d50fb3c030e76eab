"""Memory growth as a slope, not a total: resident memory sampled after each of several
blocks of calls, fitted against the number of calls by least squares.

A total (RSS after minus before) is at the mercy of the allocator: one arena grown or
returned, one page of a cache touched, moves it by megabytes either way. A leak is
what grows with every call, so the slope over many blocks is what a test bounds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

PAGE = 4096


def rss() -> int:
    """This process's resident set size in bytes (Linux)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE


def growth_per_call(call: Callable[[], object], blocks: int = 8, per_block: int = 25,
                    warmup: int = 20) -> float:
    """Bytes of resident memory per call of `call`: the least-squares slope of RSS, sampled
    after each block, against the calls made; after `warmup` calls (caches, first compiles)."""
    for _ in range(warmup):
        call()
    calls, sizes = [], []
    for block in range(1, blocks + 1):
        for _ in range(per_block):
            call()
        calls.append(block * per_block)
        sizes.append(rss())
    return float(np.polyfit(calls, sizes, 1)[0])
