"""Interactive edits of the loaded scene: crease splitting, shininess, lights.

They change the Scene dataclasses in place: the renderer reads materials and
lights every frame, so only crease changes need the meshes rebuilt.
"""

import math
from dataclasses import dataclass

import numpy as np

from app.geometry.mesh_io import load_mesh_file
from app.geometry.normals import NO_SPLIT
from app.scene.contract import Light, Scene, SceneObject
from app.viewer.camera import MIN_POLAR, rotate, unit

SHININESS_STEP = 2 ** 0.25   # four presses double or halve the exponent
SHININESS_RANGE = (1.0, 4096.0)
LIGHT_STEP = math.radians(5.0)
DEFAULT_CREASE = 30.0
WORLD_UP = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class ObjectNormals:
    """An object's own normal options, restored when the crease override is off, and
    whether they compute its normals (asked to, or `auto` on a file that has none)."""

    normals: str
    crease_angle: float
    computed: bool = False


def scene_normals(scene: Scene) -> list[ObjectNormals]:
    """Each object's own options; a mesh file's normals are looked up in its (cached) parse."""
    return [ObjectNormals(o.normals, o.crease_angle, _computes(o)) for o in scene.objects]


def _computes(obj: SceneObject) -> bool:
    if obj.normals != "auto":
        return obj.normals == "computed"
    path = obj.mesh_path()  # a built-in has analytic normals
    return path is not None and load_mesh_file(path).normals is None


def apply_crease(scene: Scene, own: list[ObjectNormals], crease: bool | None,
                 angle: float) -> None:
    """None: the scene's own options. True: computed normals split at `angle`.
    False: computed normals, never split (180 degrees: everything smooth)."""
    for obj, original in zip(scene.objects, own, strict=True):
        if crease is None:
            obj.normals, obj.crease_angle = original.normals, original.crease_angle
        else:
            obj.normals = "computed"
            obj.crease_angle = float(angle) if crease else NO_SPLIT


def initial_crease_angle(scene: Scene) -> float:
    """The sharpest angle a scene asks for, else DEFAULT_CREASE."""
    angles = [o.crease_angle for o in scene.objects if o.crease_angle < NO_SPLIT]
    return min(angles) if angles else DEFAULT_CREASE


def change_shininess(scene: Scene, steps: int) -> None:
    """Multiply every material's exponent by SHININESS_STEP**steps, within SHININESS_RANGE."""
    lo, hi = SHININESS_RANGE
    for obj in scene.objects:
        n = max(obj.material.shininess, lo) * SHININESS_STEP ** steps
        obj.material.shininess = float(min(max(n, lo), hi))


def move_light(light: Light, pivot: np.ndarray, axis: str, steps: int) -> None:
    """Swing a light around `pivot`: 'yaw' about the up axis, 'pitch' up or down.

    Position and direction turn together, so a spot keeps pointing at what it
    lit; pitch stops short of straight up or down (the yaw axis).
    """
    offset = light.position - pivot
    if axis == "yaw":
        rot_axis, angle = WORLD_UP, LIGHT_STEP * steps
    else:
        rot_axis = unit(np.cross(offset if light.type != "directional" else -light.direction,
                                  WORLD_UP))
        if not np.any(rot_axis):
            rot_axis = np.array([1.0, 0.0, 0.0])
        angle = _clamped_pitch(offset if light.type != "directional" else -light.direction,
                               LIGHT_STEP * steps)
    light.position = pivot + rotate(offset, rot_axis, angle)
    light.direction = rotate(light.direction, rot_axis, angle)


def _clamped_pitch(v: np.ndarray, angle: float) -> float:
    """Limit a pitch so the vector's angle from WORLD_UP stays in [MIN_POLAR, pi - MIN_POLAR]."""
    polar = math.acos(float(np.clip(np.dot(unit(v), WORLD_UP), -1.0, 1.0)))
    wanted = min(max(polar - angle, MIN_POLAR), math.pi - MIN_POLAR)
    return polar - wanted
