"""`shadelab lecture --out DIR`: draw every figure, write the PNGs, numbers.json and index.html.

Nothing in DIR is replaced without `force`: the names a run would write are
checked before any drawing, and the gallery is one output group
(app.files.claim_outputs): every file is committed together at the end, so a
failure or a signal leaves the complete gallery or nothing new (not a partial
one that would block the rerun).
"""

import datetime
import glob
import json
import time
from pathlib import Path

import numpy as np
from PIL import Image

from app.errors import ShadelabError
from app.files import OutputGroup, check_replaceable, claim_outputs
from app.lecture.gallery import Gallery
from app.lecture.machine import machine
from app.lecture.page import PageFigure, page_html
from app.lecture.registry import FIGURES, Figure
from app.platforms.headless import create_context
from app.scene.parse import load_scene

DEFAULT_SIZE = (320, 240)
INDEX, NUMBERS = "index.html", "numbers.json"


def _clashes(out: Path, figures: list[Figure]) -> list[str]:
    """Files of DIR that this run would write."""
    names = [out / INDEX, out / NUMBERS]
    found = [str(p) for p in names if p.exists() or p.is_symlink()]
    for f in figures:
        found += sorted(glob.glob(str(out / f"{glob.escape(f.stem)}-*.png")))
    return found


def _claim(out: Path, figures: list[Figure], force: bool) -> OutputGroup:
    """The gallery's output group: DIR (made if missing), its index and numbers; the
    figures' PNGs, named once drawn, join it as they are (`_draw_one`)."""
    if out.exists() and not out.is_dir():
        raise ShadelabError(f"{out}: exists and is not a folder")
    check_replaceable(_clashes(out, figures) if out.exists() else [], force)
    return claim_outputs([out / INDEX, out / NUMBERS], overwrite=force, folders=[out])


def _write_png(group: OutputGroup, path: Path, image: np.ndarray) -> None:
    group.add(path)
    group.write(path, lambda f: Image.fromarray(image).save(f, format="PNG"))


def _draw_one(g: Gallery, f: Figure, out: Path, group: OutputGroup) -> PageFigure:
    result = f.draw(g, load_scene(f.scene_path()))
    files = []
    for panel in result.panels:
        name = f"{f.stem}-{panel.name}.png"
        _write_png(group, out / name, panel.image)
        files.append(name)
    return PageFigure(f.number, f.title, result, files)


def run_lecture(out: Path, size: tuple[int, int] | None = None, force: bool = False,
                figures: list[Figure] | None = None, backend: str = "auto") -> Path:
    """Draw `figures` (default: all) into `out`; returns the index.html path."""
    figures = figures or FIGURES
    size = tuple(size or DEFAULT_SIZE)
    out = Path(out)
    with _claim(out, figures, force) as group:
        drawn, facts, run = _draw_all(out, figures, size, backend, group)
        numbers = {"machine": facts, "run": run,
                   "figures": {str(p.number): {"title": p.title, "caption": p.result.caption,
                                               "numbers": p.result.numbers, "values": p.result.values,
                                               "files": p.files} for p in drawn}}
        group.write_bytes(out / NUMBERS, json.dumps(numbers, indent=2, default=float).encode())
        group.write_bytes(out / INDEX, page_html(drawn, facts, run).encode())
    return out / INDEX


def _draw_all(out: Path, figures: list[Figure], size: tuple[int, int], backend: str,
              group: OutputGroup) -> tuple[list[PageFigure], dict, dict]:
    """Every figure drawn into `group`, with the machine's facts and the run's."""
    start = time.perf_counter()
    drawn: list[PageFigure] = []
    with create_context(backend) as headless:
        facts = machine(headless.ctx)
        g = Gallery(headless.ctx, size)
        try:
            for k, f in enumerate(figures, start=1):
                t0 = time.perf_counter()
                print(f"figure {k} of {len(figures)}: {f.number}. {f.title}", end="", flush=True)
                drawn.append(_draw_one(g, f, out, group))
                print(f" ({time.perf_counter() - t0:.1f} s)", flush=True)
        finally:
            g.release()
    seconds = time.perf_counter() - start
    run = {"panel size": f"{size[0]}x{size[1]}", "date": datetime.date.today().isoformat(),
           "run time": f"{seconds:.1f} s for {len(drawn)} figures"}
    return drawn, facts, run
