"""Image strips for a few cells: reference | flat | Gouraud | Phong | ꟻLIP heat maps.

Labels say FLIP: the default font has no glyph for the reversed F.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.bench.report import faces_label
from app.images import labelled_strip, write_png


def heat_map(error: np.ndarray) -> np.ndarray:
    """ꟻLIP values in [0, 1] as magma colours (H, W, 3) uint8."""
    from matplotlib import colormaps  # an optional dependency: shadelab[bench]

    rgba = colormaps["magma"](np.clip(error, 0.0, 1.0))
    return (rgba[..., :3] * 255.0 + 0.5).astype(np.uint8)


class StripRow:
    """The images of one (size, faces, shininess), gathered as its modes are measured."""

    def __init__(self, faces: int, shininess: float, reference: np.ndarray) -> None:
        self.title = f"{faces_label(faces)} faces, n={shininess:g}"
        self.images: dict[str, np.ndarray] = {f"reference ({self.title})": reference}
        self.errors: dict[str, np.ndarray] = {}

    def add(self, mode: str, color: np.ndarray, flip: np.ndarray) -> None:
        self.images[mode] = color
        self.errors[f"FLIP {mode} (mean {flip.mean():.3f})"] = heat_map(flip)

    def image(self) -> np.ndarray:
        return labelled_strip({**self.images, **self.errors})


def write_strip(rows: list[StripRow], path: Path, overwrite: bool) -> Path | None:
    """The rows stacked into one PNG; None if no row was measured."""
    images = [row.image() for row in rows if len(row.errors)]
    if not images:
        return None
    width = max(img.shape[1] for img in images)
    gap = np.zeros((6, width, 3), np.uint8)
    padded = [np.pad(img, ((0, 0), (0, width - img.shape[1]), (0, 0))) for img in images]
    stacked = np.vstack([part for img in padded for part in (img, gap)][:-1])
    return write_png(stacked, path, overwrite=overwrite)
