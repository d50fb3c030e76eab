"""Where the viewer's scene comes from: a TOML scene, or a mesh file shown on its own."""

from pathlib import Path

import numpy as np

from app.errors import ShadelabError
from app.resources import default_scene_path
from app.scene.contract import Camera, Scene, SceneObject
from app.scene.parse import load_scene


class SceneSource:
    """A scene file or a mesh file (with a headlight and a framed camera)."""

    def __init__(self, path: Path | None) -> None:
        self.path = Path(path) if path is not None else default_scene_path()
        self.kind = "scene" if self.path.suffix.lower() == ".toml" else "mesh"

    def load(self) -> Scene:
        if self.kind == "scene":
            return load_scene(self.path)
        if not self.path.is_file():
            raise ShadelabError(f"{self.path}: no such mesh file")
        obj = SceneObject(mesh=str(self.path.resolve()), base_dir=self.path.resolve().parent)
        return Scene(objects=[obj], source=str(self.path))  # headlight, framed camera

    def files(self, scene: Scene | None) -> list[Path]:
        """The files whose change means a reload: the source and the meshes it loads."""
        meshes = [o.mesh_path() for o in scene.objects] if scene else []
        return [self.path, *[p.resolve() for p in meshes if p is not None and p != self.path]]


def same_camera(a: Camera | None, b: Camera | None) -> bool:
    """Whether a reloaded scene kept its camera (then the user's orbit is kept too)."""
    if a is None or b is None:
        return a is b
    return all(np.allclose(getattr(a, f), getattr(b, f))
               for f in ("eye", "target", "up", "fov_y", "near", "far"))
