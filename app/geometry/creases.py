"""The default crease angle of a mesh, read off its dihedral angles.

A scanned or subdivided surface bends a little at every edge: its dihedral angles fall
off smoothly from 0 with a long, thin tail (noise), and any fixed crease angle cuts
that tail into seams. A CAD part is flat or gently curved between feature edges that
are much sharper: its histogram has a gap, then a peak. `choose_crease` looks for that
gap between VALLEY_RANGE and a peak at least PEAK_RATIO times as full beyond it; with
one, the crease angle is the middle of the gap (edges beyond it stay sharp); without,
the mesh is smooth. docs/meshes.md shows the histograms and pictures of the public meshes.
"""

from dataclasses import dataclass

import numpy as np

from app.geometry.normals import NO_SPLIT, face_normals, weld

BIN = 5.0                    # degrees per histogram bin
VALLEY_RANGE = (20.0, 75.0)  # degrees: where the gap between bend and feature is sought
PEAK_RATIO = 4.0             # the feature peak is this many times the gap's count, at least
MIN_FEATURES = 4             # edges, and ...
MIN_FEATURE_SHARE = 0.002    # ... this share of the edges: fewer sharp edges are noise
GAP_SPARE = 0.0005           # a bin holding at most gap + this share of the edges is gap too


@dataclass(frozen=True)
class CreaseChoice:
    """`angle`: the crease angle (NO_SPLIT: smooth); `features`: the edges sharper than it;
    `edges`: the manifold edges measured."""

    angle: float
    features: int
    edges: int

    @property
    def smooth(self) -> bool:
        return self.angle >= NO_SPLIT


def dihedral_angles(positions: np.ndarray, faces: np.ndarray, welded: bool = True
                    ) -> np.ndarray:
    """Degrees between the normals of the two faces of each manifold edge (an edge of
    exactly two usable faces), after welding equal positions unless `welded` is False
    (then edges are the file's own, by vertex index)."""
    if welded:
        positions, faces = weld(positions, faces)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    normals, area = face_normals(positions, faces)
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(faces)), 3)
    order = np.lexsort(edges.T[::-1])
    edges, owner = edges[order], owner[order]
    starts = np.flatnonzero(np.r_[True, (edges[1:] != edges[:-1]).any(axis=1)])
    runs = np.diff(np.r_[starts, len(edges)])
    first = starts[runs == 2]
    a, b = owner[first], owner[first + 1]
    usable = (area[a] > 0) & (area[b] > 0)
    cosine = np.clip(np.einsum("ij,ij->i", normals[a[usable]], normals[b[usable]]), -1.0, 1.0)
    return np.degrees(np.arccos(cosine))


def choose_crease(angles: np.ndarray) -> CreaseChoice:
    """The crease angle the dihedral `angles` (degrees, dihedral_angles) call for."""
    angles = np.asarray(angles, dtype=np.float64)
    counts, _ = np.histogram(angles, bins=np.arange(0.0, 180.0 + BIN, BIN))
    lo, hi = (int(v // BIN) for v in VALLEY_RANGE)
    valley = lo + int(np.argmin(counts[lo:hi]))
    beyond = counts[valley + 1:]
    features = int(beyond.sum())
    needed = max(MIN_FEATURES, MIN_FEATURE_SHARE * len(angles))
    if not len(beyond) or beyond.max() < PEAK_RATIO * max(counts[valley], 1) or features < needed:
        return CreaseChoice(NO_SPLIT, 0, len(angles))
    spare = counts[valley] + max(1.0, GAP_SPARE * len(angles))
    start = end = valley
    while start > lo and counts[start - 1] <= spare:
        start -= 1
    while end + 1 < hi and counts[end + 1] <= spare:
        end += 1
    angle = (start + end + 1) / 2 * BIN
    return CreaseChoice(angle, int((angles > angle).sum()), len(angles))


def smoothed_features(positions: np.ndarray, faces: np.ndarray, angle: float) -> int:
    """How many edges sharper than `angle` a mesh's own vertices are shared across (so its
    per-vertex normals, one per vertex, smooth them over)."""
    return int((dihedral_angles(positions, faces, welded=False) > angle).sum())
