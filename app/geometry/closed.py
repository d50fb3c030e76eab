"""Whether a mesh is a closed surface, and which way its faces wind: what culling needs.

A mesh is closed and consistently wound when, after welding vertices at equal positions
(crease splitting duplicates them), every edge belongs to exactly two faces that run it
in opposite directions. Then each connected part is an orientable closed surface, and
its signed volume says whether its faces wind counter-clockwise seen from outside
(outward, > 0) or the other way. From a point outside every part, a ray enters a part
through a face that faces it and leaves through one that faces away, so no face that
faces away is ever the nearest: those are safe to cull (app/render/culling.py).
"""

from __future__ import annotations

import numpy as np

OUTWARD, INWARD, OPEN = 1, -1, 0


def closed_orientation(positions: np.ndarray, faces: np.ndarray) -> int:
    """OUTWARD if every part of the mesh is closed, consistently wound and encloses positive
    volume; INWARD if every part encloses negative volume; OPEN otherwise (an edge with one
    or three faces, two faces running an edge the same way, a degenerate face, parts wound
    differently, or a part enclosing no volume)."""
    faces = np.asarray(faces, dtype=np.int64)
    if len(faces) == 0:
        return OPEN
    # + 0.0 turns -0.0 into 0.0, so that equal positions have equal bytes
    raw = np.ascontiguousarray(np.asarray(positions, dtype=np.float64) + 0.0)
    _, ids = np.unique(raw.view(np.dtype((np.void, 24))).ravel(), return_inverse=True)
    welded = ids.reshape(-1)[faces]
    if (np.diff(np.sort(welded, axis=1), axis=1) == 0).any():
        return OPEN  # a face with two corners at one position
    start, end = welded.ravel(), np.roll(welded, -1, axis=1).ravel()
    n = int(ids.max()) + 1
    key = np.minimum(start, end) * n + np.maximum(start, end)
    order = np.argsort(key)
    key, forward = key[order], (start < end)[order]
    if len(key) % 2 or not (key[0::2] == key[1::2]).all():
        return OPEN  # some edge is not shared by exactly two faces
    if (key[2::2] == key[1:-1:2]).any():
        return OPEN  # an edge shared by four or more faces
    if (forward[0::2] == forward[1::2]).any():
        return OPEN  # two faces run an edge the same way: the winding flips there
    edge_faces = (order // 3).reshape(-1, 2)
    volumes = _part_volumes(np.asarray(positions, dtype=np.float64), faces, edge_faces)
    if (volumes > 0).all():
        return OUTWARD
    if (volumes < 0).all():
        return INWARD
    return OPEN


def _part_volumes(positions: np.ndarray, faces: np.ndarray, edge_faces: np.ndarray
                  ) -> np.ndarray:
    """Six times the signed volume each connected part encloses (parts joined by edges)."""
    label = np.arange(len(faces))
    a, b = edge_faces[:, 0], edge_faces[:, 1]
    while True:  # each face takes the smallest label of its part: hook, then jump to the root
        low = np.minimum(label[a], label[b])
        new = label.copy()
        np.minimum.at(new, label[a], low)  # roots hook under the smaller root
        np.minimum.at(new, label[b], low)
        while not np.array_equal(new[new], new):
            new = new[new]
        if np.array_equal(new, label):
            break
        label = new
    v0, v1, v2 = (positions[faces[:, k]] for k in range(3))
    signed = np.einsum("ij,ij->i", v0, np.cross(v1, v2))
    sums = np.bincount(label, weights=signed, minlength=len(faces))
    return sums[label == np.arange(len(faces))]  # a part's sum sits at its root face
