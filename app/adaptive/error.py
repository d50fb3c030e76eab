"""Error of an image against its reference: ꟻLIP and the 8-bit statistics.

Used at run time by adaptive quality (a probe's error decides a choice) and by
the benchmarks (app/bench/metrics.py re-exports these). ꟻLIP is NVIDIA's
flip-evaluator, a dependency of the package: `--mode auto`'s budget is stated in it.
"""

from __future__ import annotations

import numpy as np

# ꟻLIP's widest filter at 67 ppd reaches about 14 pixels; cropping to the pixels
# that differ plus this margin gives the full image's map exactly, in half the time.
_FLIP_MARGIN = 32
OFF_BY = 2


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
    import flip_evaluator  # imported when first needed: it loads its own native module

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




def object_errors(ref_color: np.ndarray, ref_covered: np.ndarray, color: np.ndarray,
                  covered: np.ndarray) -> dict[str, float | int | None]:
    """Mean ꟻLIP, mean/max abs, PSNR over the pixels either image covers (the object)."""
    mask = ref_covered | covered
    flip = flip_map(ref_color, color)[mask]
    stats = error_stats(ref_color, color, mask)
    return {"flip": float(flip.mean()) if flip.size else 0.0, "mean_abs": stats["mean_abs"],
            "max_abs": stats["max_abs"], "psnr": stats["psnr"]}
