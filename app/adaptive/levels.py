"""What a decision builds and measures, kept for one scene at one size (the session's caches).

Everything is made on first use and kept: a level's renderer (decimating and loading
it) when it is first probed, an object's reference (and its half of ꟻLIP, and its
screen footprint for the cost model) when its first probe is measured, each probe's
figures. `set_view()` keeps the levels and drops what depends on the view;
`release()` frees every renderer (a new scene is a new Levels).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, replace

import moderngl
import numpy as np

from app.adaptive.choose import Candidate
from app.adaptive.cost import Cover, ObjectWork
from app.adaptive.flip import FlipReference
from app.adaptive.ladder import Level, ladder
from app.adaptive.reference import SUPERSAMPLING, RefImage, alone, with_camera
from app.render.renderer import Renderer
from app.scene.contract import MODES, Camera, Scene
from app.scene.frame import scene_lights


@dataclass
class Probe:
    """One candidate measured: its figures ("flip", "local", mean/max abs, PSNR), the pixels
    it covers, and its ꟻLIP tile means (app/adaptive/error.py)."""

    errors: dict
    covered: np.ndarray
    tiles: np.ndarray


class Levels:
    """One scene (its camera fixed: the scene's own or its framing) at one image size."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, size: tuple[int, int],
                 k: int = SUPERSAMPLING, shader_dir=None) -> None:
        self.ctx, self.size, self.k, self.shader_dir = ctx, tuple(size), k, shader_dir
        self.scene = with_camera(ctx, scene)
        self.ladders: list[list[Level]] = [ladder(obj) for obj in self.scene.objects]
        self.renderers: dict[tuple[int, int], Renderer] = {}
        self.references: dict[int, RefImage] = {}
        self.flip_references: dict[int, FlipReference] = {}
        self.covers: dict[int, Cover] = {}
        self.probes: dict[tuple[int, Candidate], Probe] = {}

    @property
    def lights(self) -> int:
        """How many lights shine on every object (the cost model's light count)."""
        return len(scene_lights(self.scene))

    def candidates(self, i: int) -> list[Candidate]:
        return [Candidate(mode, lv.index, lv.faces) for lv in self.ladders[i] for mode in MODES]

    def top(self, i: int) -> int:
        """Object `i`'s full-detail level."""
        return len(self.ladders[i]) - 1

    def phong_full(self, i: int) -> Candidate:
        """Object `i` at full detail in Phong: the floor its local figures are measured above."""
        lv = self.ladders[i][-1]
        return Candidate("phong", lv.index, lv.faces)

    def work(self, i: int, c: Candidate) -> ObjectWork:
        """What the cost model predicts object `i` drawn as `c` from (its cover known)."""
        return ObjectWork(c.mode, c.faces, self.lights, self.covers[i])

    def renderer(self, i: int, level: int) -> Renderer:
        """Object `i` alone at `level`, loaded (and decimated) the first time it is asked for."""
        key = (i, level)
        if key not in self.renderers:
            r = Renderer(self.ctx, self.shader_dir)
            try:
                r.load(alone(self.scene, self.ladders[i][level].object()))
            except BaseException:
                r.release()  # else it holds the context's shared programs
                raise
            self.renderers[key] = r
        return self.renderers[key]

    def full_detail(self) -> Scene:
        """The scene with every object at its top level: what references are made of."""
        return replace(self.scene, objects=[lad[-1].object() for lad in self.ladders])

    def probes_of(self, i: int) -> int:
        return sum(1 for j, _ in self.probes if j == i)

    def set_view(self, camera: Camera, size: tuple[int, int]) -> None:
        """Another camera or size for the same scene: the levels built so far stay (their
        renderers take the camera per draw); references, footprints and probes go."""
        self.scene = replace(self.scene, camera=copy.deepcopy(camera))
        self.size = tuple(size)
        for cache in (self.references, self.flip_references, self.covers, self.probes):
            cache.clear()

    def release(self) -> None:
        """Free every renderer (meshes, targets, programs) built here."""
        for r in self.renderers.values():
            r.release()
        self.renderers.clear()
