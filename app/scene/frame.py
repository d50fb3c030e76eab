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
# Framing (framing_camera): the share of each half of the image left empty around the
# scene, so it never touches the border; seen from the front (+Z) and a little above, so
# the top shows, as in a product shot.
FRAME_RIM = 0.06
VIEW_DIRECTION = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])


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


def _radius(d: np.ndarray) -> float:
    """The largest |row| of `d`, scaled by a power of two first like `_norm`."""
    peak = float(np.abs(d).max()) if d.size else 0.0
    if not (peak > 0 and np.isfinite(peak)):
        return peak
    e = int(np.frexp(peak)[1])
    return float(np.ldexp(np.linalg.norm(np.ldexp(d, -e), axis=1).max(), e))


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


def framing_camera(points: np.ndarray, aspect: float, extent: np.ndarray | None = None
                   ) -> Camera:
    """The nearest camera looking along VIEW_DIRECTION (the contract's field of view and up)
    that has every one of `points` (world space; non-finite ones ignored) inside an image of
    this aspect ratio, FRAME_RIM from its border: the one framing of a scene without a camera,
    whether it came from a mesh file or a TOML file (docs/meshes.md#framing). Its near and
    far planes hold `extent` too (the objects' bounding boxes' corners, which the renderer's
    precision test reads: app/render/clip.py), where the eye is outside them.

    Fitting the points rather than their bounding sphere keeps a cube or a long part as large
    as it can be (a sphere would leave a box at two thirds of the frame).
    """
    camera = Camera()
    p = np.asarray(points, dtype=np.float64)
    p = p[np.isfinite(p).all(axis=1)]
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    radius = _radius(p - centre)  # scaled: a 1e-300 object must not square to 0
    if not radius > 0:  # a point (every axis scaled by 0): any distance the eye can stand off by
        radius = max(1e-6, 1e-12 * float(np.abs(centre).max()))
    right = _unit(np.cross(-VIEW_DIRECTION, camera.up))
    basis = np.stack([right, np.cross(right, -VIEW_DIRECTION), VIEW_DIRECTION])
    tan = np.tan(np.radians(camera.fov_y) / 2) * np.array([aspect, 1.0]) * (1 - FRAME_RIM)
    for _ in range(3):  # fit, then move the target to the middle of the projected extent
        x, y, z = ((p - centre) @ basis.T).T
        # point i is inside when |x_i| <= (D - z_i) tan_x, and the same for y; and before the eye
        distance = float(max((z + np.abs(x) / tan[0]).max(), (z + np.abs(y) / tan[1]).max(),
                             z.max() + 0.1 * radius))
        seen = np.stack([x, y], axis=1) / (distance - z)[:, None]  # tangents of the view angles
        centre = centre + (seen.max(axis=0) + seen.min(axis=0)) / 2 * distance @ basis[:2]
    camera.target = centre
    camera.eye = centre + VIEW_DIRECTION * distance
    depth = distance - z  # of the points, along the view
    if extent is not None:
        e = np.asarray(extent, dtype=np.float64)
        e = e[np.isfinite(e).all(axis=1)]
        boxed = distance - (e - centre) @ VIEW_DIRECTION
        depth = np.concatenate([depth, boxed]) if len(boxed) and boxed.min() > 0 else depth
    camera.near, camera.far = float(depth.min()) * 0.9, float(depth.max()) * 1.1
    return camera


def world_points(scene: Scene, positions: list[np.ndarray]) -> np.ndarray:
    """Every object's mesh vertices (`positions`, in object order) in world space."""
    parts = [np.asarray(p, dtype=np.float64) @ model[:3, :3].T + model[:3, 3]
             for p, model in zip(positions, _models(scene), strict=True)]
    return np.concatenate(parts) if parts else np.zeros((1, 3))


def box_corners(scene: Scene, positions: list[np.ndarray]) -> np.ndarray:
    """The 8 corners of each object's object-space bounding box, in world space."""
    boxes = []
    for p in positions:
        p = np.asarray(p, dtype=np.float64)
        p = p[np.isfinite(p).all(axis=1)]
        lo, hi = (p.min(axis=0), p.max(axis=0)) if len(p) else (np.zeros(3), np.zeros(3))
        boxes.append(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                               for z in (lo[2], hi[2])]))
    return world_points(scene, boxes)


def _models(scene: Scene) -> list[np.ndarray]:
    return [model_matrix(o.translate, o.rotate, o.scale) for o in scene.objects]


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
