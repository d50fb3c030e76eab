"""The truth a choice is measured against, per object or for the whole scene.

Scenes whose objects are all analytic shapes (sphere, icosphere, torus) get the
float64 ray-cast. Any other scene gets per-fragment (Phong) shading of every
object at full detail with k x k supersampling: rendered at k times the size
and box-filtered (the mean of the k x k 8-bit samples, a pixel covered where
half its samples are). `convergence` measures that reference against 2k.

`reference_pieces` makes the same reference in pieces, so a viewer can spread it
over frames: the ray-cast in bands of rows; the supersampled render in bands of
rows too, each drawn at the full k-times viewport shifted down by whole pixels
(the same pixel grid, so the same samples up to rasterisation ties).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, replace

import moderngl
import numpy as np

from app.adaptive.error import flip_map, object_errors, object_region
from app.reference.lighting import to_8bit
from app.reference.raycast import ANALYTIC_SHAPES, raycast
from app.render.renderer import Renderer
from app.render.request import COVERAGE, DrawRequest
from app.render.targets import OffscreenTarget
from app.scene.contract import Camera, Scene, SceneObject

SUPERSAMPLING = 2  # k: the mesh reference's samples per pixel are k x k
# Pixels one piece renders (supersampled) or casts: a piece is a unit of a viewer's
# decision: a few ms of fragment work or of float64 ray casting on llvmpipe (quiet).
RENDER_PIECE = 1 << 15
RAY_PIECE = 1 << 12


@dataclass
class RefImage:
    """A reference image: 8-bit colour, coverage, and how it was made."""

    color: np.ndarray    # (H, W, 3) uint8, row 0 at the top
    covered: np.ndarray  # (H, W) bool
    kind: str            # "raycast" or "supersampled 2x2"


def is_analytic(obj: SceneObject) -> bool:
    """Whether the ray-cast knows `obj`'s exact surface."""
    return obj.mesh_path() is None and obj.mesh in ANALYTIC_SHAPES


def alone(scene: Scene, obj: SceneObject) -> Scene:
    """`scene` with `obj` as its only object: same camera, lights and settings."""
    return replace(scene, objects=[obj])


def with_camera(ctx: moderngl.Context, scene: Scene) -> Scene:
    """`scene` with its camera, or the framing camera the renderer would choose: a
    reference, and every object drawn alone, must see what the whole scene sees."""
    if scene.camera is not None:
        return scene
    renderer = Renderer(ctx)
    try:
        renderer.load(scene)
        return replace(scene, camera=renderer.scene_camera)
    finally:
        renderer.release()


def reference(ctx: moderngl.Context, scene: Scene, size: tuple[int, int],
              k: int = SUPERSAMPLING) -> RefImage:
    """The reference of `scene` (with a camera; objects at full detail) at `size`."""
    if all(is_analytic(obj) for obj in scene.objects):
        ref = raycast(scene, size)
        return RefImage(ref.color, ref.covered, "raycast")
    return supersampled(ctx, scene, size, k)


def supersampled(ctx: moderngl.Context, scene: Scene, size: tuple[int, int], k: int) -> RefImage:
    """Phong at k x k samples per pixel, box-filtered down to `size`."""
    w, h = size
    renderer = Renderer(ctx)
    try:
        renderer.load(scene)
        shot = renderer.render(DrawRequest("phong", (k * w, k * h), outputs={COVERAGE}))
        samples, hit = shot.color, shot.coverage
    finally:
        renderer.release()
    color = samples.reshape(h, k, w, k, 3).astype(np.float64).mean(axis=(1, 3))
    covered = hit.reshape(h, k, w, k).mean(axis=(1, 3)) >= 0.5
    return RefImage(np.round(color).astype(np.uint8), covered, f"supersampled {k}x{k}")


def convergence(ctx: moderngl.Context, scene: Scene, size: tuple[int, int],
                k: int = SUPERSAMPLING) -> dict[str, float | int | str | None]:
    """The k x k reference measured against the 2k x 2k one: how far it is from converged."""
    coarse, fine = supersampled(ctx, scene, size, k), supersampled(ctx, scene, size, 2 * k)
    region = object_region(fine.covered, coarse.covered)
    errors, _ = object_errors(fine.color, region, coarse.color, flip_map(fine.color, coarse.color))
    errors.pop("local")  # no floor to measure it against
    return {"k": k, "against": 2 * k, **errors}


def raycast_object(scene: Scene, size: tuple[int, int], rows: slice) -> RefImage:
    """The ray cast of `scene` (analytic objects, a camera) cast in `rows` only: the rows
    outside, which the caller knows its objects do not reach, are the background."""
    w, h = size
    band = raycast(scene, size, rows)
    color = np.empty((h, w, 3), np.uint8)
    color[:] = to_8bit(np.asarray(scene.render.background, np.float64))
    covered = np.zeros((h, w), bool)
    color[rows], covered[rows] = band.color, band.covered
    return RefImage(color, covered, "raycast")


def reference_pieces(renderer: Renderer, size: tuple[int, int], k: int = SUPERSAMPLING,
                     camera: Camera | None = None, piece: int = RENDER_PIECE
                     ) -> Generator[None, None, RefImage]:
    """`reference` of the scene `renderer` has loaded, seen by `camera` (None: the scene's),
    one band of rows per `next()` (it yields between bands; a supersampled band holds at
    most `piece` samples); returns the RefImage. The renderer is the caller's: it stays
    loaded."""
    scene = replace(renderer.scene, camera=camera or renderer.scene_camera)
    w, h = size
    if all(is_analytic(obj) for obj in scene.objects):
        color, covered = np.zeros((h, w, 3), np.uint8), np.zeros((h, w), bool)
        step = max(1, RAY_PIECE // w)
        for r0 in range(0, h, step):
            if r0:
                yield
            band = raycast(scene, size, slice(r0, r0 + step))
            color[r0:r0 + step], covered[r0:r0 + step] = band.color, band.covered
        return RefImage(color, covered, "raycast")
    return (yield from _supersampled_bands(renderer, size, k, scene.camera, piece))


def _supersampled_bands(renderer: Renderer, size: tuple[int, int], k: int, camera: Camera,
                        piece: int = RENDER_PIECE) -> Generator[None, None, RefImage]:
    """`supersampled`, a band of output rows at a time (at most `piece` samples)."""
    w, h = size
    full_w, full_h = k * w, k * h
    color = np.zeros((h, w, 3), np.float64)
    covered = np.zeros((h, w), bool)
    step = max(1, piece // (full_w * k))  # output rows per band
    target = None
    try:
        for r0 in range(0, h, step):
            if r0:
                yield
            r1 = min(r0 + step, h)
            if target is None or target.size != (full_w, k * (r1 - r0)):
                if target is not None:
                    target.release()
                target = OffscreenTarget(renderer.ctx, (full_w, k * (r1 - r0)))
            target.clear(renderer.scene.render.background)
            # top rows [k r0, k r1) of the full image are GL rows [full_h - k r1, full_h - k r0)
            renderer.draw(DrawRequest("phong", (full_w, full_h), camera,
                                      origin=(0, k * r1 - full_h)))
            rgba = target.read_rgba().reshape(r1 - r0, k, w, k, 4)
            color[r0:r1] = rgba[..., :3].astype(np.float64).mean(axis=(1, 3))
            covered[r0:r1] = (rgba[..., 3] > 0).mean(axis=(1, 3)) >= 0.5
    finally:
        if target is not None:
            target.release()
    return RefImage(np.round(color).astype(np.uint8), covered, f"supersampled {k}x{k}")
