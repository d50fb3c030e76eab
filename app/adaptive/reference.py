"""The truth a choice is measured against, per object or for the whole scene.

Scenes whose objects are all analytic shapes (sphere, icosphere, torus) get the
float64 ray-cast. Any other scene gets per-fragment (Phong) shading of every
object at full detail with k x k supersampling: rendered at k times the size
and box-filtered (the mean of the k x k 8-bit samples, a pixel covered where
half its samples are). `convergence` measures that reference against 2k.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import moderngl
import numpy as np

from app.adaptive.error import object_errors
from app.reference.raycast import ANALYTIC_SHAPES, raycast
from app.render.renderer import Renderer
from app.scene.contract import Scene, SceneObject

SUPERSAMPLING = 2  # k: the mesh reference's samples per pixel are k x k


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
        return replace(scene, camera=renderer.camera)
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
        targets = renderer.render_targets("phong", (k * w, k * h))
    finally:
        renderer.release()
    color = targets.color.reshape(h, k, w, k, 3).astype(np.float64).mean(axis=(1, 3))
    covered = targets.covered.reshape(h, k, w, k).mean(axis=(1, 3)) >= 0.5
    return RefImage(np.round(color).astype(np.uint8), covered, f"supersampled {k}x{k}")


def convergence(ctx: moderngl.Context, scene: Scene, size: tuple[int, int],
                k: int = SUPERSAMPLING) -> dict[str, float | int | str | None]:
    """The k x k reference measured against the 2k x 2k one: how far it is from converged."""
    coarse, fine = supersampled(ctx, scene, size, k), supersampled(ctx, scene, size, 2 * k)
    errors = object_errors(fine.color, fine.covered, coarse.color, coarse.covered)
    return {"k": k, "against": 2 * k, **errors}
