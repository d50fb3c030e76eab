"""`shadelab bench viewer`: frame time per mode through the real window path.

Each mode is drawn for a number of frames in a GLFW window (vsync off, HUD
off unless --hud), timing poll + draw + swap + glFinish per frame; the same
scene is then drawn headless (EGL/OSMesa, FBO of the same size, draw +
glFinish) in a child process — a GLX and an EGL context in one process would
share Mesa's dispatch table (see app/platforms/headless.py).

The two phases run one after the other, so on a loaded machine their medians
drift apart by more than the window layer costs. The window-layer figure is
therefore measured within the window's own context, frame by frame: window
frames (poll + draw + swap + glFinish) alternate with the same draw into an
offscreen FBO of the same size (draw + glFinish), and the difference of their
medians is the cost of poll + swap.
"""

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

from app.argparsing import ArgumentParser, size_arg
from app.errors import ShadelabError
from app.scene.contract import MODES

DEFAULT_SIZE = (1280, 720)


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="shadelab bench viewer", description=__doc__.splitlines()[0])
    p.add_argument("scene", nargs="?", help="scene TOML (default: the bundled scene)")
    p.add_argument("--size", type=size_arg, default=DEFAULT_SIZE, help="WxH (default 1280x720)")
    p.add_argument("--frames", type=int, default=60, help="timed frames per mode (default 60)")
    p.add_argument("--warmup", type=int, default=5, help="untimed frames per mode (default 5)")
    p.add_argument("--hud", action="store_true", help="draw the HUD too (adds its cost)")
    p.add_argument("--no-headless", dest="headless", action="store_false",
                   help="skip the headless comparison")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--headless-worker", action="store_true", help=argparse.SUPPRESS)
    return p


def _summary(seconds: list[float]) -> dict[str, float]:
    ms = sorted(s * 1000.0 for s in seconds)
    return {"median_ms": statistics.median(ms), "p90_ms": ms[int(0.9 * (len(ms) - 1))],
            "mean_ms": statistics.fmean(ms), "frames": len(ms)}


def _scene_path(scene: str | None) -> Path:
    from app.resources import default_scene_path

    return Path(scene) if scene else default_scene_path()


def measure_window(scene: Path, size: tuple[int, int], frames: int, warmup: int,
                   hud: bool) -> dict:
    """Per-mode frame times through Window + ViewerController, as the viewer draws."""
    import glfw

    from app.platforms.glfw_window import Window
    from app.viewer.controller import ViewerController
    from app.viewer.hooks import WindowHooks
    from app.viewer.options import ViewerOptions
    from app.viewer.scene_source import SceneSource

    window = Window("shadelab bench", size, vsync=False)
    try:
        options = ViewerOptions(size=size, hud=hud, vsync=False)
        controller = ViewerController(window.ctx, SceneSource(scene), options,
                                      WindowHooks.of(window))
        try:
            window.attach(controller)
            result = {"framebuffer": list(controller.size),
                      "renderer": window.ctx.info["GL_RENDERER"], "modes": {}}
            ctx = window.ctx
            parts = [ctx.renderbuffer(tuple(controller.size), 4),
                     ctx.depth_renderbuffer(tuple(controller.size))]
            fbo = ctx.framebuffer([parts[0]], parts[1])
            try:
                for mode in MODES:
                    controller.perform(f"mode {mode}")
                    times, offscreen = [], []
                    for i in range(warmup + frames):
                        start = time.perf_counter()
                        glfw.poll_events()
                        controller.on_render(ctx.screen, start)
                        glfw.swap_buffers(window.handle)
                        ctx.finish()
                        middle = time.perf_counter()
                        controller.on_render(fbo, middle)  # the same frame, no poll, no swap
                        ctx.finish()
                        if i >= warmup:
                            times.append(middle - start)
                            offscreen.append(time.perf_counter() - middle)
                    result["modes"][mode] = _summary(times)
                    result["modes"][mode]["offscreen_median_ms"] = _summary(offscreen)["median_ms"]
            finally:
                for obj in (fbo, *parts):
                    obj.release()
            return result
        finally:
            controller.release()
    finally:
        window.release()


def measure_headless(scene: Path, size: tuple[int, int], frames: int, warmup: int) -> dict:
    """Per-mode frame times of Renderer.draw into an FBO of the same size (this process)."""
    from app.platforms.headless import create_context
    from app.render.renderer import Renderer
    from app.scene.parse import load_scene

    with create_context("auto") as hc:
        ctx = hc.ctx
        renderer = Renderer(ctx)
        color, depth = ctx.renderbuffer(size, 4), ctx.depth_renderbuffer(size)
        fbo = ctx.framebuffer([color], depth)
        try:
            renderer.load(load_scene(scene))
            background = [float(c) for c in renderer.scene.render.background]
            result = {"backend": hc.backend, "renderer": ctx.info["GL_RENDERER"], "modes": {}}
            for mode in MODES:
                times = []
                for i in range(warmup + frames):
                    start = time.perf_counter()
                    fbo.use()
                    fbo.clear(*background, 1.0, depth=1.0)
                    renderer.draw(mode, *size)
                    ctx.finish()
                    if i >= warmup:
                        times.append(time.perf_counter() - start)
                result["modes"][mode] = _summary(times)
            return result
        finally:
            for obj in (fbo, color, depth):
                obj.release()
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
             f"mode, vsync off, HUD {'on' if report['hud'] else 'off'}",
             f"window: GLFW/GLX, {win['renderer']}"]
    if head:
        lines.append(f"headless: {head['backend']}, {head['renderer']}")
    lines.append(f"{'mode':<9}{'window ms':>11}{'p90':>8}{'fps':>8}{'FBO ms':>9}{'window layer':>15}"
                 + (f"{'headless ms':>13}" if head else ""))
    for mode in MODES:
        m = win["modes"][mode]
        row = (f"{mode:<9}{m['median_ms']:>11.2f}{m['p90_ms']:>8.2f}{1000 / m['median_ms']:>8.0f}"
               f"{m['offscreen_median_ms']:>9.2f}{m['median_ms'] - m['offscreen_median_ms']:>+12.2f} ms")
        if head:
            row += f"{head['modes'][mode]['median_ms']:>13.2f}"
        lines.append(row)
    lines += ["(medians; window = poll + draw + swap + glFinish; FBO = the same draw into an offscreen",
              " framebuffer of the window's context, alternating frame by frame; window layer = window-FBO;",
              " headless = draw + glFinish in a separate EGL/OSMesa process, run after the window)"]
    return "\n".join(lines)


def bench_viewer(argv: list[str] | None = None) -> int:
    """Entry point of `shadelab bench viewer [SCENE] [--size WxH] [--frames N] ...`; 0 on success.

    Needs a display (DISPLAY, e.g. Xvfb). Prints a table, or JSON with --json;
    returns 2 with a one-line message when no window can be opened.
    """
    args = _parser().parse_args(argv)
    scene = _scene_path(args.scene)
    if args.headless_worker:
        print(json.dumps(measure_headless(scene, args.size, args.frames, args.warmup)))
        return 0
    try:
        report = {"scene": scene.name, "size": list(args.size), "frames": args.frames,
                  "hud": args.hud,
                  "window": measure_window(scene, args.size, args.frames, args.warmup, args.hud)}
        if args.headless:
            report["headless"] = _headless_in_child(args, scene)
    except ShadelabError as exc:
        print(f"shadelab bench viewer: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(report) if args.json else format_table(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(bench_viewer())
