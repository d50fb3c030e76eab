"""The units of work a decision is made of, as generators over a `Levels` (the caches).

Each unit is one of: building a level (tessellating or decimating, loading), its
programs compiled, its buffers uploaded, its first draw (where llvmpipe compiles the
program's variants), a band of a supersampled reference, a part of a probe's render
(the GL thread's: `cpu` False); or a ray-cast reference, a reference's half of ꟻLIP
and its screen footprint, a probe's ꟻLIP and statistics (numpy only: `cpu` True, so
app/adaptive/work.py may run them on a worker thread). The decision's plan that strings
them together is the session's (app/adaptive/session.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator

from app.adaptive.choose import Candidate
from app.adaptive.cost import screen_cover, screen_rows
from app.adaptive.error import object_errors, object_region
from app.adaptive.flip import FlipReference, reach
from app.adaptive.levels import Levels, Probe
from app.adaptive.prepare import compile_programs, compiled, upload, warm_up
from app.adaptive.reference import (
    RENDER_PIECE,
    RefImage,
    alone,
    is_analytic,
    raycast_object,
    reference_pieces,
)
from app.adaptive.work import Unit
from app.render.request import COVERAGE, DrawRequest

# A viewer draws a probe in parts (Renderer.render's `part`) of about PART_MS predicted
# CPU milliseconds each, so that no unit outgrows a frame's credit.
PART_MS = 8.0


# ------------------------------------------------------------------ the units


def build_units(levels: Levels, i: int, level: int, spent: str) -> Generator[Unit, None, None]:
    """Object `i`'s `level` built (tessellated or decimated, loaded), if it is not yet;
    then, apart, the bound a Phong program is chosen by (5-10 ms at 65k faces)."""
    if (i, level) in levels.renderers:
        return
    yield Unit("build", i, lambda: levels.renderer(i, level), spent, ("build", i, level))

    def floor() -> None:
        for gpu in levels.renderers[(i, level)].gpu_meshes:
            gpu.interpolation_floor  # noqa: B018

    yield Unit("build", i, floor, spent, ("floor", i, level))


def warm_units(levels: Levels, i: int, c: Candidate, warmed: set) -> Generator[Unit, None, None]:
    """`c`'s programs compiled (where new), its buffers uploaded, its first draw (one face,
    where llvmpipe compiles the programs' variants): each a unit, once per renderer and
    mode (`warmed` remembers)."""
    r = levels.renderers[(i, c.level)]
    request = DrawRequest(c.mode, levels.size, levels.scene.camera)
    if not compiled(r, request):
        yield Unit("compile", i, lambda: compile_programs(r, request), "build", (i, c.level, c.mode))
    if (i, c.level, c.mode) not in warmed:
        warmed.add((i, c.level, c.mode))
        yield Unit("upload", i, lambda: upload(r, request), "build", (i, c.level, c.mode))
        yield Unit("warm-up", i, lambda: warm_up(r, request), "build", (i, c.level, c.mode))


def reference_units(levels: Levels, i: int, bands: bool = False) -> Generator[Unit, None, None]:
    """Object `i`'s reference (alone, at full detail): the ray cast of the rows it reaches
    (a CPU unit), or the supersampled render (with `bands`, a band of rows per unit); then
    its half of ꟻLIP (over where it is, and the filters' reach) and its footprint."""
    if i in levels.references:
        return
    top = levels.top(i)
    yield from build_units(levels, i, top, "reference")
    scene, r = alone(levels.scene, levels.ladders[i][top].object()), levels.renderers[(i, top)]
    made: list[RefImage] = []
    if is_analytic(scene.objects[0]):
        rows = screen_rows(r, scene.camera, levels.size)
        yield Unit("reference", i, lambda: made.append(raycast_object(scene, levels.size, rows)),
                   "reference", ("raycast", i), cpu=True)
    else:
        pieces = reference_pieces(r, levels.size, levels.k, scene.camera,
                                  RENDER_PIECE if bands else 1 << 40)

        def piece() -> None:
            try:
                next(pieces)
            except StopIteration as done:
                made.append(done.value)

        # the first band pays the reference's set-up (a target, a first draw there)
        yield Unit("reference", i, piece, "reference", ("first band", i))
        while not made:
            yield Unit("reference", i, piece, "reference")

    def prepare() -> None:
        ref = made[0]
        levels.flip_references[i] = FlipReference(ref.color, region=_around(ref.covered))
        levels.covers[i] = screen_cover(r, scene.camera, levels.size)
        levels.references[i] = ref

    yield Unit("reference", i, prepare, "reference", ("prepare", i), cpu=True)


def probe_units(levels: Levels, i: int, c: Candidate, warmed: set,
                parts: Callable[[int, Candidate], int] | None = None) -> Generator[Unit, None, None]:
    """Object `i`'s reference (the first time) and Phong at full detail (its floor), then `c`
    rendered and measured (a CPU unit). With `parts`, the render is `parts(i, c)` units of
    a part each, and the reference is made in bands (a viewer's units)."""
    yield from reference_units(levels, i, bands=parts is not None)
    if (i, c) in levels.probes:
        return
    floor = levels.phong_full(i)
    if c != floor:
        yield from probe_units(levels, i, floor, warmed, parts)
    yield from build_units(levels, i, c.level, "probes")
    yield from warm_units(levels, i, c, warmed)
    r, shot = levels.renderers[(i, c.level)], {}

    def render(part: tuple[int, int]) -> None:
        done = r.render(DrawRequest(c.mode, levels.size, levels.scene.camera, outputs={COVERAGE},
                                    part=part))
        if done is not None:  # the last part reads back
            shot["covered"] = done.coverage
            shot["color"] = done.color if not levels.scene.render.samples else r.render(
                DrawRequest(c.mode, levels.size, levels.scene.camera)).color  # as it will show

    n = 1 if parts is None else parts(i, c)
    for k in range(n):
        yield Unit("probe", i, lambda k=k: render((k, n)), "probes", ("probe", i, c.level, c.mode, n))

    def measure() -> None:
        ref = levels.references[i]
        flip = levels.flip_references[i].error_map(shot["color"])
        region = object_region(ref.covered, shot["covered"])
        base = None if c == floor else levels.probes[(i, floor)].tiles
        errors, tiles = object_errors(ref.color, region, shot["color"], flip, base)
        if c == floor:
            errors["local"] = 0.0  # its own floor, by definition
        levels.probes[(i, c)] = Probe(errors, shot["covered"], tiles)

    yield Unit("errors", i, measure, "probes", ("errors", i), cpu=True)


def _around(covered, slack: int = 8) -> tuple[slice, slice] | None:
    """Where candidates of an object covering `covered` are expected to differ from its
    reference, with the filters' reach: its bounding box, `slack` pixels more for a coarse
    level's outline (None: nothing covered, so anything can be anywhere)."""
    rows, cols = covered.any(axis=1).nonzero()[0], covered.any(axis=0).nonzero()[0]
    if len(rows) == 0:
        return None
    m = 2 * (reach() + 1) + slack
    h, w = covered.shape
    return (slice(max(int(rows[0]) - m, 0), min(int(rows[-1]) + m + 1, h)),
            slice(max(int(cols[0]) - m, 0), min(int(cols[-1]) + m + 1, w)))


def part_count(predicted_ms: float) -> int:
    """Parts a probe predicted at `predicted_ms` is drawn in, at about PART_MS each."""
    return max(1, math.ceil(predicted_ms / PART_MS))
