"""One run of `shadelab lecture` per test session, at a small size, shared by the lecture tests."""

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from PIL import Image

from tests.support.cli import REPO, shadelab

SIZE = (160, 120)
SCENES = REPO / "assets" / "scenes" / "lecture"


@dataclass
class GalleryRun:
    out: Path
    stdout: str
    numbers: dict

    def png(self, name: str) -> np.ndarray:
        return np.asarray(Image.open(self.out / name).convert("RGB"))

    def figure(self, number: int) -> dict:
        return self.numbers["figures"][str(number)]

    def panel(self, number: int, name: str) -> np.ndarray:
        files = [f for f in self.figure(number)["files"] if f.endswith(f"-{name}.png")]
        assert len(files) == 1, (number, name, self.figure(number)["files"])
        return self.png(files[0])


@cache
def gallery_run(base: Path) -> GalleryRun:
    out = base / "gallery"
    r = shadelab("lecture", "--out", str(out), "--size", f"{SIZE[0]}x{SIZE[1]}", cwd=base)
    assert r.returncode == 0, r.stderr
    return GalleryRun(out, r.stdout, json.loads((out / "numbers.json").read_text()))
