"""What one probe's ꟻLIP costs: flip-evaluator's whole evaluation against the decision's
(app/adaptive/flip.py: the reference's half once, then each candidate), in CPU ms.

    python -m app.bench.auto_flip       # prints one JSON line; `bench auto` records it too
"""

from __future__ import annotations

import json
import statistics
import time

import numpy as np

ROUNDS = 5


def flip_cpu(ctx, size: tuple[int, int] = (320, 240)) -> dict:
    """Median CPU ms (of ROUNDS) of ꟻLIP of Gouraud against Phong, a close sphere at `size`."""
    from pathlib import Path

    import flip_evaluator

    from app.adaptive.flip import FlipReference
    from app.adaptive.reference import with_camera
    from app.bench.auto_scenes import auto_scene
    from app.render.renderer import Renderer
    from app.render.request import DrawRequest

    r = Renderer(ctx)
    try:
        r.load(with_camera(ctx, auto_scene("sphere", 2.5, 512.0, Path.cwd())))
        ref, test = (r.render(DrawRequest(m, size)).color for m in ("phong", "gouraud"))
    finally:
        r.release()
    out: dict[str, list[float]] = {"flip_evaluator": [], "reference_half": [], "candidate": []}
    for _ in range(ROUNDS):
        out["flip_evaluator"].append(_cpu_ms(lambda: flip_evaluator.evaluate(
            ref.astype(np.float32) / 255, test.astype(np.float32) / 255, "LDR", applyMagma=False)))
        start = time.process_time()
        half = FlipReference(ref)
        out["reference_half"].append((time.process_time() - start) * 1e3)
        out["candidate"].append(_cpu_ms(lambda h=half: h.error_map(test)))
    return {"size": list(size), **{k: statistics.median(v) for k, v in out.items()}}


def _cpu_ms(fn) -> float:
    start = time.process_time()
    fn()
    return (time.process_time() - start) * 1e3


if __name__ == "__main__":
    from app.platforms.headless import create_context

    with create_context("auto") as headless:
        print(json.dumps({s[0]: flip_cpu(headless.ctx, s) for s in ((320, 240), (640, 480))}))
