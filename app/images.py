"""Writing images: labelled strips, and PNGs that never clobber the user's files."""

from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from app.errors import ShadelabError
from app.outputs import write_atomic, write_new


def labelled_strip(images: dict[str, np.ndarray], gap: int = 4) -> np.ndarray:
    """Images side by side, each with its name written in its top-left corner."""
    h = max(img.shape[0] for img in images.values())
    tiles = []
    for label, img in images.items():
        tile = Image.fromarray(img)
        draw = ImageDraw.Draw(tile)
        font = ImageFont.load_default(size=max(12, h // 20))
        draw.text((8, 6), label, fill=(255, 255, 255), font=font, stroke_width=2,
                  stroke_fill=(0, 0, 0))
        tiles.append(np.asarray(tile))
        tiles.append(np.zeros((h, gap, 3), np.uint8))
    return np.hstack(tiles[:-1])


IMAGE_FORMATS = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG"}


def image_format(path: Path) -> str:
    """The Pillow format for an output name, from its suffix; other suffixes are refused."""
    fmt = IMAGE_FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise ShadelabError(f"{path}: unsupported image type {Path(path).suffix or '(none)'!r} "
                            f"(use {', '.join(IMAGE_FORMATS)})")
    return fmt


def _encoder(image: np.ndarray, fmt: str) -> Callable[[BinaryIO], None]:
    def write(f: BinaryIO) -> None:
        Image.fromarray(image).save(f, format=fmt, **({"quality": 95} if fmt == "JPEG" else {}))
    return write


def image_writer(image: np.ndarray, path: Path) -> Callable[[BinaryIO], None]:
    """What writes `image` to a file named `path` (PNG or JPEG by its suffix), for
    an output group (app.outputs.claim_outputs)."""
    return _encoder(image, image_format(path))


def write_image(image: np.ndarray, path: Path, overwrite: bool = False) -> Path:
    """PNG or JPEG by suffix, written atomically; refuses to replace a file unless asked."""
    return write_atomic(path, _encoder(image, image_format(path)), overwrite)


def write_new_image(image: np.ndarray, path: Path) -> Path:
    """As write_image, at `path` or the first free `stem-N.suffix` (claimed atomically)."""
    return write_new(path, _encoder(image, image_format(path)))


def write_png(image: np.ndarray, path: Path, overwrite: bool = False) -> Path:
    """Write a PNG atomically (temp file then rename); refuse to replace a file unless asked."""
    return write_atomic(path, _encoder(image, "PNG"), overwrite)
