"""`shadelab bench variants`: what specialised programs and lean buffers buy.

Four measurements, printed as Markdown tables (docs/variants.md quotes them):

1. frame time, specialised programs against the uber program, for 1, 4 and 16
   lights of mixed types and for 4 lights with specular off, in every mode;
2. programs compiled and compile time for a session that toggles all modes
   over those scenes, with Mesa's on-disk shader cache off (cold) and warm;
3. GPU buffer bytes: this renderer's shared indexed buffers against a
   conventional non-indexed flat-shading copy, made eagerly or lazily;
4. the vertex normal encodings: angular error against float32, bytes, frame time.

Frames are wall clock around clear + draw + ctx.finish() (llvmpipe's timer
queries do not cover rasterisation), the kinds being compared alternate frame
by frame so load on a shared machine hits both alike, and medians are
reported with their ratio.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import moderngl
import numpy as np

from app.adaptive.timing import FrameStats, TimingLoop, round_robin
from app.argparsing import ArgumentParser, int_in, size_arg
from app.bench.command import FRAMES_ARG, WARMUP_ARG, csv_of, faces_arg, one_of, prepare_out
from app.bench.machine import SINGLE_SAMPLED, load_average, machine_info, machine_lines
from app.bench.matrix import rings_for_faces
from app.geometry.normal_encoding import NORMAL_ENCODINGS, POSITION_BYTES, measure, vertex_stride
from app.outputs import write_text_atomic
from app.platforms.headless import BACKENDS
from app.render.renderer import Renderer
from app.render.request import DrawRequest, RenderOptions
from app.scene.contract import MODES, Scene
from app.scene.parse import parse_scene

FLOAT32_VERTEX = POSITION_BYTES + 12
MAX_RANDOM_NORMALS = 10_000_000  # 240 MB of float64 directions and their encodings


# ---------------------------------------------------------------- scenes


def mixed_lights(n: int) -> list[dict]:
    """n lights cycling directional, point, spot around the object, all reaching it."""
    lights = []
    for i in range(n):
        a = 2 * math.pi * (i + 0.5) / n
        around = [3.0 * math.cos(a), 1.5 + 0.5 * math.sin(3 * a), 3.0 * math.sin(a) + 2.0]
        colour = [round(1.8 / n + 0.1 * (i % 3), 3), round(1.6 / n, 3), round(1.4 / n, 3)]
        base = {"diffuse": colour, "specular": colour, "ambient": [0.02, 0.02, 0.02]}
        kind = ("directional", "point", "spot")[i % 3]
        if kind == "directional":
            lights.append(base | {"type": kind, "direction": [-c for c in around]})
        elif kind == "point":
            lights.append(base | {"type": kind, "position": around, "attenuation": [1.0, 0.05, 0.01]})
        else:
            lights.append(base | {"type": kind, "position": around, "direction": [-c for c in around],
                                  "cutoff": 35.0, "beam_width": 20.0, "attenuation": [1.0, 0.05, 0.0]})
    return lights


def bench_scene(lights: int, faces: int, size: tuple[int, int], specular: bool = True,
                normal_encoding: str = "float32") -> Scene:
    """An ellipsoid of about `faces` faces filling most of a `size` view, under mixed lights."""
    rings = rings_for_faces(faces)
    ks = [0.5, 0.5, 0.5] if specular else [0.0, 0.0, 0.0]
    return parse_scene({
        "camera": {"eye": [0.0, 0.0, 2.6], "target": [0.0, 0.0, 0.0], "fov_y": 60.0},
        "render": {"size": list(size), "two_sided": True, "normal_encoding": normal_encoding,
                   "samples": 0},  # single-sampled, as every measurement
        "light": mixed_lights(lights),
        "object": [{"mesh": "sphere", "segments": 2 * rings, "rings": rings, "scale": [1.9, 1.05, 1.0],
                    "material": {"diffuse": [0.8, 0.6, 0.5], "specular": ks, "shininess": 32.0}}],
    }, source=f"<bench {lights} lights>")


def scenes(faces: int, size: tuple[int, int]) -> dict[str, Scene]:
    return {"1 light": bench_scene(1, faces, size), "4 lights": bench_scene(4, faces, size),
            "16 lights": bench_scene(16, faces, size),
            "4 lights, specular off": bench_scene(4, faces, size, specular=False)}


# ---------------------------------------------------------------- timing


def random_directions(n: int, seed: int = 6) -> np.ndarray:
    """n unit vectors uniformly distributed on the sphere (normalised Gaussians)."""
    v = np.random.default_rng(seed).standard_normal((max(n, 1), 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def interleaved(runs: dict[str, Callable[[], float]], frames: int, warmup: int) -> dict[str, np.ndarray]:
    """ms of each run per round, the runs alternating frame by frame after `warmup` rounds."""
    return {name: np.array(ms) for name, ms in round_robin(runs, frames, warmup).items()}


def median_ms(ms: np.ndarray) -> float:
    return FrameStats.of(ms).median


def paired_ratio(numerator: np.ndarray, denominator: np.ndarray) -> float:
    """Median of the per-round ratios: a burst of load slows both frames of its round alike."""
    return float(np.median(numerator / denominator))


def _with_shaders(renderer: Renderer, shaders: str, timer: TimingLoop, mode: str) -> Callable[[], float]:
    def run() -> float:
        renderer.options = replace(renderer.options, shaders=shaders)
        return timer.wall(mode, renderer)
    return run


# ---------------------------------------------------------------- the four measurements


@dataclass
class Options:
    size: tuple[int, int]
    faces: int
    frames: int
    warmup: int
    modes: tuple[str, ...]
    random_normals: int = 1_000_000
    backend: str = "auto"


def frame_times(ctx: moderngl.Context, opt: Options) -> list[str]:
    """Specialised against uber, per scene and mode."""
    rows = ["| scene | mode | specialised ms | uber ms | uber / specialised (paired) | covered |",
            "|---|---|---:|---:|---:|---:|"]
    timer = TimingLoop(ctx, opt.size)
    for name, scene in scenes(opt.faces, opt.size).items():
        renderer = Renderer(ctx)
        renderer.load(scene)
        for mode in opt.modes:
            runs = {kind: _with_shaders(renderer, kind, timer, mode) for kind in ("specialised", "uber")}
            ms = interleaved(runs, opt.frames, opt.warmup)
            renderer.draw(DrawRequest(mode, opt.size, count_fragments=True))
            covered = renderer.stats.fragments / (opt.size[0] * opt.size[1])
            ratio = paired_ratio(ms["uber"], ms["specialised"])
            rows.append(f"| {name} | {mode} | {median_ms(ms['specialised']):.1f} | "
                        f"{median_ms(ms['uber']):.1f} | {ratio:.2f} | {covered:.0%} |")
        renderer.release()
    timer.release()
    return rows


# Mesa keeps compiled shaders in an on-disk cache (~/.cache/mesa_shader_cache):
# a program compiled by any earlier run costs next to nothing. The cold figures
# come from a child process with the cache off.
NO_SHADER_CACHE = {"MESA_SHADER_CACHE_DISABLE": "true"}


def compile_rows(ctx: moderngl.Context, opt: Options, cache: str) -> list[str]:
    """Table rows for a session that draws every mode of every bench scene, twice over.

    Mesa links in ctx.program() but compiles the machine code of a program on
    its first draw, so the first frame's extra time over a steady frame is
    counted too. The buffers are uploaded before that first frame, so the
    extra time is the programs' alone.
    """
    rows = []
    size = (64, 64)  # small: the first frame's extra time is compilation, not rasterisation
    timer = TimingLoop(ctx, size)
    for kind in ("specialised", "uber"):
        renderer = Renderer(ctx, options=RenderOptions(shaders=kind))
        overhead = 0.0
        first_pass = 0
        for session_pass in range(2):  # the second pass toggles through it all again
            for scene in scenes(opt.faces, size).values():
                renderer.load(scene)
                for gpu in renderer.gpu_meshes:
                    _ = gpu.vbo  # upload now: the first frame below times compilation only
                for mode in MODES:
                    first = timer.wall(mode, renderer)
                    steady = min(timer.wall(mode, renderer) for _ in range(2))
                    if session_pass == 0:
                        overhead += max(first - steady, 0.0)
            if session_pass == 0:
                first_pass = renderer.programs.compiled(*MODES)  # shading programs
        link = renderer.programs.compile_seconds * 1e3
        rows.append(f"| {kind} | {cache} | {first_pass} | "
                    f"{renderer.programs.compiled(*MODES) - first_pass} | "
                    f"{link:.0f} | {overhead:.0f} | {link + overhead:.0f} |")
        renderer.release()
    timer.release()
    return rows


def compile_session(ctx: moderngl.Context, opt: Options) -> list[str]:
    """Programs and compile time of the session, with Mesa's shader cache off and warm."""
    rows = ["| shaders | Mesa shader cache | programs compiled | compiled on second pass | "
            "ctx.program() ms | first-frame overhead ms | total ms |",
            "|---|---|---:|---:|---:|---:|---:|"]
    child = subprocess.run(
        [sys.executable, "-m", "app.bench.variants", "--compile-rows", "--faces", str(opt.faces),
         "--backend", opt.backend], capture_output=True, text=True, env=os.environ | NO_SHADER_CACHE,
        check=False)
    if child.returncode != 0:
        raise RuntimeError(f"cold compile run failed: {child.stderr.strip()[-500:]}")
    rows += [line for line in child.stdout.splitlines() if line.startswith("| ")]
    compile_rows(ctx, opt, "warming")  # fill the cache (it may already be full), rows dropped
    rows += compile_rows(ctx, opt, "warm")
    return rows


def buffer_memory(ctx: moderngl.Context, opt: Options) -> list[str]:
    """Measured bytes of the shared buffers against a conventional flat copy (computed).

    Flat mode here builds its flat layout (app/render/gpu_mesh.py: about one own
    vertex per face, position + centroid + face normal) when flat is first drawn;
    the copy a conventional renderer would add (3 own vertices per face, each
    position + face normal) is computed, eager (built at load) and lazy.
    """
    renderer = Renderer(ctx)
    renderer.load(bench_scene(1, opt.faces, (64, 64)))
    gpu = renderer.gpu_meshes[0]
    after_load = gpu.nbytes
    timer = TimingLoop(ctx, (64, 64))
    timer.wall("phong", renderer)
    smooth = gpu.nbytes
    timer.wall("gouraud", renderer)
    timer.wall("flat", renderer)
    after_flat = gpu.nbytes + gpu.flat_nbytes
    flat_copy = gpu.face_count * 3 * FLOAT32_VERTEX  # non-indexed: 3 own vertices per face
    mib = 1 << 20

    def row(name: str, load: int, drawn: int, flat: int) -> str:
        return (f"| {name} | {load / mib:.2f} | {drawn / mib:.2f} | {flat / mib:.2f} | "
                f"{(flat - drawn) / mib:.2f} |")

    rows = [f"Mesh: {gpu.face_count} faces, {gpu.vertex_count} vertices, float32 normals; "
            f"indexed vertex buffer {gpu.vbo.size} B + index buffer {gpu.ibo.size} B; "
            f"a flat copy would be {gpu.face_count} x 3 x {FLOAT32_VERTEX} B = {flat_copy} B.", "",
            "| buffers | after load MiB | Gouraud/Phong drawn MiB | flat drawn too MiB | "
            "flat mode's extra MiB |",
            "|---|---:|---:|---:|---:|",
            row("this renderer (measured: shared indexed, uploaded on first draw; lazy flat layout)",
                after_load, smooth, after_flat),
            row("conventional, eager flat copy (computed)", smooth + flat_copy, smooth + flat_copy,
                smooth + flat_copy),
            row("conventional, lazy flat copy (computed)", smooth, smooth, smooth + flat_copy)]
    timer.release()
    renderer.release()
    return rows


def normal_encodings(ctx: moderngl.Context, opt: Options) -> list[str]:
    """Error against float32, bytes, and the frame time of the vertex-normal-reading modes."""
    rows = [f"Error against float32 on the bench mesh's normals, and (max, random) on "
            f"{opt.random_normals} uniformly random unit directions; frame times at "
            f"{opt.size[0]}x{opt.size[1]}, 4 lights.", "",
            "| encoding | mean error deg | max error deg | max error deg, random | normal bytes | "
            "bytes/vertex | vertex buffer MiB | Gouraud ms | Phong ms | Gouraud / float32 | "
            "Phong / float32 |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    renderers = {}
    for name in NORMAL_ENCODINGS:
        renderers[name] = Renderer(ctx)
        renderers[name].load(bench_scene(4, opt.faces, opt.size, normal_encoding=name))
    timer = TimingLoop(ctx, opt.size)
    times = {}
    for mode in ("gouraud", "phong"):
        runs = {name: (lambda r=r, m=mode: timer.wall(m, r)) for name, r in renderers.items()}
        times[mode] = interleaved(runs, opt.frames, opt.warmup)
    normals = renderers["float32"].meshes[0].normals
    directions = random_directions(opt.random_normals)
    for name, renderer in renderers.items():
        err = measure(normals, name)
        worst = measure(directions, name)
        vbo = renderer.gpu_meshes[0].vertex_count * vertex_stride(name) / (1 << 20)
        g, ph = times["gouraud"], times["phong"]
        rows.append(f"| {name} | {err.mean_deg:.4f} | {err.max_deg:.4f} | {worst.max_deg:.4f} | "
                    f"{err.normal_bytes} | {err.bytes_per_vertex} | {vbo:.2f} | "
                    f"{median_ms(g[name]):.1f} | {median_ms(ph[name]):.1f} | "
                    f"{paired_ratio(g[name], g['float32']):.2f} | "
                    f"{paired_ratio(ph[name], ph['float32']):.2f} |")
        renderer.release()
    timer.release()
    return rows


# ---------------------------------------------------------------- entry point


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = ArgumentParser(prog="shadelab bench variants", description=__doc__.splitlines()[0])
    p.add_argument("--size", type=size_arg, default=(1920, 1080), help="frame size WxH (1920x1080)")
    p.add_argument("--faces", type=faces_arg, default=100_000, help="faces of the bench mesh (about)")
    p.add_argument("--frames", type=FRAMES_ARG, default=21, help="timed frames per kind (median)")
    p.add_argument("--warmup", type=WARMUP_ARG, default=2, help="untimed frames per kind first")
    p.add_argument("--random-normals", type=int_in(1, MAX_RANDOM_NORMALS), default=1_000_000,
                   help="random unit directions for the encodings' worst-case error")
    p.add_argument("--modes", type=csv_of(one_of(MODES)), default=MODES,
                   help="comma-separated modes to time")
    p.add_argument("--only", type=csv_of(one_of(SECTIONS)), default=SECTIONS,
                   help=f"comma-separated sections to run (default: all of {','.join(SECTIONS)})")
    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="headless OpenGL backend; auto (the default) tries EGL, then OSMesa")
    p.add_argument("--out", type=Path, help="also write variants.md (these tables and the machine) here")
    p.add_argument("--force", action="store_true", help="replace variants.md in --out")
    p.add_argument("--compile-rows", action="store_true", help=argparse.SUPPRESS)  # the cold child
    return p.parse_args(argv)


SECTIONS = ("frames", "compile", "memory", "normals")


def bench_variants(argv: list[str]) -> int:
    """Run the benchmark with command-line `argv` (after `bench variants`); print Markdown; 0 = ok."""
    from app.platforms.headless import create_context

    args = parse_args(argv)
    opt = Options(size=args.size, faces=args.faces, frames=args.frames, warmup=args.warmup,
                  modes=args.modes,
                  random_normals=args.random_normals, backend=args.backend)
    sections = {"frames": ("Frame time, specialised vs uber", frame_times),
                "compile": ("Compilation over a session toggling all modes", compile_session),
                "memory": ("GPU buffer memory", buffer_memory),
                "normals": ("Vertex normal encodings (4 lights)", normal_encodings)}
    md = args.out / "variants.md" if args.out else None
    if md is not None:
        prepare_out(args.out, [md], args.force)
    with create_context(args.backend) as headless:
        ctx = headless.ctx
        if args.compile_rows:  # compile_session's child, run with Mesa's shader cache off
            print("\n".join(compile_rows(ctx, opt, "off")))
            return 0
        machine = machine_info(ctx, headless.backend, ["variants", *argv])
        text = []  # what is printed, for variants.md

        def say(*lines: str) -> None:
            text.extend(lines)
            print(*lines, sep="\n", flush=True)

        say(f"shadelab bench variants {' '.join(argv)}".rstrip(),
            f"GL: {ctx.info['GL_RENDERER']}; {opt.size[0]}x{opt.size[1]}, about {opt.faces} faces, "
            f"median of {opt.frames} frames after {opt.warmup} warm-up, kinds interleaved")
        for key in args.only:
            title, run = sections[key]
            start = time.perf_counter()
            say(f"\n### {title}\n", *run(ctx, opt), f"\n({time.perf_counter() - start:.0f} s)")
    if md is not None:
        machine["load_average_end"] = load_average()
        write_text_atomic(md, "\n".join(["# shadelab bench variants", "", *machine_lines(machine),
                                         "", SINGLE_SAMPLED, "", *text[1:]]) + "\n", overwrite=True)
        print(f"wrote {md}")
    return 0


if __name__ == "__main__":
    sys.exit(bench_variants(sys.argv[1:]))
