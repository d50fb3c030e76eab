"""`shadelab lecture --out DIR`: draw every figure, write the PNGs, numbers.json and index.html;
`shadelab export SCENE --html OUT`: one scene's live view and its numbers per mode.

Nothing is replaced without `force`: the names a run would write are checked
before any drawing, and the gallery is one output group
(app.outputs.claim_outputs): every file is committed together at the end, so a
failure or a signal leaves the complete gallery or nothing new (not a partial
one that would block the rerun). An export is one file, written atomically.
"""

import datetime
import glob
import json
import time
from pathlib import Path

from app.errors import ShadelabError
from app.lecture.gallery import FRAGMENT_BOUND, Gallery, image_error
from app.lecture.live import (
    LiveSpec,
    ReferenceImage,
    Variant,
    analytic_key,
    data_uri,
    live_payload,
    png_bytes,
    reference_image,
)
from app.lecture.machine import machine
from app.lecture.page import PageFigure, export_html, page_html
from app.lecture.registry import FIGURES, Figure
from app.output_steps import check_replaceable
from app.outputs import OutputGroup, claim_outputs, write_atomic
from app.platforms.headless import create_context
from app.render.request import COVERAGE, DrawRequest
from app.scene.budget import Estimate, check_budget, default_limit, estimate, image_bytes
from app.scene.contract import DEFAULT_SAMPLES
from app.scene.parse import load_scene

DEFAULT_SIZE = (320, 240)
# What a figure holds per pixel of its panels: its panels and their PNGs, the float64
# ray-cast reference and the live view's images. Measured by peak RSS, each figure on its
# own between 640x480 and 1600x1200: 260 to 459 B a pixel (figure 3, the spotlight).
FIGURE_BYTES_PER_PIXEL = 512
MIN_SIZE = (64, 64)  # the plots' margins, ticks and labels (below about 40x50 they failed)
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


def _draw_one(g: Gallery, f: Figure, out: Path, group: OutputGroup) -> PageFigure:
    result = f.draw(g, load_scene(f.scene_path()))
    files, images = [], []
    for panel in result.panels:
        name, png = f"{f.stem}-{panel.name}.png", png_bytes(panel.image)
        group.add(out / name)
        group.write(out / name, lambda file, data=png: file.write(data))
        files.append(name)
        images.append(data_uri(png))  # the page embeds the very bytes written beside it
    def reference(r, scene, size) -> ReferenceImage:  # the figure's own ray casts, where it has one
        if analytic_key(scene) is None:
            return reference_image(r, scene, size)
        ref = g.reference(scene)
        return ReferenceImage(ref.color, ref.covered, "the exact surface, ray cast in float64")

    live = live_payload(g.renderer, f.live(load_scene(f.scene_path())), g.size, str(f.number), reference)
    g.forget()
    return PageFigure(f.number, f.title, f.slide, result, files, images, live)


def check_figures(figures: list[Figure], size: tuple[int, int], limit: int | None) -> None:
    """Each figure's estimate must fit `limit` (default half the available memory), checked
    for all before any is drawn: its scene's meshes (app/scene/budget.py), then
    FIGURE_BYTES_PER_PIXEL a pixel of its panels, and one image at the size its frame
    times are taken at."""
    limit = default_limit() if limit is None else limit
    images = (size[0] * size[1] * FIGURE_BYTES_PER_PIXEL
              + image_bytes(FRAGMENT_BOUND, DEFAULT_SAMPLES))
    for f in figures:
        meshes = estimate(load_scene(f.scene_path())).meshes
        check_budget(Estimate(meshes, images), limit,
                     f"lecture figure {f.number} at {size[0]}x{size[1]}")


def run_lecture(out: Path, size: tuple[int, int] | None = None, force: bool = False,
                figures: list[Figure] | None = None, backend: str = "auto",
                max_memory: int | None = None) -> Path:
    """Draw `figures` (default: all) into `out`; returns the index.html path. Each figure's
    memory estimate must fit `max_memory` (default: half the available memory)."""
    figures = figures or FIGURES
    size = tuple(size or DEFAULT_SIZE)
    if size[0] < MIN_SIZE[0] or size[1] < MIN_SIZE[1]:
        raise ShadelabError(f"--size {size[0]}x{size[1]}: below the lecture's smallest panel size, "
                            f"{MIN_SIZE[0]}x{MIN_SIZE[1]}")
    out = Path(out)
    check_figures(figures, size, max_memory)  # before any output is claimed or drawn
    with _claim(out, figures, force) as group:
        drawn, facts, run = _draw_all(out, figures, size, backend, group)
        numbers = {"machine": facts, "run": run,
                   "figures": {str(p.number): {"title": p.title, "slide": p.slide,
                                               "reference": p.result.reference,
                                               "measures": p.result.measures,
                                               "sampling": p.result.sampling,
                                               "caption": p.result.caption,
                                               "numbers": p.result.numbers,
                                               "values": p.result.values,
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


def _export_numbers(g: Gallery, scene, size: tuple[int, int]) -> list[tuple[str, str]]:
    """Per mode: where the equation runs, its evaluations in one frame, its error against the
    float64 reference of the same view."""
    r = g.renderer
    ref = reference_image(r, scene, size)
    rows = [("reference", ref.about)]
    where = {"flat": "vertex shader, once per face", "gouraud": "vertex shader, once per vertex and side",
             "phong": "fragment shader, once per covered pixel"}
    for mode in ("flat", "gouraud", "phong"):
        r.load(scene)
        t = r.render(DrawRequest(mode, size, outputs={COVERAGE}, count_fragments=True))
        rows.append((f"{mode}: where the equation runs", where[mode]))
        rows.append((f"{mode}: lighting evaluations per frame", f"{t.stats.evaluations}"))
        rows.append((f"{mode}: error against the reference", image_error(t.color, t.covered, ref).text()))
    return rows


def run_export(scene_path: Path, out: Path, size: tuple[int, int] | None = None, force: bool = False,
               up: str | None = None, backend: str = "auto") -> Path:
    """Write `out`: the live WebGL2 view of a scene or mesh file (its own camera, or its framing)
    with flat, Gouraud and Phong and their numbers. Raises ShadelabError for a bad scene, an
    existing `out` without `force`, or no OpenGL."""
    from app.scene.parse import load_scene_or_mesh

    out = Path(out)
    check_replaceable([out], force)
    scene = load_scene_or_mesh(Path(scene_path), up, size)
    size = tuple(size or scene.render.size)
    with create_context(backend) as headless:
        g = Gallery(headless.ctx, size)
        try:
            payload = live_payload(g.renderer, LiveSpec([Variant("", scene)]), size, Path(scene_path).name)
            rows = _export_numbers(g, scene, size)
        finally:
            g.release()
    html = export_html(Path(scene_path).name, payload, rows)
    return write_atomic(out, lambda f: f.write(html.encode()), overwrite=force)
