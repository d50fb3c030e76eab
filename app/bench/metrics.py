"""Accuracy of a rendered image against the ray-cast reference.

Three regions, so geometry error and shading error are not mixed:

- total: every pixel of the image (silhouette, coverage mismatches, background);
- object: pixels either image covers: the total without the background both
  agree on, so its means do not shrink as the object fills less of the image
  (the recommendation's budget is on this one);
- shading: pixels covered in both images whose 3x3 neighbourhood is covered in
  both too, i.e. the silhouette band excluded, where only the lighting differs.

Errors are on 8-bit values: mean and max absolute difference over all channels,
PSNR (peak 255), the share of pixels with some channel off by more than 2, and
ꟻLIP (NVIDIA's perceptual difference, `flip-evaluator`, LDR, default 67 pixels
per degree), whose per-pixel map is averaged over each region.
"""

from __future__ import annotations

import numpy as np

# The per-pixel metrics live with adaptive quality, which measures them at run time
# too; re-exported here, where the benchmarks and their tests import them.
from app.adaptive.error import OFF_BY, error_stats, flip_map, object_region, region_mean

__all__ = ["OFF_BY", "accuracy", "error_stats", "flip_map", "interior"]


def interior(covered_a: np.ndarray, covered_b: np.ndarray) -> np.ndarray:
    """Pixels covered in both masks together with their eight neighbours."""
    both = np.pad(covered_a & covered_b, 1, constant_values=False)
    h, w = covered_a.shape
    out = np.ones((h, w), dtype=bool)
    for dy in range(3):
        for dx in range(3):
            out &= both[dy:dy + h, dx:dx + w]
    return out


def accuracy(ref_color: np.ndarray, ref_covered: np.ndarray, color: np.ndarray,
             covered: np.ndarray) -> tuple[dict[str, float | int | None], np.ndarray]:
    """All accuracy columns of one cell, and its ꟻLIP map (for the image strip)."""
    flip = flip_map(ref_color, color)
    shading = interior(ref_covered, covered)
    row: dict[str, float | int | None] = {}
    obj = object_region(ref_covered, covered)
    for region, mask in (("total", None), ("object", obj), ("shading", shading)):
        for key, value in error_stats(ref_color, color, mask).items():
            row[f"{region}_{key}"] = value
        values = flip if mask is None else flip[mask]
        row[f"{region}_flip"] = float(values.mean()) if values.size else None
    row["object_flip"] = region_mean(flip, obj)  # the one definition: 0 over no pixels
    row["shading_pixels"] = int(shading.sum())
    # geometry: pixels one image covers and the other does not
    row["coverage_mismatch"] = int(np.sum(ref_covered ^ covered))
    return row, flip
