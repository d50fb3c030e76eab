"""Orbit, pan and zoom on the renderer's Camera (eye, target, up), in float64.

The viewer passes `orbit.camera` to every draw (app/render/request.py), so these
functions only
change that dataclass. Angles are per pixel of mouse motion in window
(screen) coordinates, so a drag feels the same on HiDPI screens.
"""

import copy
import math

import numpy as np

from app.scene.contract import Camera

ORBIT_RADIANS_PER_PIXEL = 0.01
ZOOM_PER_STEP = 0.9          # one scroll notch brings the eye 10% closer
MIN_POLAR = math.radians(1.0)  # never orbit exactly onto the up axis (look_at degenerates)
MIN_DISTANCE_FRACTION = 1e-3   # of the home distance: zooming stops before the target
MAX_STEPS = 1000.0             # notches one scroll event counts at most (the bounds hold anyway)
MIN_SCENE_SHARE = 0.1          # of the view's half height: the scene's smallest radius on screen


def unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation of v about a unit axis."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * np.dot(axis, v) * (1 - c)


class OrbitCamera:
    """Mouse-driven camera around a target; remembers the home camera for reset."""

    def __init__(self, camera: Camera, points: np.ndarray | None = None) -> None:
        """`points` (world, the scene's outline) bound how far zooming out goes."""
        self.home = copy.deepcopy(camera)
        self.camera = camera
        self.sphere = bounding_sphere(points)

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.camera.eye - self.camera.target))

    def reset(self) -> Camera:
        """Back to the camera the viewer started with (a fresh copy, which it returns)."""
        self.camera = copy.deepcopy(self.home)
        return self.camera

    def orbit(self, dx: float, dy: float) -> None:
        """Turn the eye around the target: dx about `up`, dy towards or away from it."""
        cam = self.camera
        up = unit(cam.up)
        offset = cam.eye - cam.target
        offset = rotate(offset, up, -dx * ORBIT_RADIANS_PER_PIXEL)
        polar = math.acos(float(np.clip(np.dot(unit(offset), up), -1.0, 1.0)))
        wanted = polar - dy * ORBIT_RADIANS_PER_PIXEL
        wanted = min(max(wanted, MIN_POLAR), math.pi - MIN_POLAR)
        right = unit(np.cross(up, offset))
        if np.linalg.norm(right) > 0:
            offset = rotate(offset, right, wanted - polar)
        cam.eye = cam.target + offset

    def pan(self, dx: float, dy: float, window_height: float) -> None:
        """Slide eye and target so the point under the cursor follows it (at target depth)."""
        if window_height <= 0:
            return
        cam = self.camera
        forward = unit(cam.target - cam.eye)
        right = unit(np.cross(forward, cam.up))
        true_up = np.cross(right, forward)
        scale = 2 * self.distance * math.tan(math.radians(cam.fov_y) / 2) / window_height
        shift = (-dx * right + dy * true_up) * scale
        cam.eye = cam.eye + shift
        cam.target = cam.target + shift

    def zoom(self, steps: float) -> None:
        """Scale the eye's distance; near and far follow so the scene is not clipped."""
        cam, home = self.camera, self.home
        home_distance = float(np.linalg.norm(home.eye - home.target))
        steps = min(max(float(steps), -MAX_STEPS), MAX_STEPS)  # 0.9 ** -7000 overflows
        distance = self.distance * ZOOM_PER_STEP ** steps
        distance = min(max(distance, home_distance * MIN_DISTANCE_FRACTION),
                       max(self._farthest(), self.distance, home_distance))
        cam.eye = cam.target + unit(cam.eye - cam.target) * distance
        ratio = distance / home_distance if home_distance > 0 else 1.0
        cam.near = home.near * min(1.0, ratio)   # closer: a nearer near plane
        cam.far = home.far * max(1.0, ratio)     # farther: a farther far plane

    def _farthest(self) -> float:
        """The eye-to-target distance beyond which the scene's bounding sphere would span
        less than MIN_SCENE_SHARE of the view (the eye within that reach of its centre)."""
        if self.sphere is None:
            return math.inf
        centre, radius = self.sphere
        reach = radius / (MIN_SCENE_SHARE * math.tan(math.radians(self.camera.fov_y) / 2))
        return reach - float(np.linalg.norm(self.camera.target - centre))


def bounding_sphere(points: np.ndarray | None) -> tuple[np.ndarray, float] | None:
    """The centre of `points`' bounding box and the radius that holds them; None when
    there are none (or they have no extent)."""
    if points is None or not len(points):
        return None
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    radius = float(np.linalg.norm(p - centre, axis=1).max())
    return (centre, radius) if radius > 0 and math.isfinite(radius) else None
