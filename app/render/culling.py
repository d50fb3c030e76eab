"""What a draw may skip without changing the image, proved on the CPU per object and frame.

Culling (docs/performance.md#culling): a closed, consistently wound mesh
(app/geometry/closed.py) lies wholly in front of the near plane when its bounding box's
corners do (the box is convex). Then no ray from the eye meets the inside of a part
before its surface, and the near plane cuts nothing open, so the faces that face away
are never nearest: they are culled, the back ones of an outward-wound mesh, the front
ones of an inward-wound one (GL's front face already follows a mirroring transform, as
the renderer sets it). An open mesh, a soup, a mesh the near plane cuts or whose box
holds the eye, a transform that squashes the mesh flat: never culled. Two-sided lighting
changes nothing here: a face that is never the nearest is never seen, lit either way.

Order: objects are drawn nearest first (by their box's nearest corner), so the depth
test rejects what a nearer object hides before it is shaded.
"""

from __future__ import annotations

import numpy as np

from app.geometry.closed import INWARD, OPEN
from app.scene.frame import ObjectFrame

# A box corner must be this share of the near distance beyond the near plane: float32
# rounding of the transformed corners is ~1e-7 of their depth.
NEAR_MARGIN = 1e-5
# A transform squashing one axis below this share of another (ObjectFrame.normal_floor)
# leaves a closed mesh no inside: its two sides coincide and the draw order, not a face's
# facing, decides which shows, as it does without culling.
CULL_NORMAL_FLOOR = 1e-3


def near_plane(projection: np.ndarray) -> float:
    """The eye-space near distance of a perspective projection (transforms.perspective)."""
    return float(projection[2, 3] / (projection[2, 2] - 1.0))


def box_depths(model_view: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The eye-space distances (-z) of the 8 corners of the object-space box [lo, hi]."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])], dtype=np.float64)
    return -(corners @ model_view[2, :3] + model_view[2, 3])


def cull_side(orientation: int, of: ObjectFrame, bounds: tuple[np.ndarray, np.ndarray],
              near: float) -> str | None:
    """"back" or "front" (GL's cull_face) when the faces that face away may be culled for
    a mesh of this orientation (app.geometry.closed) with these object-space bounds, drawn
    with `of`'s matrices; else None."""
    if orientation == OPEN or not of.normal_floor >= CULL_NORMAL_FLOOR:
        return None
    model_view = of.model_view
    with np.errstate(all="ignore"):  # a non-finite matrix proves nothing
        depths = box_depths(model_view, *bounds)
    if not (depths > near * (1 + NEAR_MARGIN)).all():
        return None
    return "front" if orientation == INWARD else "back"


def front_to_back(model_views: list[np.ndarray], bounds: list[tuple[np.ndarray, np.ndarray]]
                  ) -> list[int]:
    """Object indices nearest first (their boxes' nearest corners; ties in object order)."""
    with np.errstate(all="ignore"):
        nearest = [float(np.nan_to_num(box_depths(mv, *b).min(), nan=np.inf))
                   for mv, b in zip(model_views, bounds, strict=True)]
    return sorted(range(len(nearest)), key=lambda i: (nearest[i], i))
