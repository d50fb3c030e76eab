"""`shadelab bench auto`: the adaptive choice against always-Phong-at-full-detail and against
the exhaustive optimum, on built-ins at several distances and shininesses and on real
meshes, at equal error budgets.

First the cost model is fitted to this machine (app/bench/auto_calibrate.py) and kept.
Per scene and size, `shadelab render --mode auto --no-cache` decides in a child process,
as a user runs it (its decision's CPU seconds from the sidecar), then again from the
cache, and `shadelab render --mode phong` is the plain render it is compared with (CPU
seconds of the whole child). In this process the exhaustive table measures every (level,
mode): both errors, and its frame time (interleaved); the optimum at a budget is its
cheapest entry within both bounds, auto's choice is priced in the same table and, where
they differ, the two are timed head to head. The rules: auto within both budgets in at
least 95 % of the cases, its frame within 1.1x the optimum's. Then the lecture's failure
cases against the local bound (app/bench/auto_failures.py) and the viewer's deciding
spread over frames (app/bench/auto_spread.py). app/bench/auto_report.py writes it up.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.adaptive.choose import DEFAULT_LOCAL_BUDGET, Candidate
from app.adaptive.cost import CostModel, load_model, store_model
from app.adaptive.decimate import cache_dir
from app.adaptive.session import Session
from app.adaptive.timing import TimingLoop
from app.argparsing import ArgumentParser, size_arg
from app.bench import auto_report
from app.bench.auto_calibrate import calibrate
from app.bench.auto_failures import failure_rows
from app.bench.auto_flip import flip_cpu
from app.bench.auto_runs import render, toml_text
from app.bench.auto_scenes import DEFAULT, QUICK, auto_scene, auto_scenes, scene_data
from app.bench.auto_spread import viewer_spreads
from app.bench.command import common_options, csv_of, prepare_out, require_optional
from app.bench.machine import machine_info
from app.outputs import write_atomic
from app.resources import bundled_meshes, default_scene_path
from app.scene.contract import MODES, Scene

BUDGETS = (0.02, 0.05, 0.1)
TABLE_FRAMES = 15
# Where auto's choice is not the table's optimum, the two are timed again against each other
# (interleaved, in HEAD_ROUNDS rounds): the table's medians are of separate cells, and two
# candidates within 10 % of each other swap places between runs on a shared llvmpipe host.
HEAD_FRAMES = 45
HEAD_ROUNDS = 5
ORBIT = 10.0  # degrees


def _budget(text: str) -> float:
    """argparse item type: a mean ꟻLIP in (0, 1], as --budget takes."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= 1.0):
        raise argparse.ArgumentTypeError(f"a budget is a mean ꟻLIP in (0, 1], got {text!r}")
    return value


def parser() -> ArgumentParser:
    p = ArgumentParser(prog="shadelab bench auto", description="--mode auto against "
                       "always-Phong-full-detail and the exhaustive optimum.")
    p.add_argument("--quick", action="store_true", help="a smoke run: few scenes, small images")
    common_options(p, "out/bench-auto")
    p.add_argument("--sizes", type=csv_of(size_arg), help="e.g. 320x240")
    p.add_argument("--budgets", type=csv_of(_budget), help=f"ꟻLIP budgets (default {BUDGETS})")
    p.add_argument("--spread-size", type=size_arg, help="the viewer's window for the spreading of "
                   "a decision over frames (default 640x480; --quick 320x240)")
    p.add_argument("--no-calibrate", action="store_true",
                   help="decide with the cost model kept for this machine (or the default) "
                        "instead of fitting it first")
    return p


def auto_command(argv: list[str]) -> int:
    """Calibrate, run every test scene at every budget, the failure cases and the viewer's
    spread; write JSON, Markdown and the plot into --out."""
    from app.platforms.headless import create_context

    started = time.perf_counter()
    args = parser().parse_args(argv)
    require_optional()
    preset = QUICK if args.quick else DEFAULT
    budgets = args.budgets or BUDGETS
    names = ("auto.json", "auto.md", "auto.png", "calibration.json", "failures.png")
    paths = {n: args.out / n for n in names}
    prepare_out(args.out, list(paths.values()), args.force)
    with create_context(args.backend) as headless, tempfile.TemporaryDirectory() as tmp:
        ctx, work = headless.ctx, Path(tmp)
        machine = machine_info(ctx, headless.backend, ["auto", *argv])
        model, calibration = _cost_model(ctx, args, paths["calibration.json"])
        cache = _bench_cache(work)
        rows = []
        for size in args.sizes or preset["sizes"]:
            for i, (spec, scene) in enumerate(auto_scenes(preset, specs=True)):
                scene_file = work / f"scene{i}.toml"
                scene_file.write_text(toml_text(scene_data(*spec, base=bundled_meshes())))
                rows += compare(ctx, scene, scene_file, size, budgets, model, work, cache)
                print(f"{scene.source} {size[0]}x{size[1]}: done", flush=True)
        bundled = bundled_run(work, cache, args.quick)
        flip = flip_cpu(ctx)
        failures = failure_rows(ctx, model, paths["failures.png"])
        spreads = viewer_spreads(ctx, args.spread_size or preset["spread_size"], model)
    summary = auto_report.rules(rows, failures, bundled)
    meta = {"machine": machine, "seconds": time.perf_counter() - started, "budgets": list(budgets),
            "bundled": bundled, "flip_cpu_ms": flip,
            "local_budget": DEFAULT_LOCAL_BUDGET, "cost_model": calibration, "summary": summary,
            "failures": failures, "spread": spreads}
    doc = json.dumps({"meta": meta, "rows": rows}, indent=1, allow_nan=False) + "\n"
    write_atomic(paths["auto.json"], lambda f: f.write(doc.encode()), args.force)
    md = auto_report.markdown(rows, meta)
    write_atomic(paths["auto.md"], lambda f: f.write(md.encode()), args.force)
    auto_report.plot(rows, paths["auto.png"])
    print("\n".join(summary["lines"]))
    for path in paths.values():
        print(path)
    return 0


def _cost_model(ctx, args, out: Path) -> tuple[CostModel, dict]:
    """The model the run decides with: fitted now and kept for this machine, or (with
    --no-calibrate) the one kept; its record is also written to `out`."""
    renderer = ctx.info["GL_RENDERER"]
    if args.no_calibrate:
        model = load_model(renderer)
        about = {"source": model.source, "coefficients": model.coefficients}
    else:
        model, fit = calibrate(ctx, auto_scene, bundled_meshes(), quick=args.quick)
        about = {"source": "calibrated by this run", "gl_renderer": renderer,
                 "coefficients": model.coefficients, "fit": fit,
                 "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        store_model(model, renderer, {"date": about["date"], "fit": fit})
        print(f"cost model fitted to {fit['frames']} frames in {fit['seconds']:.0f} s (predicted over "
              f"measured CPU ms: median {fit['predicted_over_measured']['median']:.2f}); kept in "
              f"{cache_dir()}", flush=True)
    text = json.dumps(about, indent=1, allow_nan=False) + "\n"
    write_atomic(out, lambda f: f.write(text.encode()), args.force)
    return model, about


def _bench_cache(work: Path) -> Path:
    """A cache folder of the run's own for the child processes (their decisions must not
    come from a cache the user has), holding this machine's cost model."""
    cache = work / "cache"
    cache.mkdir()
    model = cache_dir() / "cost-model.json"
    if model.is_file():
        shutil.copy(model, cache / "cost-model.json")
    return cache


def bundled_run(work: Path, cache: Path, quick: bool) -> dict:
    """The bundled scene decided at 640x480 (320x240 with --quick) in a child, uncached, and
    its plain render."""
    size = (320, 240) if quick else (640, 480)
    scene = default_scene_path()
    fresh = render(scene, size, work / "bundled-auto.png", ["--mode", "auto", "--no-cache"], cache)
    plain = render(scene, size, work / "bundled-plain.png", ["--mode", "phong"], cache)
    return {"size": list(size), "decision_cpu_s": fresh.sidecar["decision_cpu_s"],
            "decision_wall_s": fresh.sidecar["decision_ms"]["total"] / 1e3,
            "auto_run": {"cpu_s": fresh.cpu_s, "wall_s": fresh.wall_s},
            "plain_run": {"cpu_s": plain.cpu_s, "wall_s": plain.wall_s},
            "choices": [f"{o['mode']}, {o['lod']}" for o in fresh.sidecar["objects"]],
            "saving": fresh.sidecar["measured_saving"]}


def orbited(scene: Scene, degrees: float) -> Scene:
    """`scene` with its eye turned `degrees` about the target's vertical axis."""
    cam = scene.camera
    a = np.radians(degrees)
    turn = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    return replace(scene, camera=replace(cam, eye=cam.target + turn @ (cam.eye - cam.target)))


def compare(ctx, scene: Scene, scene_file: Path, size: tuple[int, int], budgets, model: CostModel,
            work: Path, cache: Path) -> list[dict]:
    """One scene: the exhaustive table, the plain render, then per budget auto decided in a
    child (no cache) and read back from the cache in another; each choice priced in the
    table, and its errors once the camera has orbited ORBIT degrees (what a viewer holding a
    decision while the camera moves would show)."""
    rows = []
    session = Session(ctx, scene, size, model)
    moved = Session(ctx, orbited(session.scene, ORBIT), size, model)
    try:
        table = exhaustive(ctx, session, size)
        full = table[(len(session.ladders[0]) - 1, "phong")]
        plain = render(scene_file, size, work / "plain.png", ["--mode", "phong"], cache)
        for b in budgets:
            fresh = render(scene_file, size, work / "auto.png",
                           ["--mode", "auto", "--budget", f"{b!r}", "--no-cache"], cache)
            again = render(scene_file, size, work / "auto.png", ["--mode", "auto", "--budget", f"{b!r}"],
                           cache)
            side = fresh.sidecar
            c = side["objects"][0]
            auto = table[(c["level"], c["mode"])]
            within = [t for t in table.values() if _inside(t, b)]
            best = min(within, key=lambda t: t["ms"]) if within else None
            orbit = moved.errors(0, Candidate(c["mode"], c["level"], c["faces"]))
            rows.append({"scene": scene.source, "width": size[0], "height": size[1], "budget": b,
                         "local_budget": side["budget"]["local"], "auto": auto, "optimum": best,
                         "phong_full": full, "predicted_error": c["predicted_error"],
                         "predicted_local": c["predicted_local"], "predicted_ms": c["predicted_ms"],
                         "predicted_saving": c["predicted_saving"],
                         "measured_saving": side["measured_saving"], "probes": c["probes"],
                         "decision_cpu_s": side["decision_cpu_s"], "decision_ms": side["decision_ms"],
                         "auto_run": {"cpu_s": fresh.cpu_s, "wall_s": fresh.wall_s},
                         "plain_run": {"cpu_s": plain.cpu_s, "wall_s": plain.wall_s},
                         "cache_run": {"cpu_s": again.cpu_s, "wall_s": again.wall_s,
                                       "hit": again.sidecar["cache"]["hit"],
                                       "same": again.sidecar["objects"][0]["mode"] == c["mode"]
                                       and again.sidecar["objects"][0]["level"] == c["level"]},
                         "within_budget": _inside(auto, b),
                         "orbit_error": orbit["flip"], "orbit_local": orbit["local"],
                         "cost_ratio": head_to_head(ctx, session, size, auto, best)})
    finally:
        session.release()
        moved.release()
    return rows


def _inside(entry: dict, budget: float) -> bool:
    return entry["error"] <= budget and entry["local"] <= DEFAULT_LOCAL_BUDGET


def head_to_head(ctx, session: Session, size, auto: dict, best: dict | None) -> float | None:
    """Auto's frame over the optimum's, timed against each other (1 where they are the same
    candidate; None where no candidate meets the budget)."""
    if best is None:
        return None
    if (auto["level"], auto["mode"]) == (best["level"], best["mode"]):
        return 1.0
    pair = {"auto": (session.renderer(0, auto["level"]), auto["mode"]),
            "optimum": (session.renderer(0, best["level"]), best["mode"])}
    loop = TimingLoop(ctx, size)
    try:  # both renderers interleaved, each in both modes (round-robin)
        got = loop.time_interleaved({k: r for k, (r, _) in pair.items()},
                                    tuple(dict.fromkeys(m for _, m in pair.values())),
                                    HEAD_FRAMES, 2, HEAD_ROUNDS, camera=session.scene.camera)
        return got["auto"][auto["mode"]].median / got["optimum"][best["mode"]].median
    finally:
        loop.release()


def exhaustive(ctx, session: Session, size) -> dict:
    """Every (level, mode) of the object: median wall and CPU ms (interleaved), both errors."""
    lad = session.ladders[0]
    renderers = {lv.index: session.renderer(0, lv.index) for lv in lad}
    loop = TimingLoop(ctx, size)
    try:
        times = loop.time_interleaved(renderers, MODES, TABLE_FRAMES, 2, 3, camera=session.scene.camera)
    finally:
        loop.release()
    table = {}
    for c in session.candidates(0):
        t, e = times[c.level][c.mode], session.errors(0, c)
        table[(c.level, c.mode)] = {"mode": c.mode, "level": c.level, "lod": lad[c.level].label,
                                    "faces": c.faces, "ms": t.median,
                                    "cpu_ms": float(np.median(t.cpu_ms)), "error": e["flip"],
                                    "local": e["local"], "predicted_ms": session.predicted_ms(0, c)}
    return table
