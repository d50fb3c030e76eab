"""Where the viewer's scene comes from: a TOML scene, or a mesh file shown on its own."""

from pathlib import Path

import numpy as np

from app.resources import default_scene_path
from app.scene.contract import Camera, Scene
from app.scene.parse import load_scene_or_mesh


class SceneSource:
    """A scene file or a mesh file (framed, with a key and a fill light)."""

    def __init__(self, path: Path | None, up: str | None = None) -> None:
        self.path = Path(path) if path is not None else default_scene_path()
        self.up = up  # a mesh's up axis (--up); a scene file sets its own
        self.kind = "scene" if self.path.suffix.lower() == ".toml" else "mesh"

    def load(self) -> Scene:
        # a mesh gets its default scene (scene/from_mesh.py); a scene file sets its own up
        return load_scene_or_mesh(self.path, self.up if self.kind == "mesh" else None)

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
