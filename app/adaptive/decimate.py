"""Quadric decimation of mesh files, cached on disk per (file content, face ratio).

fast-simplification (the decimator trimesh itself wraps) collapses edges by
quadric error. The result is written, atomically, as a binary PLY without
normals, so loading it through the scene's usual path recomputes vertex
normals with the object's weighting and crease angle. The cache lives in
$SHADELAB_CACHE, else $XDG_CACHE_HOME/shadelab, else ~/.cache/shadelab.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from app.errors import MeshError, ShadelabError
from app.files import MESH_LIMIT, read_input
from app.geometry.mesh import usable_faces
from app.geometry.mesh_io import load_mesh_file
from app.geometry.normals import weld
from app.outputs import write_atomic

CACHE_ENV = "SHADELAB_CACHE"


def cache_dir() -> Path:
    """Where decimated meshes are kept (created on first write)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "shadelab"


def content_hash(path: Path) -> str:
    """SHA-256 of the file's bytes: an edited file is a new cache key, a renamed one is not."""
    return hashlib.sha256(read_input(path, MESH_LIMIT, "mesh file")).hexdigest()


def cached_path(path: Path, ratio: float) -> Path:
    """The cache file of `path` decimated to `ratio` of its faces."""
    return cache_dir() / "lod" / f"{content_hash(path)[:40]}-{ratio:.4f}.ply"


def decimated(path: Path, ratio: float) -> Path:
    """The cached decimation of `path` to about `ratio` of its faces, made on a miss."""
    target = cached_path(path, ratio)
    if target.is_file():
        return target
    positions, faces = _simplify(path, ratio)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ShadelabError(f"{target.parent}: cannot create the LOD cache: "
                            f"{exc.strerror or exc}") from None
    data = _ply(positions, faces)
    try:
        write_atomic(target, lambda f: f.write(data))
    except ShadelabError:
        if not target.is_file():  # another process writing the same key wins the race
            raise
    return target


def _simplify(path: Path, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    import fast_simplification

    mesh = load_mesh_file(path)
    keep = usable_faces(mesh.positions, mesh.faces)
    # welded first: a triangle soup (STL) has no shared edges to collapse
    positions, faces = weld(mesh.positions, mesh.faces[keep])
    points, triangles = fast_simplification.simplify(positions, faces, target_reduction=1.0 - ratio)
    if len(triangles) == 0:
        raise MeshError(str(path), f"decimation to {ratio:g} of the faces left no triangle")
    return np.asarray(points, np.float64), np.asarray(triangles, np.int64)


def _ply(positions: np.ndarray, faces: np.ndarray) -> bytes:
    import trimesh

    mesh = trimesh.Trimesh(vertices=positions, faces=faces, process=False)
    return trimesh.exchange.ply.export_ply(mesh, vertex_normal=False, include_attributes=False)
