"""The scene contract: the dataclasses a scene is made of, their defaults and the limits on their values.

Every key has a default except an object's `mesh`. Errors name the file and
the dotted key (`light[1].cutoff`) and are raised as SceneError, which the CLI
prints as one line with exit code 2.
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from app.geometry.mesh import MAX_COORDINATE  # noqa: F401  (re-exported: the one limit)
from app.geometry.normals import CREASE_RANGE

MODES = ("flat", "gouraud", "phong")
LIGHT_TYPES = ("directional", "point", "spot")
LIGHT_SPACES = ("world", "camera")
MAX_LIGHTS = 16
# An object's up axis in its file: the object is turned so that axis points along world +Y.
UP_AXES = ("y", "z", "x", "-y", "-z", "-x")
MAX_SIZE = 16384
# Multisampling of a picture when asked for (the viewer's key, a scene's default): every
# OpenGL 3.3 driver offers 4 samples (GL_MAX_SAMPLES >= 4), llvmpipe's maximum.
DEFAULT_SAMPLES = 4
# Every coordinate, scale, direction, near and far: |x| <= MAX_COORDINATE, so float64
# products of three stay finite and eye-space values fit float32 (docs/numerics.md).
# Mesh files and built-ins are held to the same limit (defined with the mesh type).
# Colours, intensities and attenuation constants: <= MAX_INTENSITY, so the shader's
# products (Is·ks, Ia·ka, ...) summed over 16 lights stay below float32's 3.4e38.
MAX_INTENSITY = 1e18
# The narrowest camera.fov_y (degrees), the narrowest the suite checks exact (narrow views:
# docs/robustness.md). Narrower, a pixel is finer than float64 resolves directions (its
# eps, 2.2e-16, is 1e-10° across 8,000 rows), and llvmpipe draws nothing from ~1e-18°.
MIN_FOV_Y = 1e-10


@dataclass
class Camera:
    eye: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 4.0]))
    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    fov_y: float = 40.0
    near: float = 0.1
    far: float = 50.0


@dataclass
class RenderSettings:
    mode: str = "phong"
    size: tuple[int, int] = (640, 480)
    background: np.ndarray = field(default_factory=lambda: np.array([0.1, 0.1, 0.15]))
    two_sided: bool = True
    samples: int = DEFAULT_SAMPLES  # multisampled pictures; measurements ask for 0 themselves
    normal_encoding: str = "float32"  # vertex normal storage: app/geometry/normal_encoding.py


@dataclass
class Light:
    type: str = "point"
    position: np.ndarray = field(default_factory=lambda: np.array([2.0, 4.0, 4.0]))
    direction: np.ndarray = field(default_factory=lambda: np.array([-0.4, -0.8, -0.8]))
    ambient: np.ndarray = field(default_factory=lambda: np.zeros(3))
    diffuse: np.ndarray = field(default_factory=lambda: np.ones(3))
    specular: np.ndarray = field(default_factory=lambda: np.ones(3))
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    cutoff: float = 30.0
    beam_width: float = 20.0
    space: str = "world"
    enabled: bool = True


@dataclass
class Material:
    ambient: np.ndarray = field(default_factory=lambda: np.full(3, 0.2))
    diffuse: np.ndarray = field(default_factory=lambda: np.full(3, 0.8))
    specular: np.ndarray = field(default_factory=lambda: np.full(3, 0.5))
    emission: np.ndarray = field(default_factory=lambda: np.zeros(3))
    shininess: float = 32.0


@dataclass
class SceneObject:
    mesh: str
    params: dict[str, Any] = field(default_factory=dict)
    normals: str = "auto"
    weighting: str = "angle"
    crease_angle: float = CREASE_RANGE[1]  # no crease is split
    translate: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotate: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    material: Material = field(default_factory=Material)
    base_dir: Path = field(default_factory=Path.cwd)
    up: str = "y"  # one of UP_AXES

    def mesh_path(self) -> Path | None:
        """The mesh file this object loads, or None for a built-in shape."""
        from app.geometry.shapes import BUILTIN_PARAMS

        return None if self.mesh in BUILTIN_PARAMS else (self.base_dir / self.mesh)


@dataclass
class Scene:
    objects: list[SceneObject]
    lights: list[Light] = field(default_factory=list)
    camera: Camera | None = None
    render: RenderSettings = field(default_factory=RenderSettings)
    source: str = "<scene>"
    notes: list[str] = field(default_factory=list)  # one line each: what a mesh file had unused


def headlight() -> Light:
    """The light used when a scene has none: travels along the view direction."""
    return Light(type="directional", direction=np.array([0.0, 0.0, -1.0]), space="camera",
                 ambient=np.full(3, 0.1), diffuse=np.full(3, 0.9), specular=np.full(3, 0.6))
