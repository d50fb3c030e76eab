"""Normal preprocessing from the lecture, as vectorised numpy (no loops over faces).

Pipeline used by :func:`app.geometry.mesh.prepare_mesh` for meshes without usable normals:

1. :func:`weld` merges vertices with exactly equal positions (UV-sphere seams,
   STL triangle soup), so neighbouring faces actually share vertices;
2. :func:`split_creases` walks each vertex's fan of faces and duplicates the
   vertex wherever neighbouring faces meet at more than the crease angle, giving
   each copy the weighted average of the faces on its side of the crease.

Conventions: ``positions`` is (V,3) float, ``faces`` is (F,3) int with
counter-clockwise = front.  Degenerate faces (zero area, collinear, or touching
a non-finite position) get a zero normal and zero weight everywhere, so they
never produce NaN and never glue or split anything.  A vertex that ends up with
no usable face (or whose face normals cancel exactly) gets
:data:`FALLBACK_NORMAL` rather than a zero or NaN vector: the shaders always
receive a unit normal, and the choice is deterministic.
"""

from __future__ import annotations

import numpy as np

WEIGHTINGS = ("uniform", "area", "angle")
#: The crease angles, in degrees, that may be asked for; at the top one nothing is split.
CREASE_RANGE = (0.0, 180.0)
NO_SPLIT = CREASE_RANGE[1]  # a crease angle that splits nothing: every edge smooth

#: Normal given to vertices with no usable face (documented, deterministic).
FALLBACK_NORMAL = np.array([0.0, 0.0, 1.0])

# A face whose doubled area is below this fraction of its squared edge lengths
# is treated as degenerate: its cross product is rounding noise, and with angle
# weighting a collinear face would otherwise give a random normal full weight.
_DEGENERATE_RELATIVE_AREA = 1e-12


def face_normals(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals N = normalize((v1 - v0) x (v2 - v0)) and doubled areas.

    Returns ``(normals (F,3), double_area (F,))``.  Degenerate or non-finite
    faces get a zero normal and a zero doubled area (never NaN).
    """
    return _face_normals(*_corners(positions, faces))


def _face_normals(v0: np.ndarray, v1: np.ndarray, v2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(invalid="ignore", over="ignore"):
        e1, e2 = v1 - v0, v2 - v0
        cross = _cross(e1, e2)
        double_area = np.sqrt(_sq_len(cross))
        scale = _sq_len(e1) + _sq_len(e2) + _sq_len(e2 - e1)
        usable = np.isfinite(double_area) & (double_area > _DEGENERATE_RELATIVE_AREA * scale)
        double_area[~usable] = 0.0
        # dividing everything then zeroing avoids slow boolean gathers in the common case
        normals = cross / np.where(usable, double_area, 1.0)[:, None]
    normals[~usable] = 0.0
    return normals, double_area


def corner_weights(
    positions: np.ndarray, faces: np.ndarray, weighting: str = "angle"
) -> tuple[np.ndarray, np.ndarray]:
    """Face normals (F,3) and the weight (F,3) of each face at each of its corners.

    ``uniform``: 1 per usable face (the lecture's sum of unit normals);
    ``area``: the face's area; ``angle``: the interior angle at that corner.
    """
    check_weighting(weighting)
    corners = _corners(positions, faces)  # gathered once: the gathers dominate the cost
    normals, double_area = _face_normals(*corners)
    usable = double_area > 0
    if weighting == "uniform":
        weights = np.repeat(usable[:, None].astype(float), 3, axis=1)
    elif weighting == "area":
        weights = np.repeat(0.5 * double_area[:, None], 3, axis=1)
    else:
        weights = _corner_angles(corners, double_area)
    return normals, weights


def vertex_normals(
    positions: np.ndarray, faces: np.ndarray, weighting: str = "angle"
) -> np.ndarray:
    """Unit vertex normals (V,3): the weighted sum of the face normals around each vertex.

    Vertices with no usable face get :data:`FALLBACK_NORMAL`.
    """
    normals, weights = corner_weights(positions, faces, weighting)
    contributions = weights[:, :, None] * normals[:, None, :]
    summed = _sum_by_label(np.asarray(faces).reshape(-1), contributions.reshape(-1, 3),
                           len(positions))
    return normalize_or_fallback(summed)


def weld(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge vertices with exactly equal positions; drop faces that become degenerate.

    Returns ``(positions (U,3), faces (F',3))``: the unique positions, in
    lexicographic order, and the faces re-indexed, without faces that now
    repeat a vertex.  Equivalent to ``np.unique(positions, axis=0,
    return_inverse=True)`` but done with a lexsort, which is several times
    faster on large soups.  ``-0.0`` and ``0.0`` are merged.
    """
    positions = np.asarray(positions, dtype=np.float64) + 0.0  # -0.0 + 0.0 == +0.0
    faces = np.asarray(faces, dtype=np.int64)
    if len(positions) == 0:
        return positions.reshape(0, 3), faces.reshape(0, 3)
    order = np.lexsort(positions.T[::-1])
    ordered = positions[order]
    starts = np.ones(len(positions), dtype=bool)
    starts[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    inverse = np.empty(len(positions), dtype=np.int64)
    inverse[order] = np.cumsum(starts) - 1
    new_faces = inverse[faces]
    keep = (
        (new_faces[:, 0] != new_faces[:, 1])
        & (new_faces[:, 1] != new_faces[:, 2])
        & (new_faces[:, 2] != new_faces[:, 0])
    )
    return ordered[starts], new_faces[keep]


def split_creases(
    positions: np.ndarray,
    faces: np.ndarray,
    crease_angle_deg: float,
    weighting: str = "angle",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Duplicate vertices along sharp edges and give every copy its own normal.

    Every face corner starts as its own node.  For each manifold, consistently
    oriented edge whose two faces' normals differ by at most ``crease_angle_deg``,
    the two corners at each endpoint are joined.  Boundary edges, non-manifold
    edges (not exactly 2 faces), edges between oppositely wound faces and edges
    touching a degenerate face count as sharp.  Each connected group of corners
    becomes one output vertex whose normal is the weighted sum of its faces.
    Corners of degenerate faces are attached to some usable group at the same
    vertex, so they add no vertices.

    Returns ``(positions (W,3), faces (F,3), normals (W,3))``; faces keep their
    order and count.  Unreferenced input vertices are dropped.
    """
    crease = check_crease_angle(crease_angle_deg)
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    normals, weights = corner_weights(positions, faces, weighting)
    usable = np.any(normals != 0, axis=1)

    first, second = _smooth_corner_pairs(faces, normals, usable, crease)
    extra_first, extra_second = _degenerate_corner_links(faces, usable)
    labels = connected_components(
        3 * len(faces),
        np.concatenate([first, extra_first]),
        np.concatenate([second, extra_second]),
    )
    _, first_corner, group = np.unique(labels, return_index=True, return_inverse=True)
    group = group.reshape(-1)

    contributions = (weights[:, :, None] * normals[:, None, :]).reshape(-1, 3)
    out_normals = normalize_or_fallback(_sum_by_label(group, contributions, len(first_corner)))
    out_positions = positions[faces.reshape(-1)[first_corner]]
    return out_positions, group.reshape(-1, 3), out_normals


def connected_components(count: int, first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Label nodes 0..count-1 by connected component of the edges (first[i], second[i]).

    Each node's label is the smallest node id in its component.  Vectorised
    label propagation: hook every root to the smaller of the two roots on each
    edge, then pointer-jump until every node points at its root; repeat until
    no edge joins two different roots.  Components here are fans around one
    vertex, so this settles in a handful of rounds.
    """
    labels = np.arange(count, dtype=np.int64)
    first = np.asarray(first, dtype=np.int64)
    second = np.asarray(second, dtype=np.int64)
    while True:
        root_a, root_b = labels[first], labels[second]
        differ = root_a != root_b
        if not differ.any():
            return labels
        first, second = first[differ], second[differ]  # settled edges never un-settle
        root_a, root_b = root_a[differ], root_b[differ]
        np.minimum.at(labels, np.maximum(root_a, root_b), np.minimum(root_a, root_b))
        while True:  # pointer jumping: labels only ever decrease, so this ends
            jumped = labels[labels]
            if np.array_equal(jumped, labels):
                break
            labels = jumped


def angular_error_deg(normals: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Angle in degrees between matching rows of two (N,3) arrays of directions."""
    a = normalize_or_fallback(np.asarray(normals, dtype=np.float64))
    b = normalize_or_fallback(np.asarray(reference, dtype=np.float64))
    # atan2 of |a x b| and a.b is accurate for tiny angles, unlike arccos.
    sine = np.linalg.norm(_cross(a, b), axis=1)
    cosine = np.einsum("ij,ij->i", a, b)
    return np.degrees(np.arctan2(sine, cosine))


def normalize_or_fallback(vectors: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length; zero or non-finite rows become FALLBACK_NORMAL."""
    vectors = np.asarray(vectors, dtype=np.float64).reshape(-1, 3)
    with np.errstate(invalid="ignore", over="ignore"):
        length = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
        good = np.isfinite(length) & (length > 0)
    out = np.broadcast_to(FALLBACK_NORMAL, vectors.shape).copy()
    out[good] = vectors[good] / length[good, None]
    return out


def check_weighting(weighting: str) -> None:
    """Raise ValueError unless ``weighting`` is one of WEIGHTINGS."""
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(WEIGHTINGS)}, got {weighting!r}")


def check_crease_angle(angle: float) -> float:
    """``angle`` as a float; ValueError unless it lies in CREASE_RANGE."""
    lo, hi = CREASE_RANGE
    if not lo <= float(angle) <= hi:
        raise ValueError(f"crease angle must be between {lo:g} and {hi:g} degrees, got {angle}")
    return float(angle)


# --- helpers -------------------------------------------------------------


def _corners(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, ...]:
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    return positions[faces[:, 0]], positions[faces[:, 1]], positions[faces[:, 2]]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product; several times faster than np.cross on (N,3) arrays."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _sq_len(vectors: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", vectors, vectors)


def _corner_angles(corners: tuple[np.ndarray, ...], double_area: np.ndarray) -> np.ndarray:
    """Interior angle (F,3) at each corner; zero for degenerate faces.

    At corner k with edges a, b: angle = atan2(|a x b|, a.b), and |a x b| is the
    face's doubled area at every corner, so only the dot products differ.
    """
    angles = np.zeros((len(double_area), 3))
    usable = double_area > 0
    for k in range(3):  # three corners, not a loop over faces
        here, nxt, prev = corners[k], corners[(k + 1) % 3], corners[(k + 2) % 3]
        dot = np.einsum("ij,ij->i", nxt[usable] - here[usable], prev[usable] - here[usable])
        angles[usable, k] = np.arctan2(double_area[usable], dot)
    return angles


def _sum_by_label(labels: np.ndarray, values: np.ndarray, count: int) -> np.ndarray:
    """Sum rows of values (N,3) into `count` bins by label (bincount: much faster than add.at)."""
    return np.stack(
        [np.bincount(labels, weights=values[:, axis], minlength=count) for axis in range(3)],
        axis=1,
    )


def _smooth_corner_pairs(
    faces: np.ndarray, normals: np.ndarray, usable: np.ndarray, crease_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """Corner-id pairs to join across smooth edges (see :func:`split_creases`).

    Corner (f, k) has id 3f + k.  Half-edge (f, k) runs from corner (f, k) to
    corner (f, k+1).  Sorting undirected edge keys groups the half-edges of each
    edge; only groups of exactly two are manifold.
    """
    start = faces.reshape(-1)
    end = faces[:, [1, 2, 0]].reshape(-1)
    corner = np.arange(start.size)
    next_corner = (corner - corner % 3) + (corner + 1) % 3
    key = np.minimum(start, end) * (int(faces.max(initial=0)) + 1) + np.maximum(start, end)
    order = np.argsort(key)  # order within an edge's group does not matter
    sorted_key = key[order]
    same = sorted_key[1:] == sorted_key[:-1]
    # a pair (i, i+1) is an edge with exactly two half-edges if no third shares the key
    lone_pair = same.copy()
    lone_pair[1:] &= ~same[:-1]
    lone_pair[:-1] &= ~same[1:]
    h1, h2 = order[:-1][lone_pair], order[1:][lone_pair]
    f1, f2 = h1 // 3, h2 // 3
    opposite = (start[h1] == end[h2]) & (end[h1] == start[h2])  # consistent winding
    cos_limit = np.cos(np.radians(crease_deg)) - 1e-9  # tolerance: coplanar at crease 0
    dot = np.einsum("ij,ij->i", normals[f1], normals[f2])
    smooth = opposite & usable[f1] & usable[f2] & (dot >= cos_limit)
    h1, h2 = h1[smooth], h2[smooth]
    # start of h1 is the end of h2 and vice versa
    return (np.concatenate([corner[h1], next_corner[h1]]),
            np.concatenate([next_corner[h2], corner[h2]]))


def _degenerate_corner_links(
    faces: np.ndarray, usable: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Attach each degenerate face's corners to one usable corner at the same vertex.

    A degenerate corner has no other links, so this cannot merge two groups.
    Where a vertex has only degenerate corners, they are joined to each other.
    """
    if usable.all():  # the common case: nothing to attach
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    vertex = faces.reshape(-1)
    corner_usable = np.repeat(usable, 3)
    # sort corners by vertex, usable corners first, and link all to the first
    order = np.lexsort((~corner_usable, vertex))
    sorted_vertex = vertex[order]
    is_start = np.ones(len(order), dtype=bool)
    is_start[1:] = sorted_vertex[1:] != sorted_vertex[:-1]
    head = order[np.flatnonzero(is_start)[np.cumsum(is_start) - 1]]
    links = ~corner_usable[order]
    return head[links], order[links]


def interpolation_floor(normals: np.ndarray, faces: np.ndarray) -> float:
    """A lower bound, over every face, on |Σ b_i n_i| for barycentric b (any interpolated
    normal of the face): min_i u·n_i with u the unit mean of its corners' normals (0 when
    some face's normals do not lie in one open half-space around u). In float64."""
    if len(faces) == 0:
        return 1.0
    n = np.take(np.asarray(normals, dtype=np.float64), np.asarray(faces), axis=0)
    mean = n[:, 0] + n[:, 1] + n[:, 2]
    length = np.sqrt(np.sum(mean * mean, axis=1))
    if not (length > 0).all():
        return 0.0
    # written out, not einsum: a third of the time (it is paid when a mesh is built)
    dots = n[:, :, 0] * mean[:, None, 0] + n[:, :, 1] * mean[:, None, 1] + n[:, :, 2] * mean[:, None, 2]
    bound = float((dots.min(axis=1) / length).min())
    return max(bound, 0.0)
