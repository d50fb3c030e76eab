"""The faces flat shading lights: a mesh's triangles, and its quads split in two.

A triangle mesh splits each quad of the model (a cube's side, a cell of a plane, a band
of a UV sphere between two rings) into two triangles along a diagonal. Flat shading lit
at each triangle's own centroid shows that diagonal wherever the light depends on the
point (point and spot lights, specular), though the quad is one face. So two triangles
are lit as one face when they are coplanar and share an edge that is the longest of
both: the diagonal of the quad they split (the two angles at each end of a triangle's
longest side are acute, so the pair is a convex quad). A triangle left alone whose only
coplanar neighbour is alone too pairs with it across their shared edge, whichever it is
(a coarse torus's outer quads, split along the shorter diagonal). The face is lit once, at
the pair's area-weighted centroid, with their normal. Curved meshes (a scan, an icosphere)
have no coplanar neighbours and keep their triangles; a fan of coplanar triangles (a
cylinder's cap) pairs where a longest edge is shared, not as one polygon.
"""

from __future__ import annotations

import numpy as np

# Two unit normals are one plane's within this (cosine): ~4.5e-5 rad, far above the
# rounding of a built-in's planar quad (~1e-16), far below any modelled bend.
COPLANAR = 1.0 - 1e-9
# A longest edge must exceed the others by this share (an equilateral triangle has none).
LONGEST = 1e-9


def partners(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) for each face the face it forms a quad with (see above), or -1."""
    return pairing(positions, faces)[0]


def pairing(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) each face's quad partner or -1, and (F,) the corner k starting the edge it
    shares with it (the edge from corner k to corner k + 1; -1 without a partner)."""
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    out = np.full(len(f), -1, dtype=np.int64)
    if len(f) < 2:
        return out, out.copy()
    raw = np.ascontiguousarray(p + 0.0)  # -0.0 as 0.0: equal positions, equal bytes
    _, ids = np.unique(raw.view(np.dtype((np.void, 24))).ravel(), return_inverse=True)
    w = ids.reshape(-1)[f]
    a, b = w, np.roll(w, -1, axis=1)                        # edge k runs corner k -> k+1
    length = np.einsum("fkc,fkc->fk", *(2 * [p[np.roll(f, -1, axis=1)] - p[f]]))
    k = np.argmax(length, axis=1)
    rows = np.arange(len(f))
    others = np.sort(length, axis=1)[:, 1]
    strict = length[rows, k] > others * (1 + LONGEST)
    lo, hi = np.minimum(a[rows, k], b[rows, k]), np.maximum(a[rows, k], b[rows, k])
    key = np.where(strict, lo * (int(ids.max()) + 1) + hi, -1 - rows)  # unmatched: unique
    order = np.argsort(key, kind="stable")
    same = key[order][1:] == key[order][:-1]
    first, second = order[:-1][same], order[1:][same]
    lone = np.ones(len(same), dtype=bool)  # an edge three faces call longest pairs none
    if len(same) > 1:
        lone[1:] &= ~same[:-1]
        lone[:-1] &= ~same[1:]
    first, second = first[lone[same]], second[lone[same]]
    normal = np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]])
    unit = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    flat = np.einsum("ij,ij->i", unit[first], unit[second]) >= COPLANAR
    opposite = a[first, k[first]] == b[second, k[second]]  # run the edge oppositely: one side
    ok = flat & opposite
    out[first[ok]], out[second[ok]] = second[ok], first[ok]
    edge = np.where(out >= 0, k, -1)
    one, other, one_edge, other_edge = _lone_coplanar(w, unit, out)
    out[one], out[other] = other, one
    edge[one], edge[other] = one_edge, other_edge
    return out, edge


def _lone_coplanar(w: np.ndarray, unit: np.ndarray, out: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The second rule: faces left unpaired (`out` -1) whose one coplanar unpaired neighbour
    across an edge (two faces, run oppositely) has them as its one too. A coarse torus's
    outer quads split along their shorter diagonal, which is no triangle's longest edge.
    Returns the pairs' faces (one, other) and the corner starting each one's shared edge."""
    a, b = w.ravel(), np.roll(w, -1, axis=1).ravel()     # half-edge 3f + k: corner k -> k+1
    key = np.minimum(a, b) * (int(w.max()) + 1) + np.maximum(a, b)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    starts = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
    runs = np.diff(np.r_[starts, len(key)])
    i, j = order[starts[runs == 2]], order[starts[runs == 2] + 1]
    fi, fj = i // 3, j // 3
    ok = (fi != fj) & (a[i] == b[j]) & (out[fi] < 0) & (out[fj] < 0)
    ok &= np.einsum("ij,ij->i", unit[fi], unit[fj]) >= COPLANAR
    i, j, fi, fj = i[ok], j[ok], fi[ok], fj[ok]
    count = np.bincount(np.r_[fi, fj], minlength=len(w))
    lone = (count[fi] == 1) & (count[fj] == 1)
    return fi[lone], fj[lone], i[lone] % 3, j[lone] % 3


def adjacency(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F, 6) u4 indices for GL's triangles with adjacency (shaders/flat.geom): corners 0,
    2, 4 are the face's; 1, 3, 5 lie across its edges 0-1, 1-2, 2-0: the quad partner's
    far corner across the shared edge, else the edge's own start (no partner there)."""
    f = np.asarray(faces, dtype=np.int64)
    mate, edge = pairing(positions, f)
    out = np.repeat(f, 2, axis=1)  # corner k twice: "nothing across edge k"
    has = np.flatnonzero(mate >= 0)
    if len(has):
        m = mate[has]
        far = f[m, (edge[m] + 2) % 3]  # the partner's corner off the shared edge
        out[has, 2 * edge[has] + 1] = far
    return np.ascontiguousarray(out, dtype="u4")


def lit_faces(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, 3) the point each face is lit at and (F, 3) its unit normal (0 for a degenerate
    face): its own centroid and normal, or its quad's (`partners`), in float64."""
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    v0, v1, v2 = (p[f[:, k]] for k in range(3))
    cross = np.cross(v1 - v0, v2 - v0)                      # twice the area, along the normal
    centroid = (v0 + v1 + v2) / 3.0
    mate = partners(p, f)
    paired = mate >= 0
    area = np.linalg.norm(cross, axis=1)
    if paired.any():
        m = mate[paired]
        total = area[paired] + area[m]
        centroid = centroid.copy()
        centroid[paired] = ((area[paired, None] * centroid[paired] + area[m, None] * centroid[m])
                            / total[:, None])
        cross = cross.copy()
        cross[paired] = cross[paired] + cross[m]
    return centroid, unit_rows(cross)


def unit_rows(v: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length, through their largest component (no under- or
    overflow in the square); zero rows stay zero, non-finite ones stay non-finite."""
    peak = np.abs(v).max(axis=1, keepdims=True)
    ok = peak > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.divide(v, peak, out=np.zeros_like(v), where=ok)
        length = np.sqrt(np.einsum("ij,ij->i", u, u))[:, None]
        return np.divide(u, length, out=u, where=ok)
