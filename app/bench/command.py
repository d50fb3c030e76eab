"""`shadelab bench [matrix]`: options, output folder, and the run's report."""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

from app.argparsing import ArgumentParser, int_in, memory_option, size_arg
from app.bench.machine import cell_columns, machine_info
from app.bench.matrix import PRESETS, Plan, bench_scene, cells, rings_for_faces, sphere_faces, with_overrides
from app.bench.progress import Progress, clock
from app.bench.recommend import recommend
from app.bench.report import CsvLog, faces_label, summary_markdown, write_json
from app.bench.run import Run, cell_costs, output_paths, plan_dict, run_matrix
from app.errors import ShadelabError
from app.files import describe_os_error
from app.geometry.shapes import shape_params
from app.output_steps import check_replaceable
from app.outputs import write_text_atomic
from app.platforms.headless import BACKENDS
from app.scene.budget import Estimate, check_budget, default_limit, estimate, image_bytes
from app.scene.contract import MODES

MIN_FRAMES = 30
# Upper bounds on every count option, far above any real run (a cell of 10,000 frames
# at 20 ms takes 3 minutes): an absurd value is refused, never run for days.
MAX_FRAMES = 10_000
MAX_WARMUP = 1_000
MAX_ROUNDS = 100
METRICS = ("object_flip", "total_flip", "shading_flip")
EXIT_INTERRUPTED = 130
MAX_RINGS = 2048  # segments = 2 x rings, and the built-in sphere allows 4096 segments
# The float64 ray-cast reference, ꟻLIP and the strip's heat maps, per pixel (measured ~300).
REFERENCE_BYTES_PER_PIXEL = 512


def exit_status(name: str, rows: list, machine: dict) -> int:
    """0, or EXIT_INTERRUPTED with a line on stderr when Ctrl-C stopped the benchmark `name`."""
    if not machine.get("interrupted"):
        return 0
    print(f"shadelab bench {name}: interrupted; the {len(rows)} rows done so far are written",
          file=sys.stderr)
    return EXIT_INTERRUPTED


def csv_of(kind):
    """An argparse type: a comma-separated list of `kind`, at least one."""
    def parse(text: str) -> tuple:
        try:
            values = tuple(kind(v) for v in text.split(",") if v.strip())
        except argparse.ArgumentTypeError:
            raise  # names the bad item: `width and height must be in 1..16384, got '-1x5'`
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a comma-separated list, got {text!r}") from None
        if not values:  # `--modes ,` would time nothing and exit 0
            raise argparse.ArgumentTypeError(f"names no value, got {text!r}")
        return values
    return parse


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def one_of(choices: tuple[str, ...]):
    """An item type for csv_of: one of `choices`, named in the error."""
    def parse(text: str) -> str:
        if text not in choices:
            raise argparse.ArgumentTypeError(f"{text!r} is not one of {', '.join(choices)}")
        return text
    return parse


_mode = one_of(MODES)


def common_options(parser: argparse.ArgumentParser, out: str) -> None:
    """--out, --force and --backend, shared by every benchmark."""
    parser.add_argument("--out", type=Path, default=Path(out), help=f"output folder (default: {out})")
    parser.add_argument("--force", action="store_true", help="replace this benchmark's files in --out")
    parser.add_argument("--backend", choices=BACKENDS, default="auto",
                        help="headless OpenGL backend; auto (the default) tries EGL, then OSMesa")


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="shadelab bench [matrix]", description="Frame time against error "
                                "for every mode, tessellation, shininess and image size.")
    preset = p.add_mutually_exclusive_group()
    preset.add_argument("--quick", action="store_true", help="CI's smoke run (under a minute)")
    preset.add_argument("--full", action="store_true", help="a larger matrix (tens of minutes)")
    common_options(p, "out/bench")
    p.add_argument("--modes", type=csv_of(_mode), help="e.g. gouraud,phong")
    p.add_argument("--faces", type=csv_of(int), help="approximate sphere face counts, e.g. 80,6000,500000")
    p.add_argument("--shininess", type=csv_of(_finite), help="e.g. 8,64,512")
    p.add_argument("--sizes", type=csv_of(size_arg), help="e.g. 512x512,1920x1080")
    p.add_argument("--frames", type=int, help=f"timed frames per cell (at least {MIN_FRAMES})")
    p.add_argument("--warmup", type=int, help="untimed frames before them")
    p.add_argument("--rounds", type=int, help="visits to each mesh its timed frames are spread over "
                   "(default 3)")
    p.add_argument("--budget", type=_finite, default=0.05,
                   help="error budget of the recommendation, in --metric's units (default 0.05)")
    memory_option(p, "one image size")
    p.add_argument("--metric", choices=METRICS, default=METRICS[0],
                   help="the error the budget and the Pareto plot use: mean ꟻLIP over the pixels "
                        "either image covers (default), the whole image, or the silhouette-free interior")
    return p


def build_plan(args: argparse.Namespace) -> Plan:
    """The preset with the command line's overrides."""
    plan = PRESETS["quick" if args.quick else "full" if args.full else "default"]
    if args.frames is not None and not MIN_FRAMES <= args.frames <= MAX_FRAMES:
        raise ShadelabError(f"bench: --frames must be at least {MIN_FRAMES} (a median and spread "
                            f"need them) and at most {MAX_FRAMES:,}, got {args.frames}")
    _check_values(args)
    rings = tuple(sorted({rings_for_faces(f) for f in args.faces})) if args.faces else None
    for name, lo, hi in (("warmup", 0, MAX_WARMUP), ("rounds", 1, MAX_ROUNDS)):
        value = getattr(args, name)
        if value is not None and not lo <= value <= hi:
            raise ShadelabError(f"bench: --{name} must be in {lo}..{hi:,}, got {value}")
    changes = dict(modes=args.modes, rings=rings, shininess=args.shininess, sizes=args.sizes,
                   frames=args.frames, warmup=args.warmup, rounds=args.rounds)
    custom = any(v is not None for v in changes.values())  # then the preset's name would mislead
    return with_overrides(plan, **changes, name=f"custom ({plan.name} preset changed)" if custom else None)


def _check_values(args: argparse.Namespace) -> None:
    """Every option in range before anything runs, each error naming what was typed."""
    if not 0 < args.budget <= 1:
        raise ShadelabError(f"bench: --budget must be a ꟻLIP value in (0, 1], got {args.budget:g}")
    for faces in args.faces or ():
        check_faces(faces)
    negative = [v for v in args.shininess or () if v < 0]
    if negative:
        raise ShadelabError(f"bench: --shininess must be >= 0, got {negative[0]:g}")


def check_faces(faces: int, option: str = "--faces") -> int:
    """A face count as typed within the benchmark sphere's range (not after rounding to a
    ring count: `--faces 1` or `-5` would otherwise run the smallest sphere)."""
    rings = rings_for_faces(faces)
    try:
        shape_params("sphere", {"segments": 2 * rings, "rings": rings})
        in_range = sphere_faces(2) <= faces <= sphere_faces(MAX_RINGS)
    except ValueError:
        in_range = False
    if not in_range:
        raise ShadelabError(f"bench: {option} {faces}: the benchmark's sphere has "
                            f"{sphere_faces(2)} to {sphere_faces(MAX_RINGS):,} faces")
    return faces


def faces_arg(text: str) -> int:
    """argparse type: a face count in the benchmark sphere's range."""
    try:
        return check_faces(int(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    except ShadelabError:
        raise argparse.ArgumentTypeError(f"{text!r}: the benchmark's sphere has {sphere_faces(2)} "
                                         f"to {sphere_faces(MAX_RINGS):,} faces") from None


FRAMES_ARG = int_in(1, MAX_FRAMES)
WARMUP_ARG = int_in(0, MAX_WARMUP)


def check_memory(plan: Plan, limit: int | None) -> None:
    """Each image size's meshes (all uploaded together), targets and reference must fit."""
    meshes = sum(estimate(bench_scene(r, plan.shininess[0])).meshes for r in plan.rings)
    for w, h in plan.sizes:
        images = image_bytes((w, h), 0) * 4 + w * h * REFERENCE_BYTES_PER_PIXEL
        check_budget(Estimate(meshes, images), limit,
                     f"bench: {w}x{h} with {faces_label(sphere_faces(max(plan.rings)))} faces")


def require_optional() -> None:
    """Fail early, in one line, when the benchmark's extras are missing."""
    missing = []
    for module, package in (("matplotlib", "matplotlib"),):
        try:
            __import__(module)
        except ImportError:
            missing.append(package)
    if missing:
        raise ShadelabError(f"bench: needs {' and '.join(missing)}: pip install -e '.[bench]'")


def prepare_out(out: Path, paths: list[Path], force: bool) -> None:
    """Create the folder and check it takes files; refuse to replace a previous run's files
    unless --force (output_steps.check_replaceable: and then only regular files), which go now:
    no stale half of the old run may sit beside the new one."""
    check_replaceable(paths, force, exists=f"already exists (use --force to replace the bench "
                                           f"files in {out})")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):  # a read-only folder fails here, not after the run
            pass
        for path in paths:
            path.unlink(missing_ok=True)
    except OSError as exc:
        raise ShadelabError(f"{out}: cannot write the output folder: {describe_os_error(exc)}") from None


def matrix_command(argv: list[str]) -> int:
    """Run the matrix and write CSV, JSON, summary, plot and strip into --out."""
    from app.platforms.headless import create_context

    args = parser().parse_args(argv)
    plan = build_plan(args)
    check_memory(plan, default_limit() if args.max_memory is None else args.max_memory)
    require_optional()
    paths = output_paths(args.out)
    prepare_out(args.out, list(paths.values()), args.force)
    todo = cells(plan)
    costs = cell_costs(plan, todo)
    print(f"shadelab bench ({plan.name}): {len(todo)} cells = {len(plan.modes)} modes x "
          f"{len(plan.rings)} tessellations x {len(plan.shininess)} shininess x {len(plan.sizes)} "
          f"sizes, {plan.frames} frames each; estimated {clock(sum(costs))} before calibration",
          flush=True)
    start = time.perf_counter()
    with create_context(args.backend) as headless:
        machine = machine_info(headless.ctx, headless.backend, argv)
        log = CsvLog(paths["csv"])
        try:
            run = run_matrix(headless.ctx, plan, log.write, Progress(costs), cell_columns(machine))
        finally:
            log.close()
    return finish(run, machine, time.perf_counter() - start, args, paths)


def finish(run: Run, machine: dict, seconds: float, args: argparse.Namespace, paths: dict) -> int:
    """Write JSON, summary, plot and strip; print where they are and the recommendation."""
    from app.bench.machine import load_average
    from app.bench.plot import pareto_plot
    from app.bench.strip import write_strip

    machine["load_average_end"] = load_average()
    shared = not run.plan.time_each_shininess and len(run.plan.shininess) > 1
    meta = {"plan": plan_dict(run.plan), "machine": machine, "seconds": seconds,
            "complete": run.complete, "cells_planned": len(cells(run.plan)),
            "gpu_timer": run.gpu_timer or {"meaningful": False, "reason": "not probed"},
            "timing_note": ("Each (mode, faces, size) is timed once, at the first shininess, and "
                            "that timing is given to every shininess (the exponent adds no work)."
                            if shared else "Every cell is timed on its own.")}
    written = [paths["csv"]] if run.rows else []
    if run.rows:
        rec = recommend(run.rows, args.budget, args.metric)
        try:  # the images first: a Ctrl-C here must not leave a JSON saying complete
            written.append(pareto_plot(run.rows, paths["plot"], args.budget, args.metric))
            strip = write_strip(run.strips, paths["strip"], overwrite=True)
            written += [strip] if strip else []
        except KeyboardInterrupt:
            run.complete = meta["complete"] = False
        write_json(paths["json"], meta, run.rows, rec)
        write_text_atomic(paths["markdown"], summary_markdown(meta, run.rows, rec) + "\n",
                          overwrite=True)
        written[1:1] = [paths["json"], paths["markdown"]]
        print("\n".join(rec["lines"]))
    state = "done" if run.complete else f"interrupted after {len(run.rows)} cells"
    print(f"{state} in {clock(seconds)}; wrote " + ", ".join(str(p) for p in written))
    if not run.complete:
        print("shadelab bench: interrupted; the cells done so far are written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0
