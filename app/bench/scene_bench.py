"""`shadelab bench SCENE`: the speed/accuracy trade measured on the user's own scene.

For each object (drawn alone, through the scene's camera and lights) and for
the whole image, every mode x level of detail x size: frame time (median and
spread, all levels of a scope interleaved as the matrix is), lighting
evaluations, and the error against the scene's reference (app/adaptive/
reference.py: the ray-cast for analytic shapes, else k x k supersampled Phong
of the full-detail meshes, whose own convergence, k against 2k, is reported).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import time
from pathlib import Path

from app.adaptive.choose import check_budget
from app.adaptive.reference import alone, convergence, is_analytic, reference
from app.adaptive.session import Session
from app.adaptive.timing import TimingLoop
from app.argparsing import ArgumentParser, int_in, size_arg
from app.bench.command import (
    MAX_FRAMES,
    MAX_ROUNDS,
    MIN_FRAMES,
    WARMUP_ARG,
    common_options,
    csv_of,
    require_optional,
)
from app.bench.machine import machine_info, machine_lines
from app.bench.metrics import accuracy
from app.bench.plot import pareto_plot
from app.bench.report import faces_label
from app.errors import ShadelabError, print_notes
from app.outputs import OutputGroup, claim_outputs
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest
from app.scene.contract import MODES, Scene
from app.scene.object_mesh import scene_notes
from app.scene.parse import load_scene_or_mesh
from app.scene.visibility import why_nothing_is_visible

FIELDS = ("scope", "mesh", "mode", "level", "lod", "faces", "vertices", "width", "height",
          "shininess", "ms_median", "ms_p25", "ms_p75", "ms_min", "ms_max", "frames", "evaluations",
          "per", "object_flip", "object_mean_abs", "object_max_abs", "object_psnr", "total_flip",
          "total_psnr", "reference")


def load_bench_scene(path: Path) -> Scene:
    """The one place a bench turns a path into a Scene: a scene TOML, or a mesh file in its
    default scene (app/scene/from_mesh.py)."""
    return load_scene_or_mesh(path)


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="shadelab bench SCENE", description="Frame time against error, per "
                       "object and for the whole image, for every mode and level of detail.")
    p.add_argument("scene", type=Path, help="scene TOML, or a mesh file (OBJ, PLY, STL, OFF, glTF/GLB)")
    common_options(p, "out/bench-scene")
    p.add_argument("--sizes", type=csv_of(size_arg), help="e.g. 320x240,640x480 (default: the scene's)")
    p.add_argument("--frames", type=int_in(MIN_FRAMES, MAX_FRAMES), default=MIN_FRAMES,
                   help=f"timed frames per cell (at least {MIN_FRAMES})")
    p.add_argument("--warmup", type=WARMUP_ARG, default=3, help="untimed frames first")
    p.add_argument("--rounds", type=int_in(1, MAX_ROUNDS), default=3,
                   help="visits to each level its frames are spread over")
    p.add_argument("--k", type=int_in(1, MAX_K), default=2,
                   help=f"supersampling of the mesh reference (k x k, at most {MAX_K})")
    p.add_argument("--budget", type=float, default=0.05,
                   help="mean ꟻLIP budget: per size and scope, the cheapest measured (mode, level) "
                        "within it is picked in the summary, and the plots draw it (default 0.05)")
    return p


# The mesh reference is drawn k times wider and taller: 8 makes a 640x480 image 5120x3840.
MAX_K = 8


def scene_command(argv: list[str]) -> int:
    from app.platforms.headless import create_context

    args = parser().parse_args(argv)
    check_budget(args.budget)  # before any work: a NaN would otherwise end as a traceback
    require_optional()
    scene = load_bench_scene(args.scene)
    paths = {n: args.out / f for n, f in (("csv", "scene.csv"), ("json", "scene.json"),
                                           ("markdown", "scene.md"))}
    scopes = [f"object[{i}]" for i in range(len(scene.objects))] + ["image"]
    plots = {scope: args.out / _plot_name(scope) for scope in scopes}
    # one output group, claimed before the work: a failure or a signal leaves none of it
    with claim_outputs([*paths.values(), *plots.values()], overwrite=args.force, folders=[args.out],
                       exists=f"already exists (use --force to replace the bench files in "
                              f"{args.out})") as group:
        print_notes(scene_notes(scene))  # once, not per size: the load's notes
        start = time.perf_counter()
        with create_context(args.backend) as headless:
            machine = machine_info(headless.ctx, headless.backend, [str(a) for a in argv])
            rows, notes = [], {}
            for size in args.sizes or (scene.render.size,):
                size_rows, size_notes = bench_size(headless.ctx, scene, size, args)
                rows += size_rows
                notes[f"{size[0]}x{size[1]}"] = size_notes
        meta = {"machine": machine, "seconds": time.perf_counter() - start, "scene": str(args.scene),
                "frames": args.frames, "k": args.k, "budget": args.budget, "references": notes,
                "samples": int(scene.render.samples)}
        write_outputs(rows, meta, paths, plots, group)
    for path in [*paths.values(), *plots.values()]:
        print(path)
    print("\n".join(pick_lines(rows, args.budget, meta["samples"])))
    return 0


def picks(rows: list[dict], budget: float) -> list[tuple[str, str, dict | None]]:
    """Per size and scope, the cheapest row (median ms) whose ꟻLIP is within `budget`, or
    None: the exhaustive optimum adaptive quality is measured against."""
    out = []
    for size in dict.fromkeys(f"{r['width']}x{r['height']}" for r in rows):
        here = [r for r in rows if f"{r['width']}x{r['height']}" == size]
        for scope in dict.fromkeys(r["scope"] for r in here):
            within = [r for r in here if r["scope"] == scope and r["object_flip"] <= budget]
            out.append((size, scope, min(within, key=lambda r: r["ms_median"]) if within else None))
    return out


def pick_lines(rows: list[dict], budget: float, samples: int | None = None) -> list[str]:
    """The summary: per size and scope, the cheapest (mode, level) within `budget`, with its
    frame time's spread (two timings of one draw differ by it); `samples`: the scene's
    multisampling, which the errors are measured with."""
    drawn = "" if samples is None else (f"; ꟻLIP of the picture as drawn, {samples}x multisampled"
                                        if samples else "; ꟻLIP of the single-sampled picture")
    lines = [f"Cheapest within mean ꟻLIP {budget:g} (measured here: object[i] drawn alone; image: "
             "every object at one rung, rung r = each object's level r of detail, 0 the coarsest; "
             f"ms: median frame [p25-p75], single-sampled{drawn}):"]
    objects = len({r["scope"] for r in rows if r["scope"] != "image"})
    for size, scope, r in picks(rows, budget):
        again = " (one object: the draws of object[0], timed again)" \
            if scope == "image" and objects == 1 else ""
        lines.append(f"- {size} {scope}: " + (
            "covers no pixel at this size (nothing to compare)" if r and r["object_mean_abs"] is None
            else f"{r['mode']}, {r['lod']}: {r['ms_median']:.2f} ms [{r['ms_p25']:.2f}-"
            f"{r['ms_p75']:.2f}], ꟻLIP {r['object_flip']:.4f}{again}" if r
            else "no mode or level meets it"))
    return lines


def bench_size(ctx, scene: Scene, size: tuple[int, int], args: argparse.Namespace
               ) -> tuple[list[dict], dict]:
    """Every row of one size: each object alone at every level, then the whole image."""
    session = Session(ctx, scene, size, k=args.k)
    rows, notes = [], {}
    try:
        image_ref = reference(ctx, session.full_detail(), size, args.k)
        if not image_ref.covered.any():  # every row's error would compare two empty sets
            raise ShadelabError(f"{_nothing_visible(ctx, session.full_detail(), size)}; "
                                "nothing to measure")
        for i, lad in enumerate(session.ladders):
            renderers = {lv.index: session.renderer(i, lv.index) for lv in lad}
            ref = session.reference(i)
            notes[f"object[{i}]"] = _reference_note(ctx, alone(session.scene, lad[-1].object()),
                                                    size, args.k, ref.kind)
            times = _time(ctx, size, renderers, args)
            for lv in lad:
                for mode in MODES:
                    rows.append(_row(f"object[{i}]", session.scene.objects[i], renderers[lv.index],
                                     mode, lv.index, lv.label, size, ref, times[lv.index][mode]))
        rows += _image_rows(ctx, session, size, args, notes, image_ref)
    finally:
        session.release()
    return rows, notes


def _nothing_visible(ctx, scene: Scene, size: tuple[int, int]) -> str:
    renderer = Renderer(ctx)
    try:
        renderer.load(scene)
        return why_nothing_is_visible(scene, renderer.meshes, renderer.scene_camera, size)
    finally:
        renderer.release()


def _reference_note(ctx, scene: Scene, size, k: int, kind: str) -> dict:
    if all(is_analytic(o) for o in scene.objects):
        return {"kind": kind}
    return {"kind": kind, "convergence": convergence(ctx, scene, size, k)}


def _image_rows(ctx, session: Session, size, args, notes: dict, ref) -> list[dict]:
    """The whole image at each rung (every object at that level, or its last), against `ref`,
    the full-detail image's reference."""
    rungs = max(len(lad) for lad in session.ladders)
    full = session.full_detail()
    notes["image"] = _reference_note(ctx, full, size, args.k, ref.kind)
    renderers = {}
    try:
        for r in range(rungs):
            objects = [lad[min(r, len(lad) - 1)].object() for lad in session.ladders]
            renderers[r] = Renderer(ctx)
            renderers[r].load(Scene(objects, session.scene.lights, session.scene.camera,
                                    session.scene.render, session.scene.source))
        times = _time(ctx, size, renderers, args)
        return [_row("image", session.scene.objects[0], renderers[r], mode, r, f"rung {r}", size, ref,
                     times[r][mode]) for r in range(rungs) for mode in MODES]
    finally:
        for renderer in renderers.values():
            renderer.release()


def _time(ctx, size, renderers: dict, args) -> dict:
    timer = TimingLoop(ctx, size)
    try:
        return timer.time_interleaved(renderers, MODES, args.frames, args.warmup, args.rounds)
    finally:
        timer.release()


def _row(scope: str, obj, renderer: Renderer, mode: str, level: int, lod: str, size, ref,
         times) -> dict:
    targets = renderer.render(DrawRequest(mode, size, outputs={TARGETS}, count_fragments=True))
    stats = targets.stats  # Phong's evaluations are its counted fragments
    # the colour as the image shows it, multisampled if the scene is (as --mode auto measures)
    color = (renderer.render(DrawRequest(mode, size)).color if renderer.scene.render.samples
             else targets.color)
    errors, _ = accuracy(ref.color, ref.covered, color, targets.covered)
    return {"scope": scope, "mesh": obj.mesh if scope != "image" else "(all)", "mode": mode,
            "level": level, "lod": lod, "faces": stats.faces, "vertices": stats.vertices,
            "width": size[0], "height": size[1], "shininess": obj.material.shininess,
            **times.summary(), "evaluations": stats.evaluations, "per": stats.per,
            **{k: errors[k] for k in ("object_flip", "object_mean_abs", "object_max_abs",
                                      "object_psnr", "total_flip", "total_psnr")},
            "reference": ref.kind}


def _plot_name(scope: str) -> str:
    return "pareto-" + scope.replace("[", "").replace("]", "") + ".png"


def write_outputs(rows: list[dict], meta: dict, paths: dict, plots: dict, group: OutputGroup) -> None:
    """CSV, JSON, Markdown and one Pareto plot per scope, into the claimed `group`."""
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=FIELDS)
    writer.writeheader()
    writer.writerows({k: "" if r.get(k) is None else r[k] for k in FIELDS} for r in rows)
    doc = json.dumps({"meta": meta, "rows": rows}, indent=1, allow_nan=False, default=float) + "\n"
    group.write_bytes(paths["csv"], text.getvalue().encode())
    group.write_bytes(paths["json"], doc.encode())
    group.write_bytes(paths["markdown"], markdown(rows, meta).encode())
    for scope, path in plots.items():
        pareto_plot([r for r in rows if r["scope"] == scope], path, meta["budget"], write=group.write)


def markdown(rows: list[dict], meta: dict) -> str:
    lines = [f"# shadelab bench {meta['scene']} ({meta['seconds']:.0f} s)", "",
             *machine_lines(meta["machine"]), "",
             f"Frame time: wall clock of clear + draw + finish, median of {meta['frames']} frames, "
             "every level of a scope interleaved, modes round-robin. Objects are drawn alone "
             "through the scene's camera and lights; *image* is every object at one rung. "
             "A rung is one level of detail of every object at once (rung r: each object's level r, "
             "0 the coarsest). Frames are timed single-sampled. "
             "Error: mean ꟻLIP (and 8-bit mean/max abs, PSNR) over the pixels either image covers, "
             f"of the picture as drawn ({meta.get('samples', 0)}x multisampling; 0: single sample).",
             ""]
    for size, notes in meta["references"].items():
        lines.append(f"References at {size}: " + "; ".join(
            f"{scope} {n['kind']}" + (f" (against {n['convergence']['against']}x"
                                      f"{n['convergence']['against']}: ꟻLIP "
                                      f"{n['convergence']['flip']:.4f})" if "convergence" in n else "")
            for scope, n in notes.items()))
    lines += ["", "## Cheapest within the budget", "",
              *pick_lines(rows, meta["budget"], meta.get("samples"))[1:], "",
              "## Every mode and level"]
    lines += ["", "| size | scope | mode | level | faces | ms median [p25–p75] | evaluations "
              "| ꟻLIP | mean abs | max abs | PSNR |", "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:  # an error is None where neither image covers a pixel of the object
        flip, mean, worst, psnr = (_cell(r[k], f) for k, f in (
            ("object_flip", ".4f"), ("object_mean_abs", ".2f"), ("object_max_abs", ""),
            ("object_psnr", ".1f")))
        lines.append(f"| {r['width']}x{r['height']} | {r['scope']} | {r['mode']} | {r['lod']} "
                     f"| {faces_label(r['faces'])} | {r['ms_median']:.2f} [{r['ms_p25']:.2f}–"
                     f"{r['ms_p75']:.2f}] | {r['evaluations']:,} | {flip} | {mean} | {worst} | {psnr} |")
    return "\n".join(lines) + "\n"


def _cell(value: float | None, spec: str) -> str:
    return "–" if value is None else format(value, spec)
