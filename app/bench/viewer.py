"""`shadelab bench viewer`: frame time per mode through the real window path.

Each mode is drawn for a number of frames in a GLFW window (vsync off, HUD
off unless --hud), timing poll + draw + swap + glFinish per frame; the same
scene is then drawn headless (EGL/OSMesa, FBO of the same size, clear + draw
+ glFinish, modes round-robin: `app.adaptive.timing.TimingLoop`) in a child process — a
GLX and an EGL context in one process would share Mesa's dispatch table (see
app/platforms/headless.py).

The two phases run one after the other, so on a loaded machine their medians
drift apart by more than the window layer costs. The window-layer figure is
therefore measured within the window's own context, frame by frame: window
frames (poll + draw + swap + glFinish) alternate with the same draw into an
offscreen FBO of the same size (draw + glFinish), and the difference of their
medians is the cost of poll + swap.
"""

import argparse
import json
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.adaptive.timing import FrameStats, TimingLoop, round_robin, single_sampled, wall_ms
from app.argparsing import ArgumentParser, size_arg
from app.bench.command import FRAMES_ARG, WARMUP_ARG
from app.errors import ShadelabError
from app.outputs import write_text_atomic
from app.scene.contract import MODES

DEFAULT_SIZE = (1280, 720)


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="shadelab bench viewer", description=__doc__.splitlines()[0])
    p.add_argument("scene", nargs="?", help="scene TOML (default: the bundled scene)")
    p.add_argument("--size", type=size_arg, default=DEFAULT_SIZE, help="WxH (default 1280x720)")
    p.add_argument("--frames", type=FRAMES_ARG, default=60, help="timed frames per mode (default 60)")
    p.add_argument("--warmup", type=WARMUP_ARG, default=5, help="untimed frames per mode (default 5)")
    p.add_argument("--hud", action="store_true", help="draw the HUD too (adds its cost)")
    p.add_argument("--no-headless", dest="headless", action="store_false",
                   help="skip the headless comparison")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--out", type=Path, help="also write viewer.md (the table and the machine) here")
    p.add_argument("--force", action="store_true", help="replace viewer.md in --out")
    p.add_argument("--headless-worker", action="store_true", help=argparse.SUPPRESS)
    return p


def _summary(ms: list[float]) -> dict[str, float]:
    stats = FrameStats.of(ms)
    return {"median_ms": stats.median, "p90_ms": stats.p90, "mean_ms": stats.mean,
            "frames": stats.frames}


def _scene_path(scene: str | None) -> Path:
    from app.resources import default_scene_path

    return Path(scene) if scene else default_scene_path()


def measure_window(scene: Path, size: tuple[int, int], frames: int, warmup: int,
                   hud: bool) -> dict:
    """Per-mode frame times through Window + ViewerController, as the viewer draws."""

    from app.platforms.glfw_window import Window
    from app.viewer.commands import SetMode
    from app.viewer.controller import ViewerController
    from app.viewer.hooks import WindowHooks
    from app.viewer.options import ViewerOptions
    from app.viewer.scene_source import SceneSource

    window = Window("shadelab bench", size, vsync=False)
    try:
        # single-sampled, as every measurement: the window's own draw and the FBO's compare
        options = ViewerOptions(size=size, hud="full" if hud else "off", vsync=False, samples=0)
        controller = ViewerController(window.ctx, SceneSource(scene), options,
                                      WindowHooks.of(window))
        try:
            window.attach(controller)
            result = {"framebuffer": list(controller.size),
                      "renderer": window.ctx.info["GL_RENDERER"], "modes": {}}
            timer = TimingLoop(window.ctx, tuple(controller.size))
            try:
                for mode in MODES:
                    controller.perform(SetMode(mode))
                    ms = round_robin(_window_and_fbo(window, controller, timer.fbo), frames, warmup)
                    result["modes"][mode] = _summary(ms["window"])
                    result["modes"][mode]["offscreen_median_ms"] = _summary(ms["fbo"])["median_ms"]
                    result["modes"][mode] |= _unculled(ms)
            finally:
                timer.release()
            return result
        finally:
            controller.release()
    finally:
        window.release()


def _window_and_fbo(window, controller, fbo) -> dict[str, Callable[[], float]]:
    """A window frame (poll + draw + swap + glFinish), the same draw into `fbo` (draw +
    glFinish, no poll, no swap), and a window frame with culling off (what the viewer drew
    before it, docs/performance.md#culling-draw-order-and-the-depth-pre-pass), each
    returning its milliseconds."""
    import glfw

    ctx = window.ctx

    def window_frame() -> None:
        glfw.poll_events()
        controller.on_render(ctx.screen, time.perf_counter())
        glfw.swap_buffers(window.handle)
        ctx.finish()

    def fbo_frame() -> None:
        controller.on_render(fbo, time.perf_counter())
        ctx.finish()

    def unculled_frame() -> None:
        renderer = controller.renderer
        culled = renderer.options
        renderer.options = replace(culled, cull=False)
        try:
            window_frame()
        finally:
            renderer.options = culled

    return {"window": lambda: wall_ms(window_frame), "fbo": lambda: wall_ms(fbo_frame),
            "unculled": lambda: wall_ms(unculled_frame)}


def _unculled(ms: dict[str, list[float]]) -> dict[str, float]:
    """The unculled window frame's median and the paired median of culled over unculled
    (the two alternate, so the i-th of each were drawn in the same round)."""
    pairs = [a / b for a, b in zip(ms["window"], ms["unculled"], strict=False) if b > 0]
    return {"unculled_median_ms": _summary(ms["unculled"])["median_ms"],
            "culled_over_unculled": float(np.median(pairs)) if pairs else float("nan")}


def measure_headless(scene: Path, size: tuple[int, int], frames: int, warmup: int) -> dict:
    """Per-mode frame times of Renderer.draw into an FBO of the same size (this process)."""
    from app.platforms.headless import create_context
    from app.render.renderer import Renderer
    from app.scene.parse import load_scene

    with create_context("auto") as hc:
        renderer = Renderer(hc.ctx)
        timer = TimingLoop(hc.ctx, size)
        try:
            renderer.load(single_sampled(load_scene(scene)))
            times = timer.time_modes(renderer, MODES, frames, warmup)
            return {"backend": hc.backend, "renderer": hc.ctx.info["GL_RENDERER"],
                    "modes": {mode: _summary(t.wall_ms) for mode, t in times.items()}}
        finally:
            timer.release()
            renderer.release()


def _headless_in_child(args: argparse.Namespace, scene: Path) -> dict:
    cmd = [sys.executable, "-m", "app.bench.viewer", str(scene), "--headless-worker",
           "--size", f"{args.size[0]}x{args.size[1]}", "--frames", str(args.frames),
           "--warmup", str(args.warmup)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise ShadelabError(f"headless comparison failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout)


def format_table(report: dict) -> str:
    """The report as the text `shadelab bench viewer` prints."""
    win, head = report["window"], report.get("headless")
    w, h = win["framebuffer"]
    lines = [f"shadelab bench viewer: {report['scene']} at {w}x{h}, {report['frames']} frames per "
             f"mode, vsync off, HUD {'on' if report['hud'] else 'off'}, single-sampled "
             "(no multisampling, window and headless)",
             f"window: GLFW/GLX, {win['renderer']}"]
    if head:
        lines.append(f"headless: {head['backend']}, {head['renderer']}")
    lines.append(f"{'mode':<9}{'window ms':>11}{'p90':>8}{'fps':>8}{'FBO ms':>9}{'window layer':>15}"
                 f"{'unculled':>10}{'ratio':>7}" + (f"{'headless ms':>13}" if head else ""))
    for mode in MODES:
        m = win["modes"][mode]
        row = (f"{mode:<9}{m['median_ms']:>11.2f}{m['p90_ms']:>8.2f}{1000 / m['median_ms']:>8.0f}"
               f"{m['offscreen_median_ms']:>9.2f}{m['median_ms'] - m['offscreen_median_ms']:>+12.2f} ms"
               f"{m['unculled_median_ms']:>10.2f}{m['culled_over_unculled']:>7.2f}")
        if head:
            row += f"{head['modes'][mode]['median_ms']:>13.2f}"
        lines.append(row)
    lines += ["(medians; window = poll + draw + swap + glFinish; FBO = the same draw into an offscreen",
              " framebuffer of the window's context, alternating frame by frame; window layer = window-FBO;",
              " unculled = a window frame with culling off; ratio = culled / unculled, paired;",
              " headless = draw + glFinish in a separate EGL/OSMesa process, run after the window)"]
    return "\n".join(lines)


def markdown(report: dict, machine: dict) -> str:
    """The report as viewer.md: the machine, then the table in Markdown."""
    from app.bench.machine import machine_lines

    win, head = report["window"], report.get("headless")
    w, h = win["framebuffer"]
    lines = ["# shadelab bench viewer", "", *machine_lines(machine),
             f"- window: GLFW/GLX, {win['renderer']}"]
    if head:
        lines.append(f"- headless: {head['backend']}, {head['renderer']}")
    lines += ["", f"{report['scene']} at {w}x{h}, median of {report['frames']} frames per mode, "
              f"vsync off, HUD {'on' if report['hud'] else 'off'}, single-sampled (no "
              "multisampling, window and headless). Window = poll + draw + swap + "
              "glFinish; FBO = the same draw into an offscreen framebuffer of the window's context, "
              "alternating frame by frame; window layer = window - FBO; unculled = a window frame "
              "with culling off, alternating with the others"
              + ("; headless = draw + glFinish in a separate EGL/OSMesa process, run after the "
                 "window." if head else "."), "",
              "| mode | window ms | p90 ms | fps | FBO ms | window layer ms | window ms unculled "
              "| culled / unculled (paired) |" + (" headless ms |" if head else ""),
              "|---|---:|---:|---:|---:|---:|---:|---:|" + ("---:|" if head else "")]
    for mode in MODES:
        m = win["modes"][mode]
        row = (f"| {mode} | {m['median_ms']:.2f} | {m['p90_ms']:.2f} | {1000 / m['median_ms']:.0f} "
               f"| {m['offscreen_median_ms']:.2f} | {m['median_ms'] - m['offscreen_median_ms']:+.2f} "
               f"| {m['unculled_median_ms']:.2f} | {m['culled_over_unculled']:.2f} |")
        lines.append(row + (f" {head['modes'][mode]['median_ms']:.2f} |" if head else ""))
    return "\n".join(lines) + "\n"


def bench_viewer(argv: list[str] | None = None) -> int:
    """Entry point of `shadelab bench viewer [SCENE] [--size WxH] [--frames N] ...`; 0 on success.

    Needs a display (DISPLAY, e.g. Xvfb). Prints a table, or JSON with --json;
    returns 2 with a one-line message when no window can be opened.
    """
    from app.bench.command import prepare_out
    from app.bench.machine import load_average, machine_info

    argv = sys.argv[1:] if argv is None else argv
    args = _parser().parse_args(argv)
    scene = _scene_path(args.scene)
    if args.headless_worker:
        print(json.dumps(measure_headless(scene, args.size, args.frames, args.warmup)))
        return 0
    try:
        if args.out:
            prepare_out(args.out, [args.out / "viewer.md"], args.force)
        machine = machine_info(None, None, ["viewer", *argv])
        report = {"scene": scene.name, "size": list(args.size), "frames": args.frames,
                  "hud": args.hud,
                  "window": measure_window(scene, args.size, args.frames, args.warmup, args.hud)}
        if args.headless:
            report["headless"] = _headless_in_child(args, scene)
    except ShadelabError as exc:
        print(f"shadelab bench viewer: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(report) if args.json else format_table(report))
    if args.out:
        machine["load_average_end"] = load_average()
        write_text_atomic(args.out / "viewer.md", markdown(report, machine), overwrite=True)
        print(f"wrote {args.out / 'viewer.md'}", file=sys.stderr)  # stdout may be --json
    return 0


if __name__ == "__main__":
    raise SystemExit(bench_viewer())
