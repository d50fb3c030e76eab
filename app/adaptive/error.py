"""Error of an image against its reference: ꟻLIP over the object, locally, and 8-bit statistics.

Used at run time by adaptive quality (a probe's error decides a choice) and by the
benchmarks (app/bench/metrics.py re-exports these). The object's region is one
definition, `object_region`: the pixels its reference or its image covers; over an
empty region every figure is 0 (nothing drawn, nothing wrong) and the 8-bit
statistics None. The local figure is the worst tile's: per LOCAL_TILE x LOCAL_TILE
tile holding at least TILE_SHARE of object pixels, the tile's mean ꟻLIP less the same
tile's for Phong at full detail (what no choice removes: the reference's own aliasing,
the mesh's silhouette), so Phong at full detail is always inside any local bound
(docs/adaptive.md, "The local bound"). `flip_map` is flip-evaluator's own ꟻLIP (the
package the budget is stated in), for benchmarks and `--verify`; decisions use
app/adaptive/flip.py, which equals it to float32 rounding and reuses the reference's half.
"""

from __future__ import annotations

import numpy as np

# flip-evaluator's widest filter at 67 ppd reaches 10 pixels; cropping to the pixels that
# differ plus this margin gives the whole image's map, in a fraction of the time.
_FLIP_MARGIN = 32
OFF_BY = 2
LOCAL_TILE = 16
TILE_SHARE = 0.5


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


def object_region(ref_covered: np.ndarray, covered: np.ndarray) -> np.ndarray:
    """The pixels an object's error is measured over: its reference's or its image's."""
    return ref_covered | covered


def region_mean(values: np.ndarray, region: np.ndarray) -> float:
    """The mean of `values` over `region`; 0 over an empty one."""
    picked = values[region]
    return float(picked.mean()) if picked.size else 0.0


def tile_means(flip: np.ndarray, region: np.ndarray, tile: int = LOCAL_TILE) -> np.ndarray:
    """Per tile x tile tile (the last row and column of tiles may be partial), the mean of
    `flip` over its `region` pixels where they are at least TILE_SHARE of a full tile; NaN
    elsewhere."""
    h, w = flip.shape
    rows, cols = -(-h // tile), -(-w // tile)
    pad = ((0, rows * tile - h), (0, cols * tile - w))
    mask = np.pad(region, pad).reshape(rows, tile, cols, tile)
    total = np.pad(np.where(region, flip, 0.0), pad).reshape(rows, tile, cols, tile)
    n = mask.sum(axis=(1, 3))
    sums = total.sum(axis=(1, 3), dtype=np.float64)
    return np.where(n >= TILE_SHARE * tile * tile, sums / np.maximum(n, 1), np.nan)


def local_error(tiles: np.ndarray, floor: np.ndarray | None) -> float:
    """The worst tile's mean less `floor`'s same tile (a tile `floor` leaves out counts from
    0); 0 where no tile holds enough of the object."""
    if not np.isfinite(tiles).any():
        return 0.0
    excess = tiles if floor is None else tiles - np.nan_to_num(floor, nan=0.0)
    return float(max(0.0, np.nanmax(excess)))


def object_errors(ref_color: np.ndarray, region: np.ndarray, color: np.ndarray, flip: np.ndarray,
                  floor: np.ndarray | None = None) -> tuple[dict[str, float | int | None], np.ndarray]:
    """The figures of `color` against `ref_color` over `region`, given its ꟻLIP map `flip`:
    mean ꟻLIP ("flip"), the local figure against the `floor` tiles ("local"), mean/max abs
    and PSNR; and the image's tile means (a floor for others, where this is Phong at full
    detail)."""
    tiles = tile_means(flip, region)
    stats = error_stats(ref_color, color, region)
    return ({"flip": region_mean(flip, region), "local": local_error(tiles, floor),
             "mean_abs": stats["mean_abs"], "max_abs": stats["max_abs"], "psnr": stats["psnr"]},
            tiles)


def flip_map(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """flip-evaluator's per-pixel ꟻLIP error (H, W) of two 8-bit sRGB images."""
    out = np.zeros(reference.shape[:2], dtype=np.float32)
    region = flip_region(reference, test)
    if region is not None:
        out[region] = _evaluate(reference[region], test[region])
    return out


def flip_region(reference: np.ndarray, test: np.ndarray) -> tuple[slice, slice] | None:
    """The rows and columns ꟻLIP can be non-zero in: the pixels that differ plus the
    margin (None where the images are equal)."""
    ys, xs = np.nonzero(np.any(reference != test, axis=-1))
    if len(ys) == 0:
        return None
    h, w = reference.shape[:2]
    return (slice(max(ys.min() - _FLIP_MARGIN, 0), min(ys.max() + _FLIP_MARGIN + 1, h)),
            slice(max(xs.min() - _FLIP_MARGIN, 0), min(xs.max() + _FLIP_MARGIN + 1, w)))


def _evaluate(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """ꟻLIP (LDR) of two 8-bit crops by flip-evaluator: (h, w) float32."""
    import flip_evaluator  # imported when first needed: it loads its own native module

    error, _, _ = flip_evaluator.evaluate(reference.astype(np.float32) / 255.0,
                                          test.astype(np.float32) / 255.0, "LDR", applyMagma=False)
    return error[..., 0]
