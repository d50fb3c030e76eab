"""`shadelab bench peers`: headless frame time beside the renderers a user might pick instead.

Every renderer draws the benchmark's sphere (the very vertices, normals and
faces shadelab uploads) from the benchmark's camera, with its point and spot
light, at the same size, and hands back the image as a numpy array: that
readback is part of a headless frame for all of them (pyrender always returns
colour and depth). Each runs in its own process, so no two GL libraries share
a process's current context; all processes stay alive and take turns, one
frame each, so a burst of load on a shared machine hits every peer alike.
Frames are timed by wall clock in the worker; median of `--frames` after warm-up.
Ratios (Phong / hand-written, / floor, / PyVista; flat / Gouraud; flat's vertex path /
its geometry shader) are taken per round, between frames drawn back to back, then
summarised: median [p25–p75]; per size, the face count from which the vertex path wins
(`flat_crossover`) is reported beside them.

- shadelab: Phong, no multisampling, `Renderer.render()` (draw + readback);
  and the same with 4x MSAA, pyrender's fixed setting; its Gouraud, and its
  flat on both paths (the flat layout's vertex shader, the geometry shader);
- a minimal hand-written moderngl Blinn-Phong shader of the same model, and
  the constant-colour floor (app/bench/handwritten.py);
- pyrender `OffscreenRenderer` (EGL; metallic-roughness shading; 4x MSAA is
  hard-coded in its framebuffer, it cannot be switched off);
- PyVista (VTK, off screen; Phong with smooth shading; anti-aliasing off).

pyrender and PyVista are optional (``pip install -e '.[peers]'``); a peer
that is not installed, or fails, is reported as such.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import select
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from app.adaptive.timing import FrameStats, round_robin
from app.argparsing import ArgumentParser, size_arg
from app.bench.command import (
    FRAMES_ARG,
    WARMUP_ARG,
    common_options,
    csv_of,
    exit_status,
    faces_arg,
    prepare_out,
)
from app.bench.handwritten import KINDS, baseline
from app.bench.machine import load_average, machine_info
from app.bench.matrix import bench_scene, rings_for_faces, sphere_faces
from app.bench.peers_report import cell_ratios, flat_crossover, peers_markdown
from app.bench.report import faces_label
from app.outputs import write_atomic

PEERS = ("shadelab", "shadelab-unculled", "shadelab-msaa4", "shadelab-gouraud", "shadelab-flat",
         "shadelab-flat-geometry", "handwritten", "floor", "pyrender", "pyvista")
# name -> (mode, multisampling, flat path, cull) of the shadelab peers; "unculled" is Phong as
# it was before culling (docs/performance.md#culling-draw-order-and-the-depth-pre-pass)
_SHADELAB = {"shadelab": ("phong", 0, "vertex", True),
             "shadelab-unculled": ("phong", 0, "vertex", False),
             "shadelab-msaa4": ("phong", 4, "vertex", True),
             "shadelab-gouraud": ("gouraud", 0, "vertex", True),
             "shadelab-flat": ("flat", 0, "vertex", True),
             "shadelab-flat-geometry": ("flat", 0, "geometry", True)}


@contextmanager
def _shadelab(rings: int, size, mode: str, samples: int, flat_path: str, cull: bool
              ) -> Iterator[tuple[Callable, dict]]:
    from app.platforms.headless import create_context
    from app.platforms.info import gl_info
    from app.render.renderer import Renderer
    from app.render.request import DrawRequest, RenderOptions

    scene = bench_scene(rings, 64.0)
    scene.render.samples = samples
    with create_context("egl") as headless:
        renderer = Renderer(headless.ctx, options=RenderOptions(flat_path=flat_path, cull=cull))
        try:
            renderer.load(scene)
            # the evaluations and the overdraw (fragments per visible sample), once
            stats = renderer.render(DrawRequest(mode, size, count_fragments=True)).stats
            path = f", {flat_path} path" if mode == "flat" else ""
            path += "" if cull else ", unculled"
            info = {"renderer": f"shadelab {mode}{path} ({gl_info(headless.ctx)['GL_RENDERER']})",
                    "aa": f"{samples}x MSAA" if samples else "off", "evaluations": stats.evaluations,
                    "overdraw": stats.overdraw, "culled": stats.culled,
                    "per": stats.per, "vertices": stats.vertices,
                    "flat_layout_bytes": sum(g.flat_nbytes for g in renderer.gpu_meshes)}
            yield (lambda: renderer.render(DrawRequest(mode, size)).color), info
        finally:
            renderer.release()


def _bench_geometry(rings: int, aspect: float):
    """The uploaded mesh in world space, the frame's matrices and the scene, for the peers."""
    from app.geometry.transforms import normal_matrix
    from app.scene.frame import prepare_frame
    from app.scene.object_mesh import object_mesh

    scene = bench_scene(rings, 64.0)
    mesh = object_mesh(scene.objects[0], scene.source, "object[0].mesh")
    frame = prepare_frame(scene, scene.camera, aspect)
    model = frame.objects[0].model
    world = mesh.positions @ model[:3, :3].T + model[:3, 3]
    normals = mesh.normals @ normal_matrix(model).T  # the peers take world-space normals
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return world, mesh.faces, normals, frame, scene


def _pose_towards(position: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """A pose whose -z points along `direction` (pyrender's lights and cameras look down -z)."""
    from app.geometry.transforms import look_at

    vertical = abs(direction[1]) > 0.99 * np.linalg.norm(direction)
    up = np.array([1.0, 0.0, 0.0] if vertical else [0.0, 1.0, 0.0])
    return np.linalg.inv(look_at(position, position + direction, up))


@contextmanager
def _pyrender(rings: int, size) -> Iterator[tuple[Callable, dict]]:
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    import pyrender
    import trimesh

    world, faces, normals, frame, scene = _bench_geometry(rings, size[0] / size[1])
    tm = trimesh.Trimesh(world, faces, vertex_normals=normals, process=False)
    prs = pyrender.Scene(bg_color=[*scene.render.background, 1.0], ambient_light=[0.07] * 3)
    prs.add(pyrender.Mesh.from_trimesh(tm, smooth=True))
    cam = scene.camera
    prs.add(pyrender.PerspectiveCamera(yfov=np.radians(cam.fov_y), aspectRatio=size[0] / size[1],
                                       znear=cam.near, zfar=cam.far), pose=np.linalg.inv(frame.view))
    point, spot = scene.lights
    prs.add(pyrender.PointLight(color=point.diffuse, intensity=40.0),
            pose=_pose_towards(point.position, -point.position))
    prs.add(pyrender.SpotLight(color=spot.diffuse, intensity=80.0, innerConeAngle=np.radians(spot.beam_width),
                               outerConeAngle=np.radians(spot.cutoff)),
            pose=_pose_towards(spot.position, spot.direction))
    renderer = pyrender.OffscreenRenderer(*size)
    try:
        from OpenGL.GL import GL_RENDERER, glGetString  # pyrender's own context is current

        gl = glGetString(GL_RENDERER).decode()
        yield (lambda: renderer.render(prs)[0]), {"renderer": f"pyrender {pyrender.__version__} ({gl})",
                                                  "aa": "4x MSAA (fixed)"}
    finally:
        renderer.delete()


@contextmanager
def _pyvista(rings: int, size) -> Iterator[tuple[Callable, dict]]:
    import pyvista as pv

    world, faces, normals, _, scene = _bench_geometry(rings, size[0] / size[1])
    poly = pv.PolyData(world, np.hstack([np.full((len(faces), 1), 3), faces]).ravel())
    poly.point_data["Normals"] = normals
    poly.point_data.active_normals_name = "Normals"
    plotter = pv.Plotter(off_screen=True, window_size=list(size), lighting="none")
    material = scene.objects[0].material
    plotter.add_mesh(poly, color=material.diffuse, smooth_shading=True, specular=0.9,
                     specular_power=material.shininess, ambient=0.1)
    plotter.disable_anti_aliasing()
    plotter.set_background(scene.render.background)
    cam = scene.camera
    plotter.camera_position = [cam.eye, cam.target, cam.up]
    plotter.camera.view_angle, plotter.camera.clipping_range = cam.fov_y, (cam.near, cam.far)
    point, spot = scene.lights
    plotter.add_light(pv.Light(position=point.position, focal_point=(0, 0, 0), positional=True,
                               cone_angle=180, color=point.diffuse))
    plotter.add_light(pv.Light(position=spot.position, focal_point=spot.position + spot.direction,
                               positional=True, cone_angle=spot.cutoff, color=spot.diffuse))
    plotter.show(auto_close=False)

    def frame():
        plotter.render()
        return plotter.image  # reads the pixels back without rendering again

    try:
        window = plotter.render_window
        gl = next((line.split(":", 1)[1].strip() for line in window.ReportCapabilities().splitlines()
                   if line.strip().startswith("OpenGL renderer string")), "renderer unknown")
        yield frame, {"renderer": f"PyVista {pv.__version__} ({window.GetClassName()}, {gl})", "aa": "off"}
    finally:
        plotter.close()


def _setup(peer: str, rings: int, size):
    if peer in _SHADELAB:
        return _shadelab(rings, size, *_SHADELAB[peer])
    if peer in KINDS:
        return baseline(peer, rings, size)
    return {"pyrender": _pyrender, "pyvista": _pyvista}[peer](rings, size)


def _say(message: dict) -> None:
    print(json.dumps(message), flush=True)


def worker(argv: list[str]) -> int:
    """One peer in this process, driven over stdin: each 'frame' line renders one frame
    and answers its wall-clock milliseconds; the first line says ready or why not."""
    p = argparse.ArgumentParser()  # internal: started by peers_command, never by a user
    p.add_argument("peer", choices=PEERS, help="the renderer to drive")
    p.add_argument("--rings", type=int, required=True, help="the sphere's rings")
    p.add_argument("--size", type=size_arg, required=True, help="image size WxH")
    a = p.parse_args(argv)
    try:
        with _setup(a.peer, a.rings, a.size) as (frame, info):
            image = frame()  # the first frame compiles and uploads: not timed, not warm-up
            _say({"ready": True, **info})
            for line in sys.stdin:
                if line.strip() != "frame":
                    break
                start = time.perf_counter()
                image = frame()
                _say({"ms": (time.perf_counter() - start) * 1e3})
            _say({"image_mean": float(np.asarray(image).mean())})
    except ImportError as exc:
        _say({"error": f"not installed ({exc.name}): pip install -e '.[peers]'"})
    except Exception as exc:  # a peer's own failure is a result to report, not a crash
        _say({"error": f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"})
    return 0


# How long a worker may take to answer: its setup (import, context, upload of up to 16M
# faces), one frame. A worker that says nothing for that long is stopped and reported,
# never waited on forever (a broken install can hang in its import or its GL library).
READY_S = 600.0
FRAME_S = 300.0
# The optional peers, by the module a worker imports: one not installed is reported
# without starting a worker.
_OPTIONAL = {"pyrender": "pyrender", "pyvista": "pyvista"}


def _missing(peer: str) -> str | None:
    module = _OPTIONAL.get(peer)
    if module is not None and importlib.util.find_spec(module) is None:
        return f"not installed ({module}): pip install -e '.[peers]'"
    return None


class Peer:
    """A worker process holding one peer's context, mesh and framebuffer."""

    def __init__(self, peer: str, rings: int, size) -> None:
        self.name = peer
        self.proc: subprocess.Popen | None = None
        self._pending = b""
        missing = _missing(peer)
        if missing is not None:
            self.info = {"error": missing}
            return
        cmd = [sys.executable, "-m", "app.bench.peers", peer, "--rings", str(rings),
               "--size", f"{size[0]}x{size[1]}"]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.DEVNULL, bufsize=0)
        self.info = self._read(READY_S)

    def _read(self, seconds: float) -> dict:
        """The worker's next JSON line, or an error once it exits or says nothing for `seconds`."""
        deadline = time.monotonic() + seconds
        while True:
            while b"\n" in self._pending:
                line, self._pending = self._pending.split(b"\n", 1)
                if line.startswith(b"{"):
                    return json.loads(line)
            left = deadline - time.monotonic()
            if left <= 0:
                self._stop()
                return {"error": f"no answer within {seconds:g} s (stopped)"}
            if not select.select([self.proc.stdout], [], [], left)[0]:
                continue
            chunk = os.read(self.proc.stdout.fileno(), 1 << 16)
            if not chunk:
                return {"error": f"worker exited with {self.proc.wait()}"}
            self._pending += chunk

    def _stop(self) -> None:
        self.proc.kill()
        self.proc.wait()

    @property
    def ok(self) -> bool:
        return "error" not in self.info

    def frame(self) -> float:
        """One frame's milliseconds, as the worker timed it; NaN once the peer has failed."""
        if not self.ok:
            return float("nan")
        try:
            self.proc.stdin.write(b"frame\n")
            self.proc.stdin.flush()
        except OSError:  # the worker is gone: _read says how
            pass
        reply = self._read(FRAME_S)
        if "ms" not in reply:
            self.info.update(reply)
            return float("nan")
        return reply["ms"]

    def close(self) -> dict:
        if self.proc is None:
            return self.info
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write(b"quit\n")
                self.proc.stdin.flush()
                reply = self._read(FRAME_S)
                if not ("error" in reply and "error" in self.info):  # keep the first reason
                    self.info.update(reply)
            except (OSError, ValueError):  # the worker is gone already (Ctrl-C reaches it too)
                pass
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self._stop()
        return self.info


def time_peers(rings: int, size, frames: int, warmup: int) -> list[dict]:
    """All peers alive at once, one frame each in turn: load on a shared machine hits all alike."""
    peers = [Peer(name, rings, size) for name in PEERS]
    try:
        samples = round_robin({p.name: p.frame for p in peers}, frames, warmup)
    finally:
        infos = [p.close() for p in peers]
    rows = []
    for peer, info in zip(peers, infos, strict=True):
        ms = [t for t in samples[peer.name] if t == t]  # NaN: the peer had failed
        stats = FrameStats.of(ms).columns("median", "p25", "p75") if ms else {}
        rows.append({"peer": peer.name, **info, **stats, "ms_rounds": samples[peer.name]})
    return rows


def peers_command(argv: list[str]) -> int:
    """Time every peer at every size; write peers.json and peers.md."""
    p = ArgumentParser(prog="shadelab bench peers", description=__doc__.splitlines()[0])
    common_options(p, "out/bench")
    p.add_argument("--faces", type=csv_of(faces_arg), default=(20_000, 500_000),
                   help="comma-separated sphere face counts (default 20000,500000)")
    p.add_argument("--sizes", type=csv_of(size_arg), default=((512, 512), (1920, 1080)),
                   help="comma-separated image sizes WxH (default 512x512,1920x1080)")
    p.add_argument("--frames", type=FRAMES_ARG, default=30,
                   help="timed frames per peer and size (default 30)")
    p.add_argument("--warmup", type=WARMUP_ARG, default=3, help="untimed frames before them (default 3)")
    args = p.parse_args(argv)
    paths = {ext: args.out / f"peers.{ext}" for ext in ("json", "md")}
    prepare_out(args.out, list(paths.values()), args.force)
    machine = machine_info(None, None, ["peers", *argv])
    rows = []
    try:
        for faces in args.faces:
            rings = rings_for_faces(faces)
            for size in args.sizes:
                for row in time_peers(rings, size, args.frames, args.warmup):
                    rows.append({"size": f"{size[0]}x{size[1]}", "faces": sphere_faces(rings), **row})
                    text = row.get("error") or (f"{row['ms_median']:.1f} ms" if "ms_median" in row
                                                else "no frame timed")
                    print(f"{size[0]}x{size[1]} {faces_label(sphere_faces(rings))} {row['peer']}: {text}",
                          flush=True)
    except KeyboardInterrupt:  # keep the cells done so far, as the matrix does
        machine["interrupted"] = True
    machine["load_average_end"] = load_average()
    cells = list(dict.fromkeys((r["size"], r["faces"]) for r in rows))
    ratios = [{"size": size, "faces": faces, **cell_ratios([r for r in rows if (r["size"], r["faces"])
                                                            == (size, faces)])} for size, faces in cells]
    text = json.dumps({"meta": machine, "rows": rows, "ratios": ratios,
                       "flat_crossover": flat_crossover(ratios)}, indent=1) + "\n"
    write_atomic(paths["json"], lambda f: f.write(text.encode()), overwrite=True)
    markdown = peers_markdown(rows, machine)
    write_atomic(paths["md"], lambda f: f.write(markdown.encode()), overwrite=True)
    print(markdown, end="")
    return exit_status("peers", rows, machine)


if __name__ == "__main__":
    sys.exit(worker(sys.argv[1:]))
