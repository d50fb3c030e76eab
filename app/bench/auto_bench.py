"""`shadelab bench auto`: the adaptive choice against always-Phong-at-full-detail and
against the exhaustive optimum, on built-ins at several distances and shininesses
and on real meshes, at equal error budgets.

Per scene and size the exhaustive table times every (level, mode) of the object,
interleaved (FrameTimer), and measures every error; the optimum at a budget is
its cheapest entry within it. Auto decides on its own (its two timed levels and
its probes, a fresh session per scene, so its cost is counted cold), and its
choice is priced in the same table. The rules: auto's error within the budget in
at least 95 % of the cases, its frame within 1.1x the optimum's. Then the viewer's
spreading of a decision over frames (app/bench/auto_spread.py): per-frame deciding
ms against the frame budget, on the bundled scene and bunny, still and moving.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.adaptive.choose import Candidate
from app.adaptive.session import Session
from app.argparsing import ArgumentParser, size_arg
from app.bench.auto import frame_timer
from app.bench.auto_spread import spread, spread_lines
from app.bench.command import common_options, csv_of, prepare_out, require_optional
from app.bench.machine import machine_info, machine_lines
from app.bench.timing import FrameTimer
from app.files import write_atomic
from app.resources import bundled_meshes
from app.scene.contract import MODES, Scene
from app.scene.parse import parse_scene

BUDGETS = (0.02, 0.05, 0.1)
MESHES = ("bunny.ply", "fandisk.obj", "suzanne.ply", "teapot.stl")
QUICK = {"distances": (3.0, 8.0), "shininess": (8.0, 256.0), "meshes": ("bunny.ply", "suzanne.ply"),
         "sizes": ((128, 96),), "spread_size": (320, 240)}
DEFAULT = {"distances": (2.5, 5.0, 10.0), "shininess": (8.0, 64.0, 512.0), "meshes": MESHES,
           "sizes": ((320, 240),), "spread_size": (640, 480)}
TABLE_FRAMES = 15
# Where auto's choice is not the table's optimum, the two are timed again against each other
# (interleaved, in HEAD_ROUNDS rounds): the table's medians are of separate cells, and two
# candidates within 10 % of each other swap places between runs on a shared llvmpipe host.
HEAD_FRAMES = 45
HEAD_ROUNDS = 5
ORBIT = 10.0  # degrees


def auto_scene(mesh: str, distance: float, shininess: float, base: Path) -> Scene:
    """One object lit by a point light with the given shininess: a built-in seen from
    `distance`, a mesh file framed by the renderer's framing camera (files differ in size)."""
    data = {
        "light": [{"type": "point", "position": [3.0, 4.0, 5.0]}],
        "object": [{"mesh": mesh, "rotate": [20.0, 30.0, 0.0],
                    "material": {"specular": [0.8, 0.8, 0.8], "shininess": shininess}}],
    }
    if "." not in mesh:
        data["camera"] = {"eye": [0.0, 0.3 * distance, distance], "target": [0.0, 0.0, 0.0],
                          "fov_y": 40.0, "near": 0.1, "far": 4.0 * distance}
    where = f"d={distance:g} " if "." not in mesh else ""
    return parse_scene(data, source=f"<{mesh} {where}n={shininess:g}>", base_dir=base)


def auto_scenes(preset: dict) -> list[Scene]:
    """Built-ins at every distance and shininess, then the preset's real meshes found."""
    base = bundled_meshes()
    scenes = [auto_scene(shape, d, n, base) for shape in ("sphere", "torus")
              for d in preset["distances"] for n in preset["shininess"]]
    return scenes + [auto_scene(m, 0.0, n, base) for m in preset["meshes"]
                     for n in preset["shininess"]]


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
    p.add_argument("--quick", action="store_true", help="CI-sized: few scenes, small images")
    common_options(p, "out/bench-auto")
    p.add_argument("--sizes", type=csv_of(size_arg), help="e.g. 320x240")
    p.add_argument("--budgets", type=csv_of(_budget), help=f"ꟻLIP budgets (default {BUDGETS})")
    p.add_argument("--spread-size", type=size_arg, help="the viewer's window for the spreading of "
                   "a decision over frames (default 640x480; --quick 320x240)")
    return p


def auto_command(argv: list[str]) -> int:
    """Run every test scene at every budget; write JSON, Markdown and the plot into --out."""
    from app.platforms.headless import create_context

    started = time.perf_counter()
    args = parser().parse_args(argv)
    require_optional()
    preset = QUICK if args.quick else DEFAULT
    budgets = args.budgets or BUDGETS
    paths = {n: args.out / f"auto.{n}" for n in ("json", "md")} | {"png": args.out / "auto.png"}
    prepare_out(args.out, list(paths.values()), args.force)
    rows = []
    with create_context(args.backend) as headless:
        machine = machine_info(headless.ctx, headless.backend, ["auto", *argv])
        for size in args.sizes or preset["sizes"]:
            for scene in auto_scenes(preset):
                rows += compare(headless.ctx, scene, size, budgets)
                print(f"{scene.source} {size[0]}x{size[1]}: done", flush=True)
        spreads = viewer_spreads(headless.ctx, args.spread_size or preset["spread_size"])
    summary = rules(rows)
    meta = {"machine": machine, "seconds": time.perf_counter() - started, "budgets": list(budgets),
            "summary": summary, "spread": spreads}
    doc = json.dumps({"meta": meta, "rows": rows}, indent=1, allow_nan=False) + "\n"
    write_atomic(paths["json"], lambda f: f.write(doc.encode()), args.force)
    write_atomic(paths["md"], lambda f: f.write(markdown(rows, meta).encode()), args.force)
    plot(rows, paths["png"])
    print("\n".join(summary["lines"]))
    for path in paths.values():
        print(path)
    return 0


def viewer_spreads(ctx, size: tuple[int, int]) -> list[dict]:
    """The viewer's decision spread over frames: the bundled scene and the bunny,
    still and moving, at `size`; a line printed for each."""
    from app.resources import default_scene_path
    from app.scene.parse import load_scene

    scenes = [load_scene(default_scene_path())]
    scenes.append(auto_scene("bunny.ply", 0.0, 64.0, bundled_meshes()))
    rows = []
    for scene in scenes:
        for moving in (False, True):
            r = spread(ctx, scene, size, moving)
            rows.append(r)
            print(f"viewer {r['scene']} {size[0]}x{size[1]} {r['camera']}: {r['units']} units over "
                  f"{r['frames']} frames, deciding median {r['deciding_ms_median']:.1f} ms, max "
                  f"{r['deciding_ms_max']:.1f} ms a frame (frame budget {r['frame_budget_ms']:g} "
                  f"ms, {r['frames_over_budget']} frames over it); whole frames median "
                  f"{r['frame_ms_median']:.1f} ms, max {r['frame_ms_max']:.1f}, "
                  f"{r['whole_frames_over_budget']} over", flush=True)
    return rows


def orbited(scene: Scene, degrees: float) -> Scene:
    """`scene` with its eye turned `degrees` about the target's vertical axis."""
    cam = scene.camera
    a = np.radians(degrees)
    turn = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    return replace(scene, camera=replace(cam, eye=cam.target + turn @ (cam.eye - cam.target)))


def compare(ctx, scene: Scene, size: tuple[int, int], budgets) -> list[dict]:
    """One scene: auto at each budget (a fresh session, cold), then the exhaustive table, and
    each choice's error once the camera has orbited ORBIT degrees (what a viewer holding a
    decision while the camera moves would show)."""
    rows = []
    session = Session(ctx, scene, size, frame_timer(ctx, size))
    moved = Session(ctx, orbited(session.scene, ORBIT), size, timer=None)
    try:
        decisions = [session.decide(b) for b in budgets]
        table = exhaustive(ctx, session, size)
        full = table[(len(session.ladders[0]) - 1, "phong")]
        for b, d in zip(budgets, decisions, strict=True):
            c = d.choices[0]
            auto = table[(c.level, c.mode)]
            within = [t for t in table.values() if t["error"] <= b]
            best = min(within, key=lambda t: t["ms"]) if within else None
            rows.append({"scene": scene.source, "width": size[0], "height": size[1], "budget": b,
                         "auto": auto, "optimum": best, "phong_full": full,
                         "predicted_error": c.predicted_error, "predicted_ms": c.predicted_ms,
                         "decision_ms": d.cost_ms, "probes": c.probes,
                         "within_budget": auto["error"] <= b,
                         "orbit_error": moved.error(0, Candidate(c.mode, c.level, c.faces)),
                         "cost_ratio": head_to_head(ctx, session, size, auto, best)})
    finally:
        session.release()
        moved.release()
    return rows


def head_to_head(ctx, session: Session, size, auto: dict, best: dict | None) -> float | None:
    """Auto's frame over the optimum's, timed against each other (1 where they are the same
    candidate; None where no candidate meets the budget)."""
    if best is None:
        return None
    if (auto["level"], auto["mode"]) == (best["level"], best["mode"]):
        return 1.0
    pair = {"auto": (session.renderer(0, auto["level"]), auto["mode"]),
            "optimum": (session.renderer(0, best["level"]), best["mode"])}
    timer = FrameTimer(ctx, size)
    try:  # both renderers interleaved, each in both modes (round-robin)
        got = timer.time_interleaved({k: r for k, (r, _) in pair.items()},
                                     tuple(dict.fromkeys(m for _, m in pair.values())),
                                     HEAD_FRAMES, 2, HEAD_ROUNDS)
        return (got["auto"][auto["mode"]].summary()["ms_median"]
                / got["optimum"][best["mode"]].summary()["ms_median"])
    finally:
        timer.release()


def exhaustive(ctx, session: Session, size) -> dict:
    """Every (level, mode) of the object: median ms (interleaved) and ꟻLIP."""
    lad = session.ladders[0]
    renderers = {lv.index: session.renderer(0, lv.index) for lv in lad}
    timer = FrameTimer(ctx, size)
    try:
        times = timer.time_interleaved(renderers, MODES, TABLE_FRAMES, 2, 3)
    finally:
        timer.release()
    table = {}
    for c in session.candidates(0):
        table[(c.level, c.mode)] = {"mode": c.mode, "level": c.level, "lod": lad[c.level].label,
                                    "faces": c.faces, "ms": times[c.level][c.mode].summary()["ms_median"],
                                    "error": session.error(0, c)}
    return table


def rules(rows: list[dict]) -> dict:
    """The 95 % within-budget and 1.1x cost rules over the cases an optimum exists for."""
    feasible = [r for r in rows if r["optimum"] is not None]
    within = sum(r["within_budget"] for r in feasible)
    cheap = sum(r["cost_ratio"] <= 1.1 for r in feasible)
    n = max(len(feasible), 1)
    decision = sorted(r["decision_ms"]["total"] for r in rows)
    orbit = sum(r["orbit_error"] <= r["budget"] for r in feasible)
    lines = [f"- auto within the budget: {within}/{len(feasible)} cases ({within / n:.0%}; rule: 95 %)",
             f"- auto's frame within 1.1x the exhaustive optimum: {cheap}/{len(feasible)} "
             f"({cheap / n:.0%})",
             f"- cases no candidate meets: {len(rows) - len(feasible)}",
             f"- the choice kept after a {ORBIT:g}° orbit still within the budget: {orbit}/"
             f"{len(feasible)} ({orbit / n:.0%})",
             f"- decision cost: median {decision[len(decision) // 2]:.0f} ms (the first budget of a "
             f"scene pays its reference; later ones reuse it)"]
    return {"cases": len(rows), "feasible": len(feasible), "within": within, "within_1_1x": cheap,
            "orbit_within": orbit,
            "lines": lines}


def markdown(rows: list[dict], meta: dict) -> str:
    lines = ["# shadelab bench auto", "", *machine_lines(meta["machine"]), "",
             *meta["summary"]["lines"], "",
             f"Frame times: the exhaustive table's medians ({TABLE_FRAMES} frames a candidate). "
             f"The ratio: where auto's choice is not the optimum, the two timed against each other "
             f"({HEAD_FRAMES} frames each, interleaved in {HEAD_ROUNDS} rounds).", "",
             "| scene | size | budget | auto (mode, level) | auto ms | auto ꟻLIP | optimum (mode, level) "
             "| optimum ms | ratio, head to head | Phong full ms | Phong full ꟻLIP | ꟻLIP after orbit "
             "| probes | decision ms |",
             "|---|---|---:|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        a, o, p = r["auto"], r["optimum"], r["phong_full"]
        opt = f"{o['mode']}, {o['lod']} | {o['ms']:.2f}" if o else "none | –"
        ratio = f"{r['cost_ratio']:.2f}" if r["cost_ratio"] else "–"
        lines.append(f"| {r['scene']} | {r['width']}x{r['height']} | {r['budget']:g} | {a['mode']}, "
                     f"{a['lod']} | {a['ms']:.2f} | {a['error']:.4f} | {opt} | {ratio} | {p['ms']:.2f} "
                     f"| {p['error']:.4f} | {r['orbit_error']:.4f} | {r['probes']} "
                     f"| {r['decision_ms']['total']:.0f} |")
    if meta.get("spread"):
        lines += ["", "## The viewer: one decision spread over frames", "",
                  "What `update()` adds to each frame from `A` to the choice drawn (its units "
                  "of work, at most the slice unless one unit alone overruns it).", "",
                  *spread_lines(meta["spread"])]
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> Path:
    """Auto's frame time against the optimum's (and Phong-full's), one point per case."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(5.5, 4.5), layout="constrained")
    ax = fig.subplots()
    done = [r for r in rows if r["optimum"]]
    ax.scatter([r["optimum"]["ms"] for r in done], [r["auto"]["ms"] for r in done], s=14,
               label="auto", color="#d62728")
    ax.scatter([r["optimum"]["ms"] for r in done], [r["phong_full"]["ms"] for r in done], s=14,
               label="always Phong, full detail", color="0.5", marker="x")
    lo = min([r["optimum"]["ms"] for r in done] or [1.0])
    hi = max([max(r["auto"]["ms"], r["phong_full"]["ms"]) for r in done] or [10.0])
    ax.plot([lo, hi], [lo, hi], "k-", linewidth=0.8, label="= optimum")
    ax.plot([lo, hi], [1.1 * lo, 1.1 * hi], "k--", linewidth=0.6, label="1.1x optimum")
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_minor_formatter(NullFormatter())  # log minor labels overlap on a short range
    ax.set_xlabel("exhaustive optimum's frame (ms)")
    ax.set_ylabel("frame (ms)")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    return path
