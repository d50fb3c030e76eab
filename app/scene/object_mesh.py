"""The CPU mesh of a scene object: built-in shape or file, with its normals resolved."""

from app.errors import MeshError, SceneError
from app.geometry.mesh import Mesh, prepare_mesh
from app.geometry.mesh_io import load_mesh_file
from app.geometry.shapes import make_shape
from app.scene.contract import SceneObject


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
        return prepare_mesh(raw, obj.normals, obj.weighting, obj.crease_angle, name)
    except ValueError as exc:
        raise MeshError(name, str(exc)) from None
