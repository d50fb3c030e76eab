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

# ꟻLIP's widest filter at 67 ppd reaches about 14 pixels; cropping to the pixels
# that differ plus this margin gives the full image's map exactly, in half the time.
_FLIP_MARGIN = 32
OFF_BY = 2


def interior(covered_a: np.ndarray, covered_b: np.ndarray) -> np.ndarray:
    """Pixels covered in both masks together with their eight neighbours."""
    both = np.pad(covered_a & covered_b, 1, constant_values=False)
    h, w = covered_a.shape
    out = np.ones((h, w), dtype=bool)
    for dy in range(3):
        for dx in range(3):
            out &= both[dy:dy + h, dx:dx + w]
    return out


def error_stats(reference: np.ndarray, test: np.ndarray, mask: np.ndarray | None = None
                ) -> dict[str, float | None]:
    """Mean/max absolute error, PSNR and share off by more than 2/255 (8-bit images)."""
    diff = np.abs(reference.astype(np.int16) - test.astype(np.int16))
    if mask is not None:
        diff = diff[mask]
    diff = diff.reshape(-1, 3)
    if len(diff) == 0:
        return {"mean_abs": None, "max_abs": None, "psnr": None, "share_off": None}
    mse = float(np.mean(diff.astype(np.float64) ** 2))
    return {"mean_abs": float(diff.mean()), "max_abs": int(diff.max()),
            # identical images have no finite PSNR: reported as None, never inf
            "psnr": 10.0 * np.log10(255.0**2 / mse) if mse > 0 else None,
            "share_off": float(np.mean(diff.max(axis=1) > OFF_BY))}


def flip_map(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """The per-pixel ꟻLIP error (H, W) of two 8-bit sRGB images."""
    import flip_evaluator  # an optional dependency: shadelab[bench]

    out = np.zeros(reference.shape[:2], dtype=np.float32)
    ys, xs = np.nonzero(np.any(reference != test, axis=-1))
    if len(ys) == 0:
        return out
    h, w = out.shape
    rows = slice(max(ys.min() - _FLIP_MARGIN, 0), min(ys.max() + _FLIP_MARGIN + 1, h))
    cols = slice(max(xs.min() - _FLIP_MARGIN, 0), min(xs.max() + _FLIP_MARGIN + 1, w))
    ref = reference[rows, cols].astype(np.float32) / 255.0
    tst = test[rows, cols].astype(np.float32) / 255.0
    error, _, _ = flip_evaluator.evaluate(ref, tst, "LDR", applyMagma=False)
    out[rows, cols] = error[..., 0]
    return out


def accuracy(ref_color: np.ndarray, ref_covered: np.ndarray, color: np.ndarray,
             covered: np.ndarray) -> tuple[dict[str, float | int | None], np.ndarray]:
    """All accuracy columns of one cell, and its ꟻLIP map (for the image strip)."""
    flip = flip_map(ref_color, color)
    shading = interior(ref_covered, covered)
    row: dict[str, float | int | None] = {}
    for region, mask in (("total", None), ("object", ref_covered | covered), ("shading", shading)):
        for key, value in error_stats(ref_color, color, mask).items():
            row[f"{region}_{key}"] = value
        values = flip if mask is None else flip[mask]
        row[f"{region}_flip"] = float(values.mean()) if values.size else None
    row["shading_pixels"] = int(shading.sum())
    # geometry: pixels one image covers and the other does not
    row["coverage_mismatch"] = int(np.sum(ref_covered ^ covered))
    return row, flip
