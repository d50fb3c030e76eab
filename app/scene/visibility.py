"""Why an image shows nothing but the background, said in one line.

A camera may legitimately see nothing: an eye far beyond `far`, a slab between
`near` and `far` that misses the object, a 179.99° lens through which the object
is smaller than a pixel. The picture is then exact, and blank; the user is told
why, per object, from the mesh's vertices in float64 eye space (world units),
instead of receiving a background-coloured PNG as if all were well.
"""

from __future__ import annotations

import numpy as np

from app.geometry.mesh import Mesh
from app.geometry.transforms import look_at, model_matrix
from app.scene.contract import Camera, Scene

# 8-bit levels by which a pixel may differ from the cleared background (rounding).
BACKGROUND_TOLERANCE = 1


def is_background(image: np.ndarray, background: np.ndarray) -> bool:
    """Whether every pixel of an (H, W, 3) uint8 image is the background colour."""
    level = np.rint(np.clip(np.asarray(background, np.float64), 0.0, 1.0) * 255.0)
    return bool((np.abs(image.astype(np.int16) - level.astype(np.int16))
                 <= BACKGROUND_TOLERANCE).all())


def blank_warning(scene: Scene, meshes: list[Mesh], camera: Camera, images: list[np.ndarray],
                  size: tuple[int, int]) -> list[str]:
    """One line saying why, where every image is the background colour alone; else none."""
    if not all(is_background(img, scene.render.background) for img in images):
        return []
    return [why_nothing_is_visible(scene, meshes, camera, tuple(size))]


def why_nothing_is_visible(scene: Scene, meshes: list[Mesh], camera: Camera,
                           size: tuple[int, int]) -> str:
    """One line: that nothing is visible at `size`, and each object's reason."""
    view = look_at(camera.eye, camera.target, camera.up)
    reasons = []
    for i, (obj, mesh) in enumerate(zip(scene.objects, meshes, strict=True)):
        eye_space = view @ model_matrix(obj.translate, obj.rotate, obj.scale)
        p = mesh.positions @ eye_space[:3, :3].T + eye_space[:3, 3]
        reasons.append(f"object[{i}] ({obj.mesh}) {_reason(p, camera, size)}")
    return (f"{scene.source}: nothing is visible at {size[0]}x{size[1]} (the image is the "
            f"background colour): " + "; ".join(reasons))


def _reason(p: np.ndarray, camera: Camera, size: tuple[int, int]) -> str:
    """Why the eye-space points `p` of one object cover no pixel (the camera looks down -z)."""
    depth = -p[:, 2]
    if not (depth > 0).any():
        return "is behind the camera"
    if depth.max() < camera.near:
        return (f"is nearer than camera.near = {camera.near:g} (its farthest point at "
                f"{depth.max():.3g})")
    if depth.min() > camera.far:
        return (f"is beyond camera.far = {camera.far:g} (its nearest point at "
                f"{depth.min():.3g})")
    front = p[depth > 0]
    half_h = np.tan(np.radians(camera.fov_y) / 2)
    half_w = half_h * size[0] / size[1]
    with np.errstate(over="ignore", invalid="ignore"):
        x = front[:, 0] / (-front[:, 2] * half_w)
        y = front[:, 1] / (-front[:, 2] * half_h)
    if (x > 1).all() or (x < -1).all() or (y > 1).all() or (y < -1).all():
        return f"is outside the view (fov_y = {camera.fov_y!r})"
    wide = np.ptp(np.clip(x, -1, 1)) * size[0] / 2
    tall = np.ptp(np.clip(y, -1, 1)) * size[1] / 2
    seen = f"{wide:.2g} x {tall:.2g} pixels (fov_y = {camera.fov_y!r}, nearest point at {depth.min():.3g})"
    if max(wide, tall) < 1:
        return f"is smaller than a pixel: {seen}"
    if min(wide, tall) < 1:
        return f"is thinner than a pixel (seen edge-on, or a zero scale): {seen}"
    return (f"is in view ({seen}) but covers no pixel centre between camera.near = "
            f"{camera.near:g} and camera.far = {camera.far:g}, or is drawn in the background colour")
