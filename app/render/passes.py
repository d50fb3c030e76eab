"""The passes of one frame: which faces are culled, which objects get a depth pre-pass,
the shading pass, and the counts that say what it cost (docs/performance.md#culling).

Objects are drawn nearest first. Each is culled where app/render/culling.py proves it
safe. A Phong object whose measured overdraw (fragments shaded per visible sample) is
over PREPASS_OVERDRAW gets a depth pre-pass: its depth drawn first with a program that
only transforms (shaders/depth.vert), then its shading with an equal depth test and no
depth writes, so each visible sample is lit once. The overdraw is measured in passing:
the second time an object is drawn in Phong (and every MEASURE_EVERY draws after), one
extra depth-only draw counts its visible samples beside the fragments it shaded. A draw
that counts fragments counts the visible samples too (`DrawStats.visible`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import moderngl

from app.render.culling import cull_side, front_to_back, near_plane
from app.render.gpu_mesh import GpuMesh
from app.render.programs import ProgramCache, program_spec
from app.render.uniforms import set_uniform
from app.scene.frame import Frame, ObjectFrame

# A Phong object is pre-passed when it shades this many fragments per visible sample: the
# pre-pass costs a depth-only draw (its vertex work again, and cheap fragments). Set from
# `shadelab bench overdraw`'s break-even, 1.78 on llvmpipe at f53147d (the bunny, 1.62
# after culling, is 1.04-1.13x slower with it; docs/results/overdraw/overdraw.md).
PREPASS_OVERDRAW = 1.8
MEASURE_EVERY = 120  # draws between two measurements of an object's overdraw
DEPTH_SPEC = program_spec({"vertex_shader": "depth.vert", "fragment_shader": "depth.frag"},
                          name="depth", about="depth only (app/render/passes.py)", kind="depth")


@dataclass
class ObjectDraw:
    """One object's share of a frame: what draws it, how, and what it cost."""

    gpu: GpuMesh
    of: ObjectFrame
    layout: str                     # the buffers its shading program reads (ProgramKey.layout)
    phong: bool
    shade: Callable[[], None]       # binds its program's uniforms and draws it (part, eye path)
    exact: bool                     # drawn from eye space on the CPU path this frame
    cull: str | None = None
    prepass: bool = False
    measure: bool = False           # this draw measures its overdraw (drawn without pre-pass)
    fragments: int = 0
    visible: int = 0


@dataclass
class _Overdraw:
    """What was last measured of one mesh in Phong: the ratio, and draws since."""

    ratio: float | None = None
    draws: int = 0


class Passes:
    """The frame's passes on one context; keeps each mesh's measured overdraw."""

    def __init__(self, ctx: moderngl.Context, programs: ProgramCache) -> None:
        self.ctx, self.programs = ctx, programs
        # made on the first counted draw: moderngl cannot release a query, and the API
        # makes a renderer per call (~100 B leaked a call when every one made one)
        self._made: moderngl.Query | None = None
        self._overdraw: dict[int, _Overdraw] = {}  # by id(GpuMesh)

    @property
    def _query(self) -> moderngl.Query:
        if self._made is None:
            self._made = self.ctx.query(samples=True)
        return self._made

    def plan(self, objects: list[ObjectDraw], frame: Frame, cull: bool, prepass: str,
             part: tuple[int, int]) -> list[ObjectDraw]:
        """The draw order (nearest first), each object's culling and pre-pass decided."""
        if any(o.phong for o in objects):  # with the frame's first Phong draw: no later compile
            self.programs.get(DEPTH_SPEC)
        near = near_plane(frame.projection)
        order = front_to_back([o.of.model_view for o in objects], [o.gpu.bounds for o in objects])
        for o in objects:
            if cull:
                o.cull = cull_side(o.gpu.orientation, o.of, o.gpu.bounds, near)
            whole = o.phong and not o.exact and part == (0, 1)
            o.measure = whole and prepass == "auto" and self._due(o.gpu)
            o.prepass = whole and not o.measure and (prepass == "always" or
                                                     (prepass == "auto" and self._pays(o.gpu)))
        return [objects[i] for i in order]

    def shading(self, objects: list[ObjectDraw], part: tuple[int, int], count: bool
                ) -> Iterator[ObjectDraw]:
        """The pre-pass, then each object in turn, set up for its shading (its culling, the
        depth test, its counter running) for the caller to shade before asking for the next;
        then the counts: fills each object's fragments and visible samples (when `count`, or
        when its overdraw is due to be measured). The caller drives, so no pass calls back
        into the renderer."""
        fbo = self.ctx.fbo
        if any(o.prepass for o in objects):
            self._depth_only(fbo, [o for o in objects if o.prepass], part, "<=", write=True)
        measure = [o for o in objects if o.measure]
        for o in objects:
            self._cull(o.cull)
            # a pre-passed object's depth is written: it is shaded where it is equal
            self.ctx.depth_func = "==" if o.prepass else "<="
            if count or o.measure:
                with self._query:
                    yield o
                o.fragments = self._query.samples
            else:
                yield o
            self.ctx.depth_func = "<="
        counted = objects if count else measure
        if counted:
            self._depth_only(fbo, counted, part, "==", write=False, count=True)
        for o in measure:
            self._remember(o)
        self.ctx.disable(moderngl.CULL_FACE)

    def _depth_only(self, fbo: moderngl.Framebuffer, objects: list[ObjectDraw],
                    part: tuple[int, int], func: str, write: bool, count: bool = False) -> None:
        """Each object's depth, no colour: written (the pre-pass) or tested equal and counted
        (the visible samples: those the final depth shows it nearest at)."""
        program = self.programs.get(DEPTH_SPEC)
        mask = fbo.color_mask  # one (r, g, b, a) per colour attachment, or one for all
        self._masks(fbo, _masked(mask), write)
        self.ctx.depth_func = func
        try:
            for o in objects:
                if o.exact:  # the CPU path's depth is not the buffers': counted as shaded
                    o.visible = o.fragments
                    continue
                self._cull(o.cull)
                self.ctx.front_face = "cw" if o.of.mirrored else "ccw"
                set_uniform(program, "u_mvp", o.of.mvp)
                k, n = part
                faces = (k * o.gpu.face_count // n, (k + 1) * o.gpu.face_count // n)
                if not count:  # adjacency without a geometry shader draws the base triangles
                    o.gpu.draw(program, o.layout, faces)
                    continue
                with self._query:
                    o.gpu.draw(program, o.layout, faces)
                o.visible = self._query.samples
        finally:
            self._masks(fbo, mask, True)
            self.ctx.depth_func = "<="

    def _masks(self, fbo: moderngl.Framebuffer, color: tuple, depth: bool) -> None:
        """Set the bound framebuffer's write masks: moderngl applies them when a framebuffer
        is bound, so it is bound again (which resets its viewport: kept as it was)."""
        viewport = self.ctx.viewport
        fbo.color_mask, fbo.depth_mask = color, depth
        fbo.use()
        self.ctx.viewport = viewport

    def _cull(self, side: str | None) -> None:
        if side is None:
            self.ctx.disable(moderngl.CULL_FACE)
        else:
            self.ctx.enable(moderngl.CULL_FACE)
            self.ctx.cull_face = side

    def _pays(self, gpu: GpuMesh) -> bool:
        """Whether the last measurement of `gpu`'s overdraw says a pre-pass pays."""
        seen = self._overdraw.get(id(gpu))
        return seen is not None and seen.ratio is not None and seen.ratio > PREPASS_OVERDRAW

    def _due(self, gpu: GpuMesh) -> bool:
        """Count a draw of `gpu` in Phong; whether this one measures its overdraw (the
        second, then every MEASURE_EVERY-th)."""
        seen = self._overdraw.setdefault(id(gpu), _Overdraw())
        seen.draws += 1
        return seen.draws == 2 or (seen.draws > 2 and seen.draws % MEASURE_EVERY == 0)

    def _remember(self, o: ObjectDraw) -> None:
        """Keep what this draw (drawn without a pre-pass) measured."""
        if o.visible > 0:
            self._overdraw[id(o.gpu)].ratio = o.fragments / o.visible

    def forget(self, gpu: GpuMesh) -> None:
        """Drop what was measured of a mesh being released."""
        self._overdraw.pop(id(gpu), None)


def _masked(mask: tuple) -> tuple:
    """A colour mask of the same shape as `mask`, writing nothing."""
    if mask and isinstance(mask[0], tuple | list):
        return tuple((False,) * 4 for _ in mask)
    return (False,) * 4
