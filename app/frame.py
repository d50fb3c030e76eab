"""Per-frame CPU preparation, in float64: matrices and lights in eye space.

Both the GPU renderer (which uploads these as uniforms) and the numpy lighting
reference (which shades with them) start from the same `Frame`, so a test
compares lighting, not two different ways of placing the lights.
"""

from dataclasses import dataclass

import numpy as np

from app.scene import Camera, Light, Scene, headlight
from app.transforms import look_at, model_matrix, normal_matrix, perspective

LIGHT_CODES = {"directional": 0, "point": 1, "spot": 2}


@dataclass
class EyeLight:
    """A light as the lighting equation sees it: eye space, angles in radians."""

    type: str
    position: np.ndarray   # eye space (point, spot)
    direction: np.ndarray  # eye space, unit: where a directional light travels / a spot's axis
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    attenuation: np.ndarray
    cutoff: float          # radians
    beam_width: float      # radians

    @property
    def code(self) -> int:
        return LIGHT_CODES[self.type]


@dataclass
class ObjectFrame:
    model: np.ndarray
    model_view: np.ndarray
    mvp: np.ndarray
    normal_matrix: np.ndarray
    mirrored: bool         # det < 0: window-space winding flips, so front face is CW


@dataclass
class Frame:
    view: np.ndarray
    projection: np.ndarray
    lights: list[EyeLight]
    objects: list[ObjectFrame]


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def light_to_eye(light: Light, view: np.ndarray) -> EyeLight:
    """Transform one light's position and direction to eye space (CPU, float64)."""
    if light.space == "camera":
        m = np.eye(4)
    else:
        m = view
    pos = (m @ np.append(light.position, 1.0))[:3]
    direction = _unit(m[:3, :3] @ light.direction)
    return EyeLight(
        type=light.type, position=pos, direction=direction,
        ambient=light.ambient, diffuse=light.diffuse, specular=light.specular,
        attenuation=light.attenuation,
        cutoff=float(np.radians(light.cutoff)), beam_width=float(np.radians(light.beam_width)),
    )


def scene_lights(scene: Scene) -> list[Light]:
    """The lights that shine: the enabled ones, or the headlight if the scene has none."""
    if not scene.lights:
        return [headlight()]
    return [light for light in scene.lights if light.enabled]


def frame_camera(bounds_min: np.ndarray, bounds_max: np.ndarray, fov_y: float = 40.0) -> Camera:
    """A camera that frames a world-space bounding box, looking down -z from slightly above."""
    centre = (bounds_min + bounds_max) / 2
    radius = max(float(np.linalg.norm(bounds_max - bounds_min)) / 2, 1e-6)
    distance = radius / np.sin(np.radians(fov_y) / 2) * 1.1
    direction = _unit(np.array([0.0, 0.35, 1.0]))
    eye = centre + direction * distance
    return Camera(eye=eye, target=centre, up=np.array([0.0, 1.0, 0.0]), fov_y=fov_y,
                  near=max(distance - radius * 1.5, distance * 1e-3), far=distance + radius * 1.5)


def prepare_frame(scene: Scene, camera: Camera, aspect: float) -> Frame:
    """Everything the renderer and the reference need for one frame."""
    view = look_at(camera.eye, camera.target, camera.up)
    proj = perspective(camera.fov_y, aspect, camera.near, camera.far)
    objects = []
    for obj in scene.objects:
        model = model_matrix(obj.translate, obj.rotate, obj.scale)
        mv = view @ model
        objects.append(ObjectFrame(model=model, model_view=mv, mvp=proj @ mv,
                                   normal_matrix=normal_matrix(mv),
                                   mirrored=bool(np.linalg.det(mv[:3, :3]) < 0)))
    lights = [light_to_eye(light, view) for light in scene_lights(scene)]
    return Frame(view=view, projection=proj, lights=lights, objects=objects)
