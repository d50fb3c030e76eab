"""Measure the numerical limits docs/numerics.md states (a script, not a test).

    .venv/bin/python tests/oracles/measure_numerics.py            # all, ~1 minute on llvmpipe
    .venv/bin/python tests/oracles/measure_numerics.py far scale  # some

- far: the test scene of test_numerics.shifted_scene (objects, lights and camera
  translated by an offset along (1, 0.7, -0.4)) at 160x120, each mode, against the
  same scene at the origin: the largest 8-bit difference and the share of pixels
  within 1/255 and within the suite's tolerance (2/255 for 99.5 %).
- scale: test_numerics.scaled_scene(s) (everything times s) against s = 1, and a
  sphere with one axis scaled by s against the reference (the suite's check).
- depth: the smallest separation of two planes 5 from the eye that the depth test
  resolves (either drawing order), for tiny near and huge far, against the
  prediction z²/(near·2^24) of a 24-bit depth buffer.
- size: the largest image the driver renders (Renderer.max_size).

Prints Markdown tables; the machine's GL renderer and CPU count come first.
"""

import os
import sys
from pathlib import Path

import numpy as np

# Run as a script: the repository root on sys.path, for `tests.support` as in the suite.
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from app.errors import SceneError  # noqa: E402
from app.platforms.headless import create_context  # noqa: E402
from app.reference.lighting import to_8bit  # noqa: E402
from app.render.renderer import Renderer  # noqa: E402
from tests.oracles import test_numerics as tn  # noqa: E402
from tests.support import numerics as ns  # noqa: E402

MODES = tn.MODES
FAR_SIZE = (160, 120)


def images(renderer, scene, size):
    renderer.load(scene)
    out = {}
    for mode in MODES:
        t = ns.render_float(renderer, mode, size)
        assert t.all_finite(), f"NaN/Inf in {mode}"
        out[mode] = to_8bit(t.color).astype(int)
    return out


def compare(a, b) -> str:
    diff = np.abs(a - b).max(axis=-1)
    return f"{diff.max()} / {np.mean(diff <= 1):.2%} / {np.mean(diff <= ns.TOL):.2%}"


def measure_far(renderer) -> None:
    print("\n### Far from the origin (160x120; max diff / within 1 / within 2, vs the origin image)\n")
    print("| offset | " + " | ".join(MODES) + " |")
    print("|---|" + "---|" * len(MODES))
    origin = images(renderer, tn.shifted_scene(0.0, FAR_SIZE), FAR_SIZE)
    for offset in [10.0 ** k for k in range(3, 14)] + [1e14, 2e14, 5e14, 1e15, 1e16, 1e17]:
        try:
            scene = tn.shifted_scene(offset, FAR_SIZE)
        except SceneError as e:
            print(f"| {offset:g} | rejected at load: {e.key}: {e.message} |")
            continue
        got = images(renderer, scene, FAR_SIZE)
        print(f"| {offset:g} | " + " | ".join(compare(got[m], origin[m]) for m in MODES) + " |")


def reference_share(renderer, scene, mode, size) -> str:
    renderer.load(scene)
    t = ns.render_float(renderer, mode, size)
    if not t.all_finite():
        return "NaN/Inf"
    ref, mask = ns.reference_for(renderer, mode, t, size)
    share, worst = ns.agreement(t.color, ref, mask)
    return f"{share:.2%} (max {worst}, {int(mask.sum())} px)"


def measure_scale(renderer) -> None:
    size = tn.SIZE
    print(f"\n### Uniform scale ({size[0]}x{size[1]}; max diff / within 1 / within 2, vs s = 1)\n")
    print("| s | " + " | ".join(MODES) + " |")
    print("|---|" + "---|" * len(MODES))
    one = images(renderer, tn.scaled_scene(1.0), size)
    for k in (-300, -100, -38, -30, -25, -20, -15, -10, -5, 5, 10, 15, 20, 25, 28):
        try:
            scene = tn.scaled_scene(10.0 ** k)
        except SceneError as e:
            print(f"| 1e{k} | rejected at load: {e.key}: {e.message} |")
            continue
        got = images(renderer, scene, size)
        print(f"| 1e{k} | " + " | ".join(compare(got[m], one[m]) for m in MODES) + " |")
    print(f"\n### One axis scaled by s ({size[0]}x{size[1]}; share within 2/255 of the reference)\n")
    print("| s | " + " | ".join(MODES) + " |")
    print("|---|" + "---|" * len(MODES))
    for s in (1e-1, 1e-3, 1e-6, 1e-9, 1e-12, 1e-20, 1e-30, 1e-38, 1e-45, 0.0):
        scene = tn.make_scene([tn.DIR, tn.PT], obj={"scale": [1, s, 1]})
        print(f"| {s:g} | " + " | ".join(reference_share(renderer, scene, m, size) for m in MODES) + " |")


def measure_depth(renderer) -> None:
    print("\n### Depth precision (planes 5 from the eye; smallest separation resolved both ways)\n")
    print("| near | far | predicted z²/(near·2^24) | resolved from | ratio |")
    print("|---|---|---|---|---|")
    for near, far in ((1e-1, 1e3), (1e-2, 1e6), (1e-4, 1e6), (1e-4, 1e30), (1e-6, 1e30), (1e-8, 1e30)):
        predicted = 25 * 2.0 ** -24 / near
        factors = [1 / 16, 1 / 8, 1 / 4, 3 / 8, 1 / 2, 3 / 4, 1.0, 1.5, 2.0, 4.0, 8.0]
        found = next((f for f in factors if all(
            tn.red_wins(renderer, tn.depth_planes(f * predicted, order, near, far)) >= 0.99
            for order in (1, -1))), None)
        resolved = f"{found * predicted:.3g}" if found else f"> {factors[-1] * predicted:.3g}"
        print(f"| {near:g} | {far:g} | {predicted:.3g} | {resolved} | {found:g}x |")


def measure_size(renderer) -> None:
    w, h = renderer.max_size()
    print(f"\n### Largest image: {w} x {h} (GL_MAX_RENDERBUFFER_SIZE and GL_MAX_VIEWPORT_DIMS)")


def main(argv: list[str]) -> None:
    which = argv or ["far", "scale", "depth", "size"]
    hc = create_context("egl")
    renderer = Renderer(hc.ctx)
    info = hc.ctx.info
    print(f"GL_RENDERER: {info['GL_RENDERER']}; GL_VERSION: {info['GL_VERSION']}; "
          f"CPUs: {os.cpu_count()}")
    measures = {"far": measure_far, "scale": measure_scale, "depth": measure_depth, "size": measure_size}
    for name in which:
        measures[name](renderer)
    renderer.release()
    hc.release()


if __name__ == "__main__":
    main(sys.argv[1:])
