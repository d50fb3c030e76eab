"""`shadelab bench normals`: vertex-normal weightings against analytic normals.

On welded UV spheres (as `prepare_mesh` welds them for computed normals) from
about 1,000 to 2,000,000 faces: each weighting's mean and max angular error
against the exact normal (the vertex position itself) and its time, beside
trimesh's own `Trimesh.vertex_normals` (angle-weighted; it needs scipy, which
only the benchmark's extras install), and crease splitting at 1M faces: of the smooth
sphere (nothing to split: the cost of testing every edge) and of a grid cube
(its 12 edges split).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from app.adaptive.timing import FrameStats
from app.argparsing import ArgumentParser
from app.bench.command import common_options, exit_status, prepare_out
from app.bench.machine import load_average, machine_info, machine_lines
from app.bench.matrix import rings_for_faces, sphere_faces
from app.bench.report import faces_label
from app.geometry.normals import WEIGHTINGS, angular_error_deg, split_creases, vertex_normals, weld
from app.geometry.shapes import analytic_normals, make_shape

FACES = {"quick": (1_000, 10_000, 50_000), "default": (1_000, 10_000, 100_000, 1_000_000, 2_000_000)}
CREASE_FACES = {"quick": 50_000, "default": 1_000_000}
CREASE_ANGLE = 30.0
FIELDS = ("method", "faces", "vertices", "ms_median", "ms_min", "repeats", "mean_deg", "max_deg",
          "out_vertices")


def welded_sphere(faces: int) -> tuple[np.ndarray, np.ndarray]:
    """The UV sphere nearest `faces`, welded at its seam and poles."""
    rings = rings_for_faces(faces)
    mesh = make_shape("sphere", {"segments": 2 * rings, "rings": rings})
    return weld(mesh.positions, mesh.faces)


def timed(fn, repeats: int) -> tuple[object, list[float]]:
    """Call `fn` `repeats` times; its last result and each call's milliseconds."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append((time.perf_counter() - start) * 1e3)
    return result, times


def _row(method: str, positions, faces, times: list[float], normals=None, exact=None, **extra) -> dict:
    stats = FrameStats.of(times)
    row = {"method": method, "faces": len(faces), "vertices": len(positions),
           "ms_median": stats.median, "ms_min": stats.min, "repeats": stats.frames,
           "mean_deg": None, "max_deg": None, "out_vertices": None, **extra}
    if normals is not None:
        error = angular_error_deg(normals, exact)
        row["mean_deg"], row["max_deg"] = float(error.mean()), float(error.max())
    return row


def trimesh_normals(positions: np.ndarray, faces: np.ndarray):
    """A callable timing trimesh's vertex normals on a fresh mesh (its cache starts empty)."""
    import trimesh

    return lambda: trimesh.Trimesh(positions, faces, process=False).vertex_normals


def has_scipy() -> bool:
    try:
        import scipy.sparse  # noqa: F401  trimesh's vertex normals use it, else a Python loop
    except ImportError:
        return False
    return True


def weighting_rows(target: int) -> list[dict]:
    """Every weighting and trimesh on the sphere nearest `target` faces."""
    positions, faces = welded_sphere(target)
    exact = analytic_normals("sphere", positions)
    repeats = 5 if len(faces) <= 200_000 else 3
    rows = []
    for weighting in WEIGHTINGS:
        normals, times = timed(lambda w=weighting: vertex_normals(positions, faces, w), repeats)
        rows.append(_row(weighting, positions, faces, times, normals, exact))
    if has_scipy():
        normals, times = timed(trimesh_normals(positions, faces), repeats)
        rows.append(_row("trimesh (angle)", positions, faces, times, normals, exact))
    return rows


def grid_cube(faces: int) -> tuple[np.ndarray, np.ndarray]:
    """A cube whose six sides are n x n grids (12 n² faces, nearest `faces`), welded: smooth
    everywhere but along its 12 edges, 90° creases."""
    n = max(1, round((faces / 12) ** 0.5))
    t = np.linspace(-1.0, 1.0, n + 1)
    u, v = (a.ravel() for a in np.meshgrid(t, t, indexing="ij"))
    side = np.stack([u, v, np.ones_like(u)], axis=1)  # the +z side; the others are rotations of it
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    quads = np.stack([a, a + (n + 1), a + (n + 2), a + 1], axis=1)
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    rotations = [np.eye(3), np.diag([1.0, -1.0, -1.0]),  # +z, -z, then +-x and +-y
                 np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], float),
                 np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], float),
                 np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float),
                 np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)]
    positions = np.concatenate([side @ r.T for r in rotations])
    faces_ = np.concatenate([tris + k * len(side) for k in range(6)])
    return weld(np.round(positions, 12), faces_)


def crease_rows(target: int) -> list[dict]:
    """Crease splitting (angle weighting, 30 degrees) of the sphere nearest `target` faces (no
    edge that sharp: the cost of testing every edge) and of a grid cube as large (12 creases)."""
    rows = []
    for name, (positions, faces) in (("sphere", welded_sphere(target)), ("cube", grid_cube(target))):
        split = lambda p=positions, f=faces: split_creases(p, f, CREASE_ANGLE)  # noqa: E731
        (out_positions, _, _), times = timed(split, 3)
        rows.append(_row(f"split_creases {CREASE_ANGLE:g}° ({name})", positions, faces, times,
                         out_vertices=len(out_positions)))
    return rows


def normals_markdown(rows: list[dict], machine: dict) -> str:
    lines = ["# shadelab bench normals", "", *machine_lines(machine), "",
             "Angular error against the analytic sphere normal; time is the median of the repeats.", "",
             "| faces | method | ms median | mean error ° | max error ° |", "|---:|---|---:|---:|---:|"]
    for r in rows:
        mean = "–" if r["mean_deg"] is None else f"{r['mean_deg']:.4f}"
        peak = "–" if r["max_deg"] is None else f"{r['max_deg']:.4f}"
        extra = f" → {r['out_vertices']:,} vertices" if r["out_vertices"] else ""
        lines.append(f"| {faces_label(r['faces'])} | {r['method']}{extra} | {r['ms_median']:.1f} "
                     f"| {mean} | {peak} |")
    return "\n".join(lines) + "\n"


def normals_command(argv: list[str]) -> int:
    """Run the normals benchmark and write normals.csv, normals.json and normals.md."""
    parser = ArgumentParser(prog="shadelab bench normals", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="up to 50k faces only")
    common_options(parser, "out/bench")
    args = parser.parse_args(argv)
    preset = "quick" if args.quick else "default"
    paths = {ext: args.out / f"normals.{ext}" for ext in ("csv", "json", "md")}
    prepare_out(args.out, list(paths.values()), args.force)
    if not has_scipy():
        print("trimesh's vertex_normals left out: it needs scipy (pip install -e '.[bench]')")
    machine = machine_info(None, None, ["normals", *argv])
    rows: list[dict] = []
    try:
        for target in FACES[preset]:
            here = weighting_rows(target)
            rows += here
            print(f"{faces_label(sphere_faces(rings_for_faces(target)))} faces: "
                  + ", ".join(f"{r['method']} {r['ms_median']:.1f} ms" for r in here), flush=True)
        rows += crease_rows(CREASE_FACES[preset])
    except KeyboardInterrupt:  # keep the sizes done so far, as the matrix does
        machine["interrupted"] = True
    machine["load_average_end"] = load_average()
    _write(paths, rows, machine)
    print(normals_markdown(rows, machine), end="")
    return exit_status("normals", rows, machine)


def _write(paths: dict[str, Path], rows: list[dict], machine: dict) -> None:
    with paths["csv"].open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows({k: ("" if r[k] is None else r[k]) for k in FIELDS} for r in rows)
    paths["json"].write_text(json.dumps({"meta": machine, "rows": rows}, indent=1) + "\n")
    paths["md"].write_text(normals_markdown(rows, machine))
