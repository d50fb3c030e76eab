"""`shadelab bench overdraw`: what culling and the depth pre-pass save, mesh by mesh.

For each scene (closed convex and non-convex solids, an open scan, overlapping objects
drawn far to near, the bundled scene at the viewer's default window size in every mode),
Phong is drawn three ways in the same rounds, one frame of each in turn: no culling and
no pre-pass, culled where proven (the renderer's default), and culled with a pre-pass on
every object (flat and Gouraud: the first two; the pre-pass is Phong's only). Each row
gives the fragments shaded per visible sample (overdraw) of each way, the frame medians
and the paired ratios. The pre-pass rule (app/render/passes.py PREPASS_OVERDRAW) is read
from these rows: the overdraw above which the pre-pass's paired ratio falls below 1
(docs/performance.md#culling-draw-order-and-the-depth-pre-pass).
"""

from __future__ import annotations

import json

import numpy as np

from app.adaptive.timing import TimingLoop, round_robin
from app.argparsing import ArgumentParser, size_arg
from app.bench.command import FRAMES_ARG, common_options, csv_of, exit_status, prepare_out
from app.bench.machine import SINGLE_SAMPLED, load_average, machine_info, machine_lines
from app.bench.matrix import bench_scene
from app.outputs import write_atomic
from app.render.renderer import Renderer
from app.render.request import DrawRequest, RenderOptions
from app.resources import bundled_meshes
from app.scene.contract import Scene
from app.scene.parse import parse_scene

WAYS = {"plain": RenderOptions(cull=False, prepass="never"),
        "culled": RenderOptions(prepass="never"),
        "culled + pre-pass": RenderOptions(prepass="always")}
LIGHT = [{"type": "point", "position": [3.0, 4.0, 5.0], "specular": [0.8] * 3},
         {"type": "directional", "direction": [-0.5, -0.4, -1.0], "diffuse": [0.3] * 3}]
MATERIAL = {"specular": [0.8] * 3, "shininess": 64.0}


def scenes() -> dict[str, Scene]:
    """The bench's scenes: from overdraw 1 after culling to well above it."""
    def mesh(name: str, rotate=(0.0, 30.0, 0.0)) -> Scene:
        return parse_scene({"light": LIGHT, "object": [{"mesh": name, "rotate": list(rotate),
                                                        "material": MATERIAL}]},
                           f"<{name}>", bundled_meshes())

    stack = {"camera": {"eye": [0.0, 0.5, 6.0], "target": [0, 0, 0]}, "light": LIGHT,
             "object": [{"mesh": "sphere", "translate": [0.2 * i, 0.1 * i, -1.2 * i],
                         "material": MATERIAL} for i in range(6)]}  # far to near in file order
    return {"sphere 20k": bench_scene(71, 64.0), "torus": mesh("torus"),
            "quadknot.obj": mesh("quadknot.obj"), "bunny.ply": mesh("bunny.ply", (0, 200, 0)),
            "six spheres in a row": parse_scene(stack, "<six spheres>")}


def measure(ctx, scene: Scene, size: tuple[int, int], frames: int, warmup: int,
            mode: str = "phong") -> dict:
    """One scene's row: each way's overdraw and frame times, and the paired ratios."""
    timer = TimingLoop(ctx, size)
    renderers = {}
    try:
        for way, options in WAYS.items():
            renderers[way] = Renderer(ctx, options=options)
            renderers[way].load(scene)
        overdraw = {}
        for way, r in renderers.items():
            timer.fbo.use()
            timer.fbo.clear(depth=1.0)
            overdraw[way] = r.draw(DrawRequest(mode, size, count_fragments=True)).overdraw
        ms = round_robin({w: (lambda r=r: timer.wall(mode, r)) for w, r in renderers.items()},
                         frames, warmup)
    finally:
        for r in renderers.values():
            r.release()
        timer.release()
    plain = np.asarray(ms["plain"])
    return {"mode": mode, "overdraw": overdraw, "ms_median": {w: float(np.median(t)) for w, t in ms.items()},
            "ratio_to_plain": {w: float(np.median(np.asarray(t) / plain)) for w, t in ms.items()},
            "prepass_to_culled": float(np.median(np.asarray(ms["culled + pre-pass"])
                                                 / np.asarray(ms["culled"]))),
            "ms_rounds": ms}


def runs(sizes: tuple) -> list[tuple[str, Scene, tuple[int, int], str]]:
    """(name, scene, size, mode) of each row: Phong on every scene at every size, then the
    bundled scene in every mode at its own size: the viewer's window on it."""
    from app.resources import default_scene_path
    from app.scene.contract import MODES
    from app.scene.parse import load_scene

    out = [(name, scene, size, "phong") for name, scene in scenes().items() for size in sizes]
    bundled = load_scene(default_scene_path())
    size = tuple(bundled.render.size)
    return out + [("bundled scene", bundled, size, mode) for mode in MODES]


def break_even(rows: list[dict]) -> float | None:
    """The overdraw (after culling) where the pre-pass's paired ratio reaches 1, from a line
    through (overdraw, ratio) of the rows; None if the rows do not cross 1 going up."""
    phong = [r for r in rows if r["mode"] == "phong"]
    x = np.array([r["overdraw"]["culled"] for r in phong])
    y = np.array([r["prepass_to_culled"] for r in phong])
    if len(x) < 2 or np.ptp(x) == 0:
        return None
    slope, intercept = np.polyfit(x, y, 1)
    return float((1.0 - intercept) / slope) if slope < 0 else None


def markdown(rows: list[dict], machine: dict, even: float | None) -> str:
    lines = ["# shadelab bench overdraw", "", *machine_lines(machine), "",
             "Phong, one frame of each way in turn; overdraw = fragments shaded per visible "
             "sample (occlusion queries); ms medians; ratios paired per round.", "", SINGLE_SAMPLED, "",
             "| scene | size | mode | overdraw plain | culled | pre-pass | ms plain | culled | "
             "pre-pass | culled / plain | pre-pass / culled |", "|---|---|---|" + "---:|" * 8]
    for r in rows:
        o, m = r["overdraw"], r["ms_median"]
        lines.append(f"| {r['scene']} | {r['size']} | {r['mode']} | {o['plain']:.2f} | {o['culled']:.2f} | "
                     f"{o['culled + pre-pass']:.2f} | {m['plain']:.1f} | {m['culled']:.1f} | "
                     f"{m['culled + pre-pass']:.1f} | {r['ratio_to_plain']['culled']:.2f} | "
                     f"{r['prepass_to_culled']:.2f} |")
    text = (f"{even:.2f}" if even is not None else "not reached by these scenes")
    lines += ["", f"Pre-pass break-even (a line through pre-pass / culled against the culled "
                  f"overdraw): {text}."]
    return "\n".join(lines) + "\n"


def overdraw_command(argv: list[str]) -> int:
    """Time the three ways on every scene and size; write overdraw.json and overdraw.md."""
    p = ArgumentParser(prog="shadelab bench overdraw", description=__doc__.splitlines()[0])
    common_options(p, "out/bench-overdraw")
    p.add_argument("--sizes", type=csv_of(size_arg), default=((512, 512), (1920, 1080)),
                   help="comma-separated image sizes WxH (default 512x512,1920x1080)")
    p.add_argument("--frames", type=FRAMES_ARG, default=15, help="timed frames per way (default 15)")
    args = p.parse_args(argv)
    paths = {ext: args.out / f"overdraw.{ext}" for ext in ("json", "md")}
    prepare_out(args.out, list(paths.values()), args.force)
    machine = machine_info(None, None, ["overdraw", *argv])
    from app.platforms.headless import create_context

    rows = []
    with create_context("egl") as headless:
        try:
            for name, scene, size, mode in runs(args.sizes):
                row = {"scene": name, "size": f"{size[0]}x{size[1]}",
                       **measure(headless.ctx, scene, size, args.frames, 3, mode)}
                rows.append(row)
                print(f"{name} {row['size']} {mode}: overdraw {row['overdraw']}, culled / plain "
                      f"{row['ratio_to_plain']['culled']:.2f}, pre-pass / culled "
                      f"{row['prepass_to_culled']:.2f}", flush=True)
        except KeyboardInterrupt:
            machine["interrupted"] = True
    machine["load_average_end"] = load_average()
    even = break_even(rows)
    text = json.dumps({"meta": machine, "rows": rows, "break_even": even}, indent=1) + "\n"
    write_atomic(paths["json"], lambda f: f.write(text.encode()), overwrite=True)
    report = markdown(rows, machine, even)
    write_atomic(paths["md"], lambda f: f.write(report.encode()), overwrite=True)
    print(report, end="")
    return exit_status("overdraw", rows, machine)
