"""The structure space of a scene: the features that change which program or draw path
renders it, as factors with levels, a covering array over them, and scenes built from a
row of it (tests/oracles/test_structure_space.py).

Every value of every factor meets every value of every other factor in some row
(strength 2); the rows start from the full product of COMPLETE (lights x mode x
two-sided x specular), so those combinations all occur. The array is built greedily and
deterministically (the same rows on every run), and `uncovered` checks the property.
"""

from __future__ import annotations

import itertools
import json
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from app.geometry.shapes import make_shape
from app.scene.contract import MODES

FACTORS: dict[str, tuple] = {
    # every light structure: none shining (all disabled), the headlight, one of each
    # type, one of each together, and the most there may be (16)
    "lights": ("none", "headlight", "directional", "point", "spot", "mixed", "sixteen"),
    "mode": MODES,
    "two_sided": (False, True),
    # specular on; off because every light's Is is 0; off because the material's ks is 0
    "specular": ("on", "off-lights", "off-material"),
    "shininess": (0.0, 40.0, 2000.0),
    "emission": (False, True),
    "mesh": ("sphere", "torus", "cube", "obj-normals", "obj-plain", "ply-normals", "ply-plain",
             "stl-soup", "glb"),
    "normals": ("auto", "crease-30", "smooth"),
    "transform": ("uniform", "non-uniform", "mirrored"),
    "samples": (0, 4),
    "shaders": ("specialised", "uber"),
    "flat_path": ("vertex", "geometry"),
    "view": ("ordinary", "narrow"),
}
COMPLETE = ("lights", "mode", "two_sided", "specular")
PAIRWISE = tuple(f for f in FACTORS if f not in COMPLETE)

Row = dict[str, object]


def pairs_of(row: Row) -> set[tuple]:
    """The (factor, value, factor, value) pairs a row covers."""
    items = sorted(row.items())
    return {(a, va, b, vb) for (a, va), (b, vb) in itertools.combinations(items, 2)}


def all_pairs() -> set[tuple]:
    names = sorted(FACTORS)
    return {(a, va, b, vb) for a, b in itertools.combinations(names, 2)
            for va in FACTORS[a] for vb in FACTORS[b]}


def covering_rows() -> list[Row]:
    """The complete product of COMPLETE, each row given the PAIRWISE values that cover the
    most pairs not yet covered (ties to the least used value), then rows for any pair left."""
    rows: list[Row] = []
    covered: set[tuple] = set()
    used = {f: dict.fromkeys(FACTORS[f], 0) for f in PAIRWISE}
    for values in itertools.product(*(FACTORS[f] for f in COMPLETE)):
        rows.append(_fill(dict(zip(COMPLETE, values, strict=True)), covered, used))
    for pair in sorted(all_pairs() - covered, key=repr):
        if pair in covered:
            continue
        a, va, b, vb = pair
        seed = {f: FACTORS[f][0] for f in COMPLETE} | {a: va, b: vb}
        rows.append(_fill(seed, covered, used))
    return rows


def _fill(row: Row, covered: set[tuple], used: dict) -> Row:
    for f in PAIRWISE:
        if f in row:
            continue

        def gain(value, f=f) -> tuple[int, int]:
            new = pairs_of({**row, f: value}) - covered
            return len(new), -used[f][value]

        row[f] = max(FACTORS[f], key=gain)
    for f in PAIRWISE:
        used[f][row[f]] += 1
    covered |= pairs_of(row)
    return row


def uncovered(rows: list[Row]) -> set[tuple]:
    """The pairs no row covers (empty for a covering array of strength 2)."""
    return all_pairs() - set().union(*(pairs_of(r) for r in rows))


# ---------------------------------------------------------------- scenes

_DIR = {"type": "directional", "direction": [0.3, -0.6, -1.0], "ambient": [0.08, 0.08, 0.08],
        "diffuse": [0.8, 0.7, 0.6], "specular": [0.9, 0.9, 0.9]}
_POINT = {"type": "point", "position": [1.5, 2.0, 2.5], "attenuation": [0.5, 0.1, 0.05],
          "ambient": [0.05, 0.05, 0.05], "diffuse": [1.0, 0.9, 0.8], "specular": [1.0, 1.0, 1.0]}
_SPOT = {"type": "spot", "position": [-1.0, 2.5, 2.0], "direction": [0.35, -0.8, -0.6],
         "cutoff": 35.0, "beam_width": 15.0, "attenuation": [1.0, 0.05, 0.0],
         "ambient": [0.1, 0.1, 0.1], "diffuse": [0.9, 0.8, 0.5], "specular": [1.0, 1.0, 1.0]}
_TRANSFORMS = {"uniform": ([1.1, 1.1, 1.1], [20.0, 35.0, 10.0]),
               "non-uniform": ([1.4, 0.7, 1.0], [20.0, 35.0, 10.0]),
               "mirrored": ([-1.2, 0.9, 1.1], [-15.0, 25.0, 5.0])}
# the file meshes: a UV sphere, written with or without its normals
FILE_SPHERE = {"segments": 14, "rings": 8}
SIZE = (96, 72)


def lights_of(kind: str, specular: str) -> list[dict]:
    """The [[light]] tables of a lights level (the headlight is no table at all)."""
    if kind == "none":
        return [dict(_DIR, enabled=False)]
    many = [_DIR, _POINT, _SPOT]
    chosen = {"headlight": [], "directional": [_DIR], "point": [_POINT], "spot": [_SPOT],
              "mixed": many}.get(kind)
    if chosen is None:  # sixteen: each type, dimmed so that the sum does not clip everywhere
        chosen = [_dimmed(_rotated(many[i % 3], i), 1 / 6) for i in range(16)]
    if specular == "off-lights":
        chosen = [dict(light, specular=[0.0, 0.0, 0.0]) for light in chosen]
    return [dict(light) for light in chosen]


def _rotated(light: dict, i: int) -> dict:
    """A light moved around the y axis by i x 23 degrees (so the 16 differ)."""
    a = np.radians(23.0 * i)
    r = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    out = dict(light)
    for key in ("position", "direction"):
        if key in out:
            out[key] = list(r @ np.array(out[key], dtype=float))
    return out


def _dimmed(light: dict, k: float) -> dict:
    return {key: [k * v for v in value] if key in ("ambient", "diffuse", "specular") else value
            for key, value in light.items()}


def object_of(row: Row, folder: Path) -> dict:
    """The [[object]] table of a row (writing its mesh file into `folder` if it needs one)."""
    scale, rotate = _TRANSFORMS[row["transform"]]
    mesh = row["mesh"]
    obj = {"mesh": mesh, "scale": scale, "rotate": rotate,
           "material": {"ambient": [0.3, 0.2, 0.2], "diffuse": [0.8, 0.3, 0.25],
                        "specular": [0.0] * 3 if row["specular"] == "off-material" else [0.7] * 3,
                        "emission": [0.05, 0.02, 0.08] if row["emission"] else [0.0] * 3,
                        "shininess": row["shininess"]}}
    if mesh == "sphere":
        obj.update(segments=14, rings=8)
    elif mesh == "torus":
        obj.update(segments=16, rings=8)
    elif mesh != "cube":
        obj["mesh"] = write_mesh_file(mesh, folder).name
    if row["normals"] != "auto":
        obj.update(normals="computed", crease_angle=30.0 if row["normals"] == "crease-30" else 180.0)
    return obj


def scene_dict(row: Row, folder: Path) -> dict:
    """The scene of a row, with the ordinary camera (a narrow view is aimed after loading)."""
    return {"camera": {"eye": [0.0, 1.2, 4.5], "target": [0.0, 0.0, 0.0], "fov_y": 40.0,
                       "near": 0.5, "far": 20.0},
            "render": {"size": list(SIZE), "two_sided": row["two_sided"],
                       "samples": row["samples"]},
            "light": lights_of(row["lights"], row["specular"]),
            "object": [object_of(row, folder)]}


def narrow_camera(eye: np.ndarray, points: np.ndarray) -> dict:
    """A 1e-4 degree view from `eye` at the world-space point of `points` nearest to it (a
    vertex some faces meet at, visible on a convex or outer surface): float32 cannot carry
    it, so the renderer takes its exact CPU path (app/render/clip.py)."""
    target = points[np.argmin(np.linalg.norm(points - eye, axis=1))]
    return {"eye": list(eye), "target": list(target), "fov_y": 1e-4, "near": 0.5, "far": 20.0}


# ---------------------------------------------------------------- mesh files

def write_mesh_file(kind: str, folder: Path) -> Path:
    """A UV sphere as `kind` (OBJ or PLY with or without normals, a binary STL soup, a GLB
    with normals) in `folder`; the same file for the same kind."""
    m = make_shape("sphere", FILE_SPHERE)
    p, f, n = m.positions, m.faces, m.normals
    suffix = {"obj": ".obj", "ply": ".ply", "stl": ".stl", "glb": ".glb"}[kind.split("-")[0]]
    path = folder / f"{kind}{suffix}"
    if path.exists():
        return path
    normals = kind.endswith("-normals") or kind == "glb"
    writer = {".obj": _obj, ".ply": _ply, ".stl": _stl, ".glb": _glb}[suffix]
    path.write_bytes(writer(p, f, n if normals else None))
    return path


def _obj(p: np.ndarray, f: np.ndarray, n: np.ndarray | None) -> bytes:
    lines = ["v " + " ".join(repr(float(c)) for c in row) for row in p]
    if n is not None:
        lines += ["vn " + " ".join(repr(float(c)) for c in row) for row in n]
        lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in f]
    else:
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in f]
    return ("\n".join(lines) + "\n").encode()


def _ply(p: np.ndarray, f: np.ndarray, n: np.ndarray | None) -> bytes:
    props = ["x", "y", "z"] + (["nx", "ny", "nz"] if n is not None else [])
    head = ["ply", "format ascii 1.0", f"element vertex {len(p)}",
            *[f"property double {name}" for name in props], f"element face {len(f)}",
            "property list uchar int vertex_indices", "end_header"]
    rows = np.hstack([p, n]) if n is not None else p
    body = [" ".join(repr(float(v)) for v in row) for row in rows]
    body += [f"3 {a} {b} {c}" for a, b, c in f]
    return ("\n".join(head + body) + "\n").encode()


def _stl(p: np.ndarray, f: np.ndarray, _n: np.ndarray | None) -> bytes:
    out = [b"shadelab structure-space soup".ljust(80, b" "), struct.pack("<I", len(f))]
    for tri in f:
        v = p[tri]
        normal = np.cross(v[1] - v[0], v[2] - v[0])
        normal = normal / max(np.linalg.norm(normal), 1e-300)
        out.append(struct.pack("<12fH", *normal, *v.ravel(), 0))
    return b"".join(out)


def _glb(p: np.ndarray, f: np.ndarray, n: np.ndarray | None) -> bytes:
    pos, nor = p.astype("<f4").tobytes(), n.astype("<f4").tobytes()
    idx = f.astype("<u4").tobytes()
    binary = pos + nor + idx
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
             {"buffer": 0, "byteOffset": len(pos), "byteLength": len(nor)},
             {"buffer": 0, "byteOffset": len(pos) + len(nor), "byteLength": len(idx)}]
    accessors = [{"bufferView": 0, "componentType": 5126, "count": len(p), "type": "VEC3",
                  "min": p.min(0).tolist(), "max": p.max(0).tolist()},
                 {"bufferView": 1, "componentType": 5126, "count": len(p), "type": "VEC3"},
                 {"bufferView": 2, "componentType": 5125, "count": f.size, "type": "SCALAR"}]
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}], "buffers": [{"byteLength": len(binary)}],
           "bufferViews": views, "accessors": accessors,
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1},
                                       "indices": 2}]}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = (struct.pack("<I4s", len(text), b"JSON") + text
              + struct.pack("<I4s", len(binary), b"BIN\0") + binary)
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunks)) + chunks


def rows_by_id(rows: list[Row]) -> Iterator[tuple[str, Row]]:
    """(a test id, the row) for pytest's parametrize: the row's values, short."""
    for i, row in enumerate(rows):
        yield f"{i:03d}-" + "-".join(str(row[f]) for f in (*COMPLETE, "mesh", "view")), row
