"""The triangle mesh type and the resolution of a scene's normal options."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import MeshError
from app.geometry import normals as nrm

NORMAL_SOURCES = ("auto", "file", "computed")
# Every finite coordinate of a mesh (file or built-in, after a glTF node's transform):
# |x| <= MAX_COORDINATE, the scene contract's limit, so float64 products of three stay
# finite and the float32 upload keeps what float64 had. A mesh whose largest |x| is below
# MIN_EXTENT would reach the GPU as float32 denormals or zeros: nothing drawn.
MAX_COORDINATE = 1e30
MIN_EXTENT = 1e-30


@dataclass
class Mesh:
    """A triangle mesh; faces are counter-clockwise when seen from the front.

    ``positions`` (V,3) float64, ``faces`` (F,3) int64, ``normals`` (V,3) float64
    unit vertex normals or None when the source had none.  Arrays are coerced
    to those dtypes (without copying when they already match).
    """

    positions: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None
    name: str = ""
    # what the file held that shadelab does not draw ("texture", "material", ...): for notes
    unused: tuple[str, ...] = ()
    # one line each, for the user on every load (app.errors.print_notes): e.g. faces dropped
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        self.positions = _rows(self.positions, np.float64, "positions")
        self.faces = _rows(self.faces, np.int64, "faces")
        if self.normals is not None:
            self.normals = _rows(self.normals, np.float64, "normals")
            if self.normals.shape != self.positions.shape:
                raise ValueError(
                    f"normals {self.normals.shape} do not match positions {self.positions.shape}"
                )


def _rows(values: object, dtype: type, what: str) -> np.ndarray:
    """``values`` as an (N,3) array of ``dtype``; an empty input becomes (0,3)."""
    array = np.asarray(values, dtype=dtype)
    if array.size == 0:
        return array.reshape(0, 3)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{what} must be an (N, 3) array, got shape {array.shape}")
    return array


def usable_faces(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Boolean mask (F,) of faces whose three vertex positions are all finite."""
    finite_vertex = np.all(np.isfinite(positions), axis=1)
    return np.all(finite_vertex[faces], axis=1) if len(faces) else np.zeros(0, dtype=bool)


def check_coordinates(source: str, positions: np.ndarray) -> None:
    """MeshError unless every finite coordinate is within ±MAX_COORDINATE and the largest
    reaches MIN_EXTENT (non-finite ones are dropped with their faces, not checked)."""
    finite = positions[np.isfinite(positions)]
    peak = float(np.abs(finite).max()) if finite.size else 0.0
    if peak > MAX_COORDINATE:
        raise MeshError(source, f"a vertex coordinate of {peak:.3g} is beyond the "
                                f"±{MAX_COORDINATE:g} limit (scale the mesh down, or use `scale`)")
    if finite.size and peak < MIN_EXTENT:
        raise MeshError(source, f"every coordinate is at most {peak:.3g} in magnitude, below "
                                f"the {MIN_EXTENT:g} that float32 carries (scale the mesh up)")


def prepare_mesh(
    mesh: Mesh, normals: str, weighting: str, crease_angle: float, source: str
) -> Mesh:
    """Resolve the scene's normal options into a mesh ready to upload.

    ``normals``: ``auto`` (the mesh's own normals if it has them, else computed),
    ``file`` (require the mesh's own normals), ``computed`` (always compute:
    weld by exact position, then split creases at ``crease_angle`` degrees with
    ``weighting`` = uniform|area|angle).

    Faces touching non-finite positions are dropped, and so are vertices no
    face uses.  The mesh's own normals are renormalised; zero or non-finite ones
    are replaced by the computed normal of that vertex (over its own faces).
    Raises MeshError naming ``source`` when no usable triangle remains or
    ``file`` normals are missing; ValueError for an unknown option value.
    """
    if normals not in NORMAL_SOURCES:
        raise ValueError(f"normals must be one of {', '.join(NORMAL_SOURCES)}, got {normals!r}")
    nrm.check_weighting(weighting)
    nrm.check_crease_angle(crease_angle)
    clean = _drop_unusable(mesh, source)
    if normals == "file" and clean.normals is None:
        raise MeshError(source, "has no vertex normals (normals: file); use auto or computed")
    if normals == "computed" or clean.normals is None:
        return _computed(clean, weighting, crease_angle)
    return _repaired(clean, weighting)


def _drop_unusable(mesh: Mesh, source: str) -> Mesh:
    """Keep faces with finite, in-range vertices; drop unreferenced vertices."""
    positions, faces = mesh.positions, mesh.faces
    if len(faces) and (faces.min() < 0 or faces.max() >= len(positions)):
        raise MeshError(source, "a face refers to a vertex that does not exist")
    check_coordinates(source, positions)
    faces = faces[usable_faces(positions, faces)]
    if not _any_area(positions, faces):
        raise MeshError(source, f"has no non-degenerate triangles (all {len(faces)} with finite "
                                f"corners have zero area)")
    # a vertex's new index is its rank among the used ones (np.unique's inverse, in O(n))
    used = np.zeros(len(positions), dtype=bool)
    used[faces.ravel()] = True
    new_faces = (np.cumsum(used) - 1)[faces] if not used.all() else faces
    new_normals = None if mesh.normals is None else mesh.normals[used]
    return Mesh(positions[used], new_faces.reshape(-1, 3), new_normals, mesh.name, notes=mesh.notes)


def _any_area(positions: np.ndarray, faces: np.ndarray, block: int = 4096) -> bool:
    """Whether some face has a non-zero area, a block of `block` faces at a time (the first
    block nearly always answers: all faces' normals are not computed)."""
    return any(np.any(nrm.face_normals(positions, faces[k:k + block])[1] > 0)
               for k in range(0, len(faces), block))


def duplicate_and_degenerate(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, int, int]:
    """(mask of faces to keep, duplicates, degenerate): a face is a duplicate when an
    earlier face has the same three corner positions, in either winding (two copies
    fight in the depth test: specks); degenerate when two of its corners coincide.
    Faces with non-finite corners are kept here (prepare_mesh drops them)."""
    finite = usable_faces(positions, faces)
    canon = _position_ids(positions)[faces]
    corners = np.sort(canon, axis=1)
    degenerate = finite & ((corners[:, 0] == corners[:, 1]) | (corners[:, 1] == corners[:, 2]))
    keys = np.ascontiguousarray(corners).view(np.dtype((np.void, corners.itemsize * 3))).ravel()
    _, first = np.unique(keys, return_index=True)
    unique = np.zeros(len(faces), dtype=bool)
    unique[first] = True
    duplicate = finite & ~unique & ~degenerate
    keep = ~(duplicate | degenerate)
    return keep, int(duplicate.sum()), int(degenerate.sum())


def _position_ids(positions: np.ndarray) -> np.ndarray:
    """One id per distinct position (exact; -0.0 equals 0.0)."""
    p = np.ascontiguousarray(positions, dtype=np.float64) + 0.0
    keys = p.view(np.dtype((np.void, 24))).ravel()
    return np.unique(keys, return_inverse=True)[1].reshape(-1)


def _computed(mesh: Mesh, weighting: str, crease_angle: float) -> Mesh:
    positions, faces = nrm.weld(mesh.positions, mesh.faces)
    positions, faces, normals = nrm.split_creases(positions, faces, crease_angle, weighting)
    return Mesh(positions, faces, normals, mesh.name, notes=mesh.notes)


def _repaired(mesh: Mesh, weighting: str) -> Mesh:
    """Renormalise the mesh's own normals; replace zero/non-finite ones by computed ones."""
    given = mesh.normals
    with np.errstate(invalid="ignore", over="ignore"):
        length = np.linalg.norm(given, axis=1)
        good = np.isfinite(length) & (length > 0)
    fixed = np.empty_like(given)
    fixed[good] = given[good] / length[good, None]
    if not good.all():
        computed = nrm.vertex_normals(mesh.positions, mesh.faces, weighting)
        fixed[~good] = computed[~good]
    return Mesh(mesh.positions, mesh.faces, fixed, mesh.name, notes=mesh.notes)
