"""Built-in shapes whose normals are born with the model (analytic, not computed).

All shapes are centred at the origin with counter-clockwise outward winding.
:func:`make_shape` raises :class:`ShapeParamError` (a ValueError) for a bad
shape name or parameter; the scene loader turns it into a SceneError.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from numbers import Integral, Real

import numpy as np

from app.geometry.mesh import Mesh

BUILTIN_PARAMS: dict[str, dict[str, int | float]] = {
    "sphere": {"segments": 64, "rings": 32},
    "icosphere": {"subdivisions": 3},
    "cube": {},
    "cylinder": {"segments": 64},
    "cone": {"segments": 64},
    "torus": {"major_radius": 1.0, "minor_radius": 0.35, "segments": 64, "rings": 32},
    "plane": {"subdivisions": 1},
}

# (minimum, maximum) of each integer parameter; the maxima keep a typo from
# asking for billions of triangles (icosphere 8 is already 1.3M faces).
_INT_RANGES: dict[str, dict[str, tuple[int, int]]] = {
    "sphere": {"segments": (3, 4096), "rings": (2, 4096)},
    "icosphere": {"subdivisions": (0, 8)},
    "cylinder": {"segments": (3, 65536)},
    "cone": {"segments": (3, 65536)},
    "torus": {"segments": (3, 4096), "rings": (3, 4096)},
    "plane": {"subdivisions": (1, 2048)},
}


class ShapeParamError(ValueError):
    """A bad built-in shape name or parameter; ``param`` names the parameter (or None)."""

    def __init__(self, param: str | None, message: str) -> None:
        self.param = param
        super().__init__(message)


def make_shape(name: str, params: Mapping[str, object] | None = None) -> Mesh:
    """Build the built-in shape ``name`` with ``params`` over BUILTIN_PARAMS defaults.

    Errors are ShapeParamError; the caller adds the scene file.
    """
    values = shape_params(name, params)
    positions, faces, normals = _BUILDERS[name](**values)
    return Mesh(positions, faces, normals, name)


def shape_params(name: str, params: Mapping[str, object] | None = None) -> dict[str, int | float]:
    """The checked parameters of a built-in (defaults filled in), without building it."""
    if name not in BUILTIN_PARAMS:
        raise ShapeParamError(
            None, f"unknown shape {name!r} (expected one of {', '.join(BUILTIN_PARAMS)})"
        )
    return _resolve_params(name, dict(params or {}))


def analytic_normals(name: str, positions: np.ndarray, params: Mapping[str, object] | None = None
                     ) -> np.ndarray:
    """Exact surface normals at ``positions`` for sphere, icosphere and torus."""
    positions = np.asarray(positions, dtype=np.float64)
    if name in ("sphere", "icosphere"):
        return _unit(positions)
    if name == "torus":
        major = float(_resolve_params("torus", dict(params or {}))["major_radius"])
        ring = positions * np.array([1.0, 0.0, 1.0])  # project onto the xz plane
        centre = major * _unit(ring)  # nearest point of the tube's centre circle
        return _unit(positions - centre)
    raise ValueError(f"no analytic normals for shape {name!r} (only sphere, icosphere, torus)")


# --- parameters ----------------------------------------------------------


def _resolve_params(name: str, given: dict[str, object]) -> dict[str, int | float]:
    defaults = BUILTIN_PARAMS[name]
    unknown = sorted(set(given) - set(defaults))
    if unknown:
        expected = ", ".join(defaults) if defaults else "none"
        raise ShapeParamError(
            unknown[0], f"unknown parameter {unknown[0]!r} for {name} (expected: {expected})"
        )
    values = {**defaults, **given}
    for param, value in values.items():
        if param in _INT_RANGES.get(name, {}):
            values[param] = _check_int(param, value, *_INT_RANGES[name][param])
        else:
            values[param] = _check_positive(param, value)
    if name == "torus" and values["minor_radius"] >= values["major_radius"]:
        raise ShapeParamError("minor_radius", "minor_radius must be smaller than major_radius")
    return values


def _check_int(param: str, value: object, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or not low <= value <= high:
        raise ShapeParamError(param, f"{param} must be an integer from {low} to {high}, "
                                     f"got {value!r}")
    return int(value)


def _check_positive(param: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, Real) or not (
        math.isfinite(value) and value > 0
    ):
        raise ShapeParamError(param, f"{param} must be a positive number, got {value!r}")
    return float(value)


# --- builders: each returns (positions, faces, normals) -------------------

Arrays = tuple[np.ndarray, np.ndarray, np.ndarray]


def _sphere(segments: int, rings: int) -> Arrays:
    """UV sphere: a (rings+1) x (segments+1) grid, seam and poles duplicated.

    The seam column and the pole rows are exact copies of each other's
    positions (not sin(pi) ~ 1e-16), so welding by exact position closes them.
    """
    theta = np.linspace(0.0, math.pi, rings + 1)[:, None]
    phi = np.linspace(0.0, 2.0 * math.pi, segments + 1)[None, :]
    sin_t, cos_t = np.sin(theta), np.cos(theta)
    sin_t[[0, -1]], cos_t[[0, -1]] = 0.0, [[1.0], [-1.0]]
    cos_p, sin_p = np.cos(phi), np.sin(phi)
    cos_p[:, -1], sin_p[:, -1] = cos_p[:, 0], sin_p[:, 0]
    grid = np.stack(np.broadcast_arrays(sin_t * cos_p, cos_t, -sin_t * sin_p), axis=-1)
    positions = grid.reshape(-1, 3)
    a, b, c, d = _grid_quads(rings, segments, segments + 1)
    # the quads touching a pole have two corners on it: keep only their real triangle
    first = np.stack([a, b, c], axis=-1)[:-1]  # row rings-1: b and c are the south pole
    second = np.stack([a, c, d], axis=-1)[1:]  # row 0: a and d are the north pole
    faces = np.concatenate([first.reshape(-1, 3), second.reshape(-1, 3)])
    return positions, faces, positions.copy()


def _icosphere(subdivisions: int) -> Arrays:
    """Icosahedron, each level splitting every triangle in four, projected to the sphere."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    positions = np.array([
        [-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
        [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
        [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1],
    ], dtype=np.float64)
    faces = np.array([
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ], dtype=np.int64)
    positions = _unit(positions)
    for _ in range(subdivisions):
        positions, faces = _subdivide(positions, faces)
    return positions, faces, positions.copy()


def _subdivide(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split each triangle into four at its edge midpoints (shared between neighbours)."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    unique_edges, edge_id = np.unique(edges, axis=0, return_inverse=True)
    mid = len(positions) + edge_id.reshape(-1, 3)  # midpoints of edges 01, 12, 20
    midpoints = _unit(positions[unique_edges].sum(axis=1))
    a, b, c = faces.T
    m01, m12, m20 = mid.T
    new_faces = np.concatenate([
        np.stack([a, m01, m20], axis=1), np.stack([b, m12, m01], axis=1),
        np.stack([c, m20, m12], axis=1), np.stack([m01, m12, m20], axis=1),
    ])
    return np.concatenate([positions, midpoints]), new_faces


def _cube() -> Arrays:
    """[-1,1]^3 with 4 vertices per face (24) so each face has its own normal."""
    positions, faces, normals = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            normal = np.zeros(3)
            normal[axis] = sign
            u = np.roll(np.eye(3)[axis], 1)  # (u, v, normal) right-handed for sign +1
            v = np.cross(normal, u)
            corners = [normal + su * u + sv * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            base = len(positions)
            positions.extend(corners)
            normals.extend([normal] * 4)
            faces.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]])
    return np.array(positions), np.array(faces), np.array(normals)


def _cylinder(segments: int) -> Arrays:
    """Radius 1, y from -1 to 1; side vertices have radial normals, caps have +-y."""
    phi = 2.0 * math.pi * np.arange(segments) / segments
    ring = np.stack([np.cos(phi), np.zeros(segments), -np.sin(phi)], axis=1)
    up = np.array([0.0, 1.0, 0.0])
    bottom, top = ring - up, ring + up
    j = np.arange(segments)
    k = (j + 1) % segments
    side_faces = np.concatenate([
        np.stack([j, k, segments + k], axis=1), np.stack([j, segments + k, segments + j], axis=1)
    ])
    parts = [(np.concatenate([bottom, top]), side_faces, np.concatenate([ring, ring]))]
    parts.append(_cap(top, up, flip=False))
    parts.append(_cap(bottom, -up, flip=True))
    return _join(parts)


def _cone(segments: int) -> Arrays:
    """Radius 1 at y=-1, apex at y=1, with a base cap.

    The side satisfies sqrt(x^2+z^2) = (1-y)/2, so its normal at angle phi is
    (cos phi, 1/2, -sin phi)/sqrt(5/4).  The apex is duplicated per segment
    and given the side normal at the middle of that segment.
    """
    phi = 2.0 * math.pi * np.arange(segments) / segments
    mid = phi + math.pi / segments
    base = np.stack([np.cos(phi), -np.ones(segments), -np.sin(phi)], axis=1)
    apex = np.tile([0.0, 1.0, 0.0], (segments, 1))
    side_normals = _unit(np.stack([np.cos(phi), np.full(segments, 0.5), -np.sin(phi)], axis=1))
    apex_normals = _unit(np.stack([np.cos(mid), np.full(segments, 0.5), -np.sin(mid)], axis=1))
    j = np.arange(segments)
    side_faces = np.stack([j, (j + 1) % segments, segments + j], axis=1)
    parts = [(np.concatenate([base, apex]), side_faces,
              np.concatenate([side_normals, apex_normals]))]
    parts.append(_cap(base, np.array([0.0, -1.0, 0.0]), flip=True))
    return _join(parts)


def _torus(major_radius: float, minor_radius: float, segments: int, rings: int) -> Arrays:
    """Torus around the y axis (its ring in the xz plane); grid with wrapped indices."""
    u = 2.0 * math.pi * np.arange(segments)[:, None] / segments  # around the main ring
    v = 2.0 * math.pi * np.arange(rings)[None, :] / rings  # around the tube
    normals = np.stack(np.broadcast_arrays(np.cos(v) * np.cos(u), np.sin(v),
                                           -np.cos(v) * np.sin(u)), axis=-1).reshape(-1, 3)
    centre = np.stack(np.broadcast_arrays(np.cos(u), 0.0 * v, -np.sin(u)), axis=-1).reshape(-1, 3)
    positions = major_radius * centre + minor_radius * normals
    i, j = np.meshgrid(np.arange(segments), np.arange(rings), indexing="ij")
    a = i * rings + j
    b = ((i + 1) % segments) * rings + j
    c = ((i + 1) % segments) * rings + (j + 1) % rings
    d = i * rings + (j + 1) % rings
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([a, c, d], -1).reshape(-1, 3)])
    return positions, faces, normals


def _plane(subdivisions: int) -> Arrays:
    """2x2 square in the xz plane facing +y, as a subdivisions x subdivisions grid."""
    n = subdivisions
    coords = np.linspace(-1.0, 1.0, n + 1)
    z, x = np.meshgrid(coords, coords, indexing="ij")
    positions = np.stack([x, np.zeros_like(x), z], axis=-1).reshape(-1, 3)
    a, b, c, d = _grid_quads(n, n, n + 1)  # a=(z,x) b=(z+1,x) c=(z+1,x+1) d=(z,x+1)
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([a, c, d], -1).reshape(-1, 3)])
    normals = np.tile([0.0, 1.0, 0.0], (len(positions), 1))
    return positions, faces, normals


# --- building blocks -----------------------------------------------------


def _grid_quads(rows: int, cols: int, stride: int) -> tuple[np.ndarray, ...]:
    """Corner indices (rows, cols) of a row-major grid's quads: (r,c) (r+1,c) (r+1,c+1) (r,c+1)."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = r * stride + c
    return a, a + stride, a + stride + 1, a + 1


def _cap(ring: np.ndarray, normal: np.ndarray, flip: bool) -> Arrays:
    """A disc: centre plus its own copy of the ring, all with ``normal``."""
    count = len(ring)
    centre = ring.mean(axis=0) * np.array([0.0, 1.0, 0.0])
    j = np.arange(count)
    faces = np.stack([np.zeros(count, dtype=np.int64), 1 + j, 1 + (j + 1) % count], axis=1)
    if flip:
        faces = faces[:, [0, 2, 1]]
    positions = np.concatenate([centre[None, :], ring])
    return positions, faces, np.tile(normal, (count + 1, 1))


def _join(parts: list[Arrays]) -> Arrays:
    offsets = np.cumsum([0] + [len(p) for p, _, _ in parts[:-1]])
    return (np.concatenate([p for p, _, _ in parts]),
            np.concatenate([f + o for (_, f, _), o in zip(parts, offsets, strict=True)]),
            np.concatenate([n for _, _, n in parts]))


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


_BUILDERS: dict[str, Callable[..., Arrays]] = {
    "sphere": _sphere, "icosphere": _icosphere, "cube": _cube, "cylinder": _cylinder,
    "cone": _cone, "torus": _torus, "plane": _plane,
}
