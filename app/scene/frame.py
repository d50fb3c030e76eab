"""Per-frame CPU preparation, in float64: matrices and lights in eye space.

Both the GPU renderer (which uploads these as uniforms) and the numpy lighting
reference (which shades with them) start from the same `Frame`, so a test
compares lighting, not two different ways of placing the lights.

Eye space is in world units, except for cameras extremely close to or far from
their target (|target - eye| outside [2^-20, 2^20]): there it is world space
times a power of two, `Frame.eye_scale`, that brings that distance near 1, with
the lights' attenuation constants rescaled to match. A power of two is exact, so
the image is the same; without it a uniformly tiny (1e-20) or huge (1e20) scene
would leave float32's range on the GPU (edge cross products flush to 0 or
overflow).
"""

from dataclasses import dataclass

import numpy as np

from app.geometry.transforms import look_at, model_matrix, normal_matrix, perspective
from app.scene.contract import Camera, Light, Material, Scene, headlight

LIGHT_CODES = {"directional": 0, "point": 1, "spot": 2}

# Camera distances in [2^-EYE_SCALE_RANGE, 2^EYE_SCALE_RANGE] keep eye space in world units.
EYE_SCALE_RANGE = 20
# Eye-space distance beyond which a point or spot light is moved in along its
# direction from the eye, with c2 and c3 scaled so that f_att stays the same: the
# shaders' length(light - P) overflows float32 beyond ~1.8e19, and c2·d with it.
FAR_LIGHT = 1e18
# Lengths |v| (besides 0) at which the shaders' branch-free fast_normalize,
# v * inversesqrt(max(dot(v, v), FLOAT32_MIN_NORMAL)), is safe_normalize to float32
# rounding: dot(v, v) does not overflow (|v| < 1.8e19), and the squares of components that
# flush to 0 (each < 1.2e-38) lose less than 2^-24 of it (|v| > 6e-16); a factor 10 spare.
FAST_NORMALIZE_RANGE = (1e-14, 1e18)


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
class LightProducts:
    """What one light contributes through one material, multiplied once per frame in float64
    (the shaders read these; the numpy reference multiplies per point, as the lecture writes it)."""

    ambient: np.ndarray   # Ia·ka; 0 for a directional light (in `base_colour`)
    diffuse: np.ndarray   # Id·kd
    specular: np.ndarray  # Is·ks


def light_products(lights: list[EyeLight], material: Material
                   ) -> tuple[np.ndarray, list[LightProducts]]:
    """The colour every point starts from, ke + Σ Ia·ka over the directional lights (whose
    f_att·f_spot is 1), and each light's products, in the order of `lights`."""
    base = np.asarray(material.emission, dtype=np.float64).copy()
    ka, kd, ks = (np.asarray(c, dtype=np.float64) for c in
                  (material.ambient, material.diffuse, material.specular))
    products = []
    for light in lights:
        ambient = np.asarray(light.ambient, dtype=np.float64) * ka
        if light.type == "directional":
            base, ambient = base + ambient, np.zeros(3)
        products.append(LightProducts(ambient=ambient,
                                      diffuse=np.asarray(light.diffuse, dtype=np.float64) * kd,
                                      specular=np.asarray(light.specular, dtype=np.float64) * ks))
    return base, products


@dataclass
class ObjectFrame:
    model: np.ndarray
    model_view: np.ndarray
    mvp: np.ndarray
    normal_matrix: np.ndarray
    mirrored: bool         # det < 0: window-space winding flips, so front face is CW
    # the normal matrix's smallest singular value (its largest entry is 1): it maps a unit
    # normal to a length in [normal_floor, 3], and to 0 only where normal_floor is 0
    normal_floor: float = 0.0


@dataclass
class Frame:
    view: np.ndarray
    projection: np.ndarray
    lights: list[EyeLight]
    objects: list[ObjectFrame]
    eye_scale: float = 1.0  # eye-space units per world unit (a power of two; see the module doc)
    # |P| of every eye-space point inside the view frustum lies in this range (near, and the
    # far plane's corners); a fragment's P is such a point
    view_range: tuple[float, float] = (0.0, float("inf"))


def _unit(v: np.ndarray) -> np.ndarray:
    """v / |v|, scaled by its largest component first (no overflow or underflow); 0 stays 0."""
    peak = np.abs(v).max()
    if not peak > 0:
        return v
    u = v / peak
    return u / np.linalg.norm(u)


def eye_scale(camera: Camera) -> float:
    """1, or the power of two that brings |target - eye| into [0.71, 1.41] when it is extreme."""
    distance = _norm(camera.target - camera.eye)
    if 2.0 ** -EYE_SCALE_RANGE <= distance <= 2.0 ** EYE_SCALE_RANGE or not distance > 0:
        return 1.0
    return float(2.0 ** -round(np.log2(distance)))


def _norm(v: np.ndarray) -> float:
    """|v| without overflow or underflow in the squares (scaled by a power of two first)."""
    peak = float(np.abs(v).max())
    if not (peak > 0 and np.isfinite(peak)):
        return peak
    e = int(np.frexp(peak)[1])
    return float(np.ldexp(np.linalg.norm(np.ldexp(v, -e)), e))


def light_to_eye(light: Light, view: np.ndarray, scale: float = 1.0) -> EyeLight:
    """Transform one light's position and direction to eye space (CPU, float64).

    `view` already includes `scale` (eye units per world unit); camera-space
    positions are in world units and are scaled here, and c2, c3 with them.
    """
    if light.space == "camera":
        m = np.diag([scale, scale, scale, 1.0])
    else:
        m = view
    pos = (m @ np.append(light.position, 1.0))[:3]
    direction = _unit(m[:3, :3] @ light.direction)
    c = np.asarray(light.attenuation, dtype=np.float64)
    with np.errstate(over="ignore", under="ignore"):  # c3 / k² may leave float64: 0 or inf is right
        c = np.array([c[0], c[1] / scale, c[2] / scale / scale])
    pos, c = _move_in_far_light(pos, c)  # (a directional light's position is unused, but uploaded)
    return EyeLight(
        type=light.type, position=pos, direction=direction,
        ambient=light.ambient, diffuse=light.diffuse, specular=light.specular,
        attenuation=c,
        cutoff=float(np.radians(light.cutoff)), beam_width=float(np.radians(light.beam_width)),
    )


def _move_in_far_light(pos: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A light farther than FAR_LIGHT moved in to FAR_LIGHT along the same direction from the
    eye, c2 and c3 scaled so c1 + c2·d + c3·d² is unchanged at that distance; L moves by
    about |P| / FAR_LIGHT radians."""
    distance = _norm(pos)
    if not distance > FAR_LIGHT:
        return pos, c
    ratio = distance / FAR_LIGHT
    with np.errstate(over="ignore"):
        return pos / ratio, np.array([c[0], c[1] * ratio, c[2] * ratio * ratio])


def scene_lights(scene: Scene) -> list[Light]:
    """The lights that shine: the enabled ones, or the headlight if the scene has none."""
    if not scene.lights:
        return [headlight()]
    return [light for light in scene.lights if light.enabled]


def frame_camera(bounds_min: np.ndarray, bounds_max: np.ndarray) -> Camera:
    """A camera (the contract's field of view and up) that frames a world-space bounding box,
    looking down -z from slightly above."""
    camera = Camera()
    centre = (bounds_min + bounds_max) / 2
    radius = _norm(bounds_max - bounds_min) / 2  # scaled: a 1e-300 box must not square to 0
    if not radius > 0:  # a point (every axis scaled by 0): any distance the eye can stand off by
        radius = max(1e-6, 1e-12 * float(np.abs(centre).max()))
    distance = radius / np.sin(np.radians(camera.fov_y) / 2) * 1.1
    camera.target = centre
    camera.eye = centre + _unit(np.array([0.0, 0.35, 1.0])) * distance
    camera.near, camera.far = max(distance - radius * 1.5, distance * 1e-3), distance + radius * 1.5
    return camera


def prepare_frame(scene: Scene, camera: Camera, aspect: float) -> Frame:
    """Everything the renderer and the reference need for one frame."""
    k = eye_scale(camera)
    view = np.diag([k, k, k, 1.0]) @ look_at(camera.eye, camera.target, camera.up)
    proj = perspective(camera.fov_y, aspect, camera.near * k, camera.far * k)
    objects = []
    for obj in scene.objects:
        model = model_matrix(obj.translate, obj.rotate, obj.scale)
        mv = view @ model
        # view and rotation keep handedness, so the scale alone decides mirroring; an axis
        # scaled by 0 counts as positive, which keeps the sign defined for singular scales
        sign = -1 if np.count_nonzero(np.asarray(obj.scale) < 0) % 2 else 1
        nm = normal_matrix(mv, sign)
        objects.append(ObjectFrame(model=model, model_view=mv, mvp=proj @ mv, normal_matrix=nm,
                                   mirrored=sign < 0, normal_floor=_smallest_singular_value(nm)))
    lights = [light_to_eye(light, view, k) for light in scene_lights(scene)]
    return Frame(view=view, projection=proj, lights=lights, objects=objects, eye_scale=k,
                 view_range=_view_range(camera, aspect, k))


def _smallest_singular_value(m: np.ndarray) -> float:
    """σ_min of a 3x3 float64 matrix (0 for a singular or non-finite one)."""
    if not np.isfinite(m).all():
        return 0.0
    return float(np.linalg.svd(m, compute_uv=False)[-1])


def _view_range(camera: Camera, aspect: float, k: float) -> tuple[float, float]:
    """The least and greatest |P| over the eye-space view frustum: near, and the distance of
    the far plane's corners (both in eye units, k per world unit)."""
    t = np.tan(np.radians(camera.fov_y) / 2)
    corner = np.sqrt(1.0 + t * t * (1.0 + aspect * aspect))
    return float(camera.near * k), float(camera.far * k * corner)
