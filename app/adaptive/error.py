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
# A tile (a unit of a viewer's decision) is evaluated with _TILE_MARGIN pixels of context:
# 16 >= that 14-px reach, so its pixels equal the whole map's (tests/adaptive/test_pieces.py),
# at (80 + 32)^2 / 80^2 = 2x the pixels of one whole evaluation, about 12 ms a tile on llvmpipe's
# 2-core host when quiet.
_TILE_MARGIN = 16
FLIP_TILE = 80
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


def flip_tiles(reference: np.ndarray, test: np.ndarray, tile: int = FLIP_TILE
               ) -> list[tuple[slice, slice]]:
    """`flip_region` cut into tiles of at most `tile` x `tile` pixels, row by row."""
    region = flip_region(reference, test)
    if region is None:
        return []
    rows, cols = region
    return [(slice(r, min(r + tile, rows.stop)), slice(c, min(c + tile, cols.stop)))
            for r in range(rows.start, rows.stop, tile) for c in range(cols.start, cols.stop, tile)]


def flip_tile(reference: np.ndarray, test: np.ndarray, tile: tuple[slice, slice]) -> np.ndarray:
    """ꟻLIP of the pixels of `tile`, evaluated with _TILE_MARGIN pixels of context on each
    side: the filters reach no further, so it equals those pixels of `flip_map`."""
    rows, cols = tile
    h, w = reference.shape[:2]
    crop = (slice(max(rows.start - _TILE_MARGIN, 0), min(rows.stop + _TILE_MARGIN, h)),
            slice(max(cols.start - _TILE_MARGIN, 0), min(cols.stop + _TILE_MARGIN, w)))
    error = _evaluate(reference[crop], test[crop])
    return error[rows.start - crop[0].start:rows.stop - crop[0].start,
                 cols.start - crop[1].start:cols.stop - crop[1].start]


def flip_map_tiled(reference: np.ndarray, test: np.ndarray, tile: int = FLIP_TILE) -> np.ndarray:
    """`flip_map`, one tile at a time (what a viewer spreads over frames)."""
    out = np.zeros(reference.shape[:2], dtype=np.float32)
    for t in flip_tiles(reference, test, tile):
        out[t] = flip_tile(reference, test, t)
    return out


def _evaluate(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """ꟻLIP (LDR) of two 8-bit crops: (h, w) float32."""
    import flip_evaluator  # imported when first needed: it loads its own native module

    error, _, _ = flip_evaluator.evaluate(reference.astype(np.float32) / 255.0,
                                          test.astype(np.float32) / 255.0, "LDR", applyMagma=False)
    return error[..., 0]


def warm_up_flip() -> None:
    """Pay ꟻLIP's first-call cost (~30 ms on llvmpipe's machine, whatever the size) now, on
    an 8 x 8 image: a viewer does it in the frame that starts a session, so no ꟻLIP tile,
    a unit of work sized to fit a frame's slice, carries it."""
    _evaluate(np.zeros((8, 8, 3), np.uint8), np.full((8, 8, 3), 255, np.uint8))


def object_errors(ref_color: np.ndarray, ref_covered: np.ndarray, color: np.ndarray,
                  covered: np.ndarray, flip: np.ndarray | None = None
                  ) -> dict[str, float | int | None]:
    """Mean ꟻLIP, mean/max abs, PSNR over the pixels either image covers (the object);
    `flip` is the ꟻLIP map where it is already known (made by tiles)."""
    mask = ref_covered | covered
    flip = (flip_map(ref_color, color) if flip is None else flip)[mask]
    stats = error_stats(ref_color, color, mask)
    return {"flip": float(flip.mean()) if flip.size else 0.0, "mean_abs": stats["mean_abs"],
            "max_abs": stats["max_abs"], "psnr": stats["psnr"]}
