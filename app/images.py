"""Writing images: labelled strips, and PNGs that never clobber the user's files."""

import os
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from app.errors import ShadelabError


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


def unique_path(path: Path) -> Path:
    """`path` if free, else the first free `stem-N.suffix` beside it."""
    candidate, n = path, 1
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return candidate


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_png(image: np.ndarray, path: Path, overwrite: bool = False) -> Path:
    """Write atomically (temp file then rename); refuse to replace a file unless asked."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise ShadelabError(f"{path}: already exists (use --force to overwrite)")
    if not path.parent.is_dir():
        raise ShadelabError(f"{path}: folder {path.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=".shadelab-", suffix=".png", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            Image.fromarray(image).save(f, format="PNG")
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        if overwrite:
            os.replace(tmp, path)
        else:  # link fails if the name was taken meanwhile: never clobbers
            os.link(tmp, path)
            os.unlink(tmp)
    except FileExistsError:
        Path(tmp).unlink(missing_ok=True)
        raise ShadelabError(f"{path}: already exists (use --force to overwrite)") from None
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise ShadelabError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path
