"""An oracle for any one-object scene in any mode: the prepared mesh ray-cast in float64.

Each pixel centre's ray (unprojected through the frame's float64 projection) is cast
against every triangle of the object in eye space; the nearest hit gives the face, its
barycentric coordinates and which side is seen. The reference colour follows the three
rules, written here from their definitions, with the float64 numpy equation:

- flat: the face's centroid and unit normal (`numerics.flat_faces`);
- Gouraud: the colours lit at the face's three vertices (N = normal matrix x normal,
  unit), front or back, interpolated by the hit's barycentric coordinates (what a
  perspective-correct rasteriser does: barycentric in the face's own plane);
- Phong: the normal so interpolated, renormalised (negated on the back side when
  two-sided), lit at the hit point.

Nothing of the GPU's output is read: coverage, face and inputs come from geometry.
Pixels the rasteriser may resolve differently are not compared: the silhouette and
occlusion edges (a neighbour hits a face sharing no vertex, or nothing), for flat the
face edges (a neighbour hits another face), in a multisampled render the pixels a face
edge crosses (`_one_face`), and the equation's discontinuities (`numerics.unstable`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.reference.lighting import shade
from tests.support import numerics as ns

_EPS = 1e-12


@dataclass
class Hits:
    """Per pixel (row 0 at the top): the face hit (-1: none), barycentrics, the eye-space
    point, and whether its front side (as GL decides it) is seen."""

    face: np.ndarray   # (H, W) int
    bary: np.ndarray   # (H, W, 3)
    point: np.ndarray  # (H, W, 3)
    front: np.ndarray  # (H, W) bool


def pixel_rays(projection: np.ndarray, size: tuple[int, int], corners: bool = False
               ) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) ray origins on the near plane and unit directions through the pixel centres
    (`corners`: (H+1, W+1) through the pixels' corners), eye space, from a perspective
    projection's focal terms (transforms.perspective: symmetric, so x_ndc = P00 x / -z);
    exact at any near and far, 1e-30 and 1e30 included."""
    w, h = size
    at = 0.0 if corners else 0.5
    x = (np.arange(w + corners) + at) / w * 2 - 1
    y = 1 - (np.arange(h + corners) + at) / h * 2
    d = np.stack(np.broadcast_arrays(x[None, :] / projection[0, 0], y[:, None] / projection[1, 1],
                                     -1.0), axis=-1)  # z = -1: scaled by the depth it reaches
    return d * near_far(projection)[0], d / np.linalg.norm(d, axis=-1, keepdims=True)


def near_far(projection: np.ndarray) -> tuple[float, float]:
    """The eye-space near and far distances of a perspective projection."""
    p22, p23 = projection[2, 2], projection[2, 3]
    return float(p23 / (p22 - 1.0)), float(p23 / (p22 + 1.0)) if p22 != -1.0 else float("inf")


def cast(eye_vertices: np.ndarray, faces: np.ndarray, projection: np.ndarray,
         size: tuple[int, int], mirrored: bool, corners: bool = False) -> Hits:
    """Möller-Trumbore for every pixel (`corners`: every pixel corner) against every face,
    in float64."""
    origin, direction = pixel_rays(projection, size, corners)
    far = near_far(projection)[1]
    o, d = origin.reshape(-1, 3), direction.reshape(-1, 3)
    v0, v1, v2 = (eye_vertices[faces[:, k]] for k in range(3))
    e1, e2 = v1 - v0, v2 - v0
    best_t = np.full(len(o), np.inf)
    best_f = np.full(len(o), -1)
    best_uv = np.zeros((len(o), 2))
    for start in range(0, len(faces), 256):  # faces in blocks: (pixels x 256) arrays
        sl = slice(start, start + 256)
        pvec = np.cross(d[:, None, :], e2[None, sl])
        det = np.einsum("fk,pfk->pf", e1[sl], pvec)
        ok = np.abs(det) > _EPS * np.linalg.norm(e1[sl], axis=1) * np.linalg.norm(e2[sl], axis=1)
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tvec = o[:, None, :] - v0[None, sl]
        u = np.einsum("pfk,pfk->pf", tvec, pvec) * inv
        qvec = np.cross(tvec, e1[None, sl])
        v = np.einsum("pk,pfk->pf", d, qvec) * inv
        t = np.einsum("fk,pfk->pf", e2[sl], qvec) * inv
        depth = -(o[:, None, 2] + t * d[:, None, 2])  # the GPU clips beyond the far plane
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (depth <= far)
        t = np.where(hit, t, np.inf)
        k = np.argmin(t, axis=1)
        tk = t[np.arange(len(o)), k]
        closer = tk < best_t
        best_t[closer], best_f[closer] = tk[closer], start + k[closer]
        best_uv[closer] = np.stack([u[np.arange(len(o)), k], v[np.arange(len(o)), k]], 1)[closer]
    h, w = size[1] + corners, size[0] + corners
    bary = np.stack([1 - best_uv.sum(1), best_uv[:, 0], best_uv[:, 1]], axis=1)
    point = o + d * np.where(np.isfinite(best_t), best_t, 0.0)[:, None]
    geometric = np.cross(e1, e2)[np.maximum(best_f, 0)]
    front = (np.einsum("pk,pk->p", geometric, -point) > 0) != mirrored
    return Hits(best_f.reshape(h, w), bary.reshape(h, w, 3), point.reshape(h, w, 3),
                front.reshape(h, w))


def reference(renderer, mode: str, size: tuple[int, int], index: int = 0
              ) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) reference colours of object `index` of `renderer`'s loaded scene in `mode`
    (seen by its scene camera at `size`), and the (H, W) pixels to compare."""
    frame = renderer.frame(None, size[0] / size[1])
    of, mesh = frame.objects[index], renderer.meshes[index]
    material = ns.f32_material(renderer.scene.objects[index].material)
    lights = [ns.f32_light(light) for light in frame.lights]
    two_sided = renderer.scene.render.two_sided
    eye = ns.eye_positions(mesh, of)
    hits = cast(eye, mesh.faces, frame.projection, size, of.mirrored)
    covered = hits.face >= 0
    face = np.maximum(hits.face, 0)
    if mode == "flat":
        centroid, normal = ns.flat_faces(eye, mesh.faces, of.mirrored, two_sided, mesh.positions)
        colour = shade(centroid, normal, lights, material)[face]
        steady = ~ns.unstable(centroid, normal, lights, material)[face]
        return colour, covered & steady & _same_face(hits.face)
    n = ns.f32(mesh.normals) @ of.normal_matrix.T
    if renderer.scene.render.samples > 0:  # the image averages samples across the pixel
        covered &= _one_face(hits.face, cast(eye, mesh.faces, frame.projection, size,
                                             of.mirrored, corners=True).face)
    if mode == "gouraud":
        unit = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        front = shade(eye, unit, lights, material)
        back = shade(eye, -unit, lights, material) if two_sided else front
        flag = ns.unstable(eye, unit, lights, material)
        if two_sided:
            flag |= ns.unstable(eye, -unit, lights, material)
        corners = mesh.faces[face]
        colours = np.where(hits.front[..., None, None], front[corners], back[corners])
        colour = np.einsum("hwk,hwkc->hwc", hits.bary, colours)
        steady = ~flag[corners].any(axis=-1)
        return colour, covered & steady & _smooth_interior(hits.face, mesh.faces)
    normal = np.einsum("hwk,hwkc->hwc", hits.bary, n[mesh.faces[face]])
    if two_sided:
        normal = np.where(hits.front[..., None], normal, -normal)
    colour = shade(hits.point, normal, lights, material)
    steady = ~ns.unstable(hits.point, normal, lights, material)
    return colour, covered & steady & _smooth_interior(hits.face, mesh.faces)


def _one_face(face: np.ndarray, corner_faces: np.ndarray) -> np.ndarray:
    """Pixels whose four corners hit the face their centre does: the whole pixel lies in
    that (convex) face, so its multisample average is the interpolation at about its
    centre. Across a face edge the average mixes two faces' gradients, a few levels off
    the centre's value where they are steep (a hard terminator), and is not compared."""
    c = corner_faces
    return (c[:-1, :-1] == face) & (c[:-1, 1:] == face) & (c[1:, :-1] == face) & (c[1:, 1:] == face)


def _neighbours(a: np.ndarray, fill: int) -> list[np.ndarray]:
    """The 8 neighbours of every element of a 2-D array (`fill` beyond the border)."""
    p = np.pad(a, 1, constant_values=fill)
    h, w = a.shape
    return [p[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]


def _same_face(face: np.ndarray) -> np.ndarray:
    """Pixels whose 8 neighbours hit the same face: every sample of the pixel lies in it
    (the face is convex), so no rasteriser tie and no multisample blend reaches it."""
    return np.logical_and.reduce([n == face for n in _neighbours(face, -1)]) & (face >= 0)


def _smooth_interior(face: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Pixels whose 8 neighbours hit a face sharing a vertex with theirs: inside the
    object's image, away from its silhouette and from occlusion edges."""
    ok = face >= 0
    mine = faces[np.maximum(face, 0)]
    for n in _neighbours(face, -1):
        theirs = faces[np.maximum(n, 0)]
        shares = (mine[..., :, None] == theirs[..., None, :]).any(axis=(-1, -2))
        ok &= (n >= 0) & shares
    return ok


MIN_COMPARED = 60  # pixels: fewer and a comparison would prove nothing


def compare(renderer, mode: str, size: tuple[int, int], request=None) -> str:
    """Render `mode` at `size` with the image program the user gets (not a diagnostic
    variant; `request`: a DrawRequest to render instead) and compare it with `reference`:
    '' when at least ns.SHARE of the compared pixels are within ns.TOL with no black where
    lit, else what is wrong."""
    from app.render.request import DrawRequest

    image = renderer.render(request or DrawRequest(mode, size)).color
    if any(k.diagnostic for k in renderer.active_keys):
        return "drew with a diagnostic program"
    ref, mask = reference(renderer, mode, size)
    if not np.isfinite(ref).all():
        return "the reference is not finite"
    compared = int(mask.sum())
    if compared < MIN_COMPARED:
        return f"only {compared} pixels to compare"
    share, worst = ns.agreement(image / 255.0, ref, mask)
    if share < ns.SHARE:
        return f"{share:.2%} of {compared} pixels within {ns.TOL}/255 (max {worst})"
    if ns.black_where_lit(image / 255.0, ref, mask):
        return "black pixels where the reference is lit"
    return ""
