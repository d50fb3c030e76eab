"""Image strips for a few cells: reference | flat | Gouraud | Phong | ꟻLIP heat maps.

Labels say FLIP: the default font has no glyph for the reversed F. Each row's
title (faces, shininess) has a band of its own above the row, and the panels'
labels are short, so no label is wider than the smallest (160 px) panel.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.bench.report import faces_label
from app.images import labelled_strip, write_png

TITLE_HEIGHT = 22


def heat_map(error: np.ndarray) -> np.ndarray:
    """ꟻLIP values in [0, 1] as magma colours (H, W, 3) uint8."""
    from matplotlib import colormaps  # an optional dependency: shadelab[bench]

    rgba = colormaps["magma"](np.clip(error, 0.0, 1.0))
    return (rgba[..., :3] * 255.0 + 0.5).astype(np.uint8)


class StripRow:
    """The images of one (size, faces, shininess), gathered as its modes are measured."""

    def __init__(self, faces: int, shininess: float, reference: np.ndarray) -> None:
        self.title = f"{faces_label(faces)} faces, shininess n={shininess:g}"
        self.images: dict[str, np.ndarray] = {"reference": reference}
        self.errors: dict[str, np.ndarray] = {}

    def add(self, mode: str, color: np.ndarray, flip: np.ndarray) -> None:
        self.images[mode] = color
        self.errors[f"FLIP {mode} {flip.mean():.3f}"] = heat_map(flip)

    def labels(self) -> list[str]:
        return [*self.images, *self.errors]

    def image(self) -> np.ndarray:
        panels = labelled_strip({**self.images, **self.errors})
        return np.vstack([title_band(self.heading(), panels.shape[1]), panels])

    def heading(self) -> str:
        return f"{self.title}: float64 reference, the three modes, each mode's FLIP map (its mean)"


def title_band(text: str, width: int) -> np.ndarray:
    """A dark band with `text` in it, as wide as the row below."""
    from PIL import Image, ImageDraw

    band = Image.new("RGB", (width, TITLE_HEIGHT))
    ImageDraw.Draw(band).text((8, 4), text, fill=(255, 255, 255), font=title_font())
    return np.asarray(band)


def title_font():
    from PIL import ImageFont

    return ImageFont.load_default(size=14)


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
