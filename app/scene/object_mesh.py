"""The CPU mesh of a scene object: built-in shape or file, turned to its up axis, with its
normals resolved."""

from collections.abc import Iterable

import numpy as np

from app.errors import MeshError, SceneError
from app.geometry.mesh import Mesh, prepare_mesh
from app.geometry.mesh_io import load_mesh_file
from app.geometry.shapes import make_shape
from app.scene.contract import Scene, SceneObject

# Rotations (det +1, so faces keep their winding) taking each up axis to +Y; a Z-up
# model's front (-Y, as in Blender) then faces +Z, towards the default camera.
UP_ROTATIONS = {
    "y": np.eye(3),
    "z": np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]]),
    "x": np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]]),
    "-y": np.diag([1, -1, -1]),
    "-z": np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "-x": np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]]),
}


def reoriented(mesh: Mesh, up: str) -> Mesh:
    """`mesh` turned so that its `up` axis points along +Y (exact: signed axis swaps)."""
    if up == "y":
        return mesh
    r = UP_ROTATIONS[up].astype(np.float64)
    normals = None if mesh.normals is None else mesh.normals @ r.T
    return Mesh(mesh.positions @ r.T, mesh.faces, normals, mesh.name, mesh.unused, mesh.notes)


def object_mesh(obj: SceneObject, source: str, key: str) -> Mesh:
    """Load or build `obj`'s mesh and give it vertex normals per its options."""
    path = obj.mesh_path()
    try:
        raw = make_shape(obj.mesh, obj.params) if path is None else load_mesh_file(path)
    except ValueError as exc:
        raise SceneError(source, key, str(exc)) from None
    # a built-in's errors (a radius beyond the coordinate limit) name the scene's key
    name = f"{source}: {key.removesuffix('.mesh')} ({obj.mesh})" if path is None else str(path)
    try:
        return prepare_mesh(reoriented(raw, obj.up), obj.normals, obj.weighting, obj.crease_angle,
                            name)
    except ValueError as exc:
        raise MeshError(name, str(exc)) from None


def scene_notes(scene: Scene, meshes: Iterable[Mesh] | None = None) -> list[str]:
    """The notes of loading `scene`, each once: its own (a mesh-as-scene's) and those of its
    meshes (`meshes`, as built; else each mesh file's, from the parse cache)."""
    if meshes is None:
        paths = [p for p in (obj.mesh_path() for obj in scene.objects) if p is not None]
        meshes = [load_mesh_file(p) for p in dict.fromkeys(paths)]
    return list(dict.fromkeys([*scene.notes, *(n for m in meshes for n in m.notes)]))
