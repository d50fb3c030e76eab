"""The analytic reference renderer: float64 ray casting of exact shapes.

It is the ground truth Phong shading converges to as tessellation grows: every
pixel is lit at the exact surface point with the exact normal, through the
same `prepare_frame` matrices and eye-space lights the GPU renderer uploads,
and with the one numpy copy of the lighting equation (`app.reference.lighting.shade`).

Conventions, as the GPU rasterises: one ray through each pixel centre
(x + 0.5, y + 0.5), row 0 at the top, no multisampling; a hit counts only
between the near and far planes (the GPU clips there too); two-sided lighting
lights a surface seen from inside with -N.

Shapes: the unit sphere (``sphere``, ``icosphere``) under any model matrix, so
non-uniformly scaled ellipsoids too, and the ``torus``. Rays are cast in eye
space (the eye is the origin, where `shade` wants points) and intersected in
each object's own space through the inverse model-view.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.geometry.shapes import BUILTIN_PARAMS, analytic_normals
from app.reference.lighting import shade, to_8bit
from app.scene.contract import Scene
from app.scene.frame import Frame, prepare_frame

ANALYTIC_SHAPES = ("sphere", "icosphere", "torus")

# Tori are solved a block of pixels at a time: the 4x4 companion matrices
# of a whole 4K frame would need gigabytes.
_TORUS_BLOCK = 1 << 18


@dataclass
class Reference:
    """A ray-cast image and what each pixel was lit with (row 0 at the top)."""

    color: np.ndarray      # (H, W, 3) uint8, background where nothing is hit
    colour: np.ndarray     # (H, W, 3) float64 from shade(), before 8-bit rounding
    position: np.ndarray   # (H, W, 3) eye-space hit point, 0 where not covered
    normal: np.ndarray     # (H, W, 3) unit normal used (after the two-sided flip)
    covered: np.ndarray    # (H, W) bool


def pixel_rays(projection: np.ndarray, size: tuple[int, int],
               rows: slice | None = None) -> np.ndarray:
    """Eye-space ray directions (H, W, 3) through pixel centres, scaled to end on the near plane;
    with `rows` (image rows from the top) only those, each as in the whole image.

    A point on the ray is t * q; t = 1 is the near plane and t = far/near the far
    plane, for any perspective projection (inverted, not re-derived). The product
    with the inverse is written out term by term: a matmul's summation order may
    change with the array's shape, and a band must equal those rows of the image.
    """
    width, height = size
    x = (np.arange(width) + 0.5) / width * 2.0 - 1.0
    y = 1.0 - (np.arange(height)[rows if rows is not None else slice(None)] + 0.5) / height * 2.0
    inv = np.linalg.inv(projection)
    terms = (x[None, :, None] * inv[:, 0], y[:, None, None] * inv[:, 1], -inv[:, 2], inv[:, 3])
    eye = ((terms[0] + terms[1]) + terms[2]) + terms[3]  # row 0 is the top
    return eye[..., :3] / eye[..., 3:]


def warm_up() -> None:
    """Pay numpy's first-call cost of the linear algebra the caster uses now, so that the
    first band of a reference does not (docs/adaptive.md)."""
    np.linalg.inv(np.eye(4))
    np.linalg.eigvals(np.eye(4)[None])


def clip_range(projection: np.ndarray) -> tuple[float, float]:
    """The ray parameters (1, far/near) of the near and far planes, read from the matrix."""
    a, b = projection[2, 2], projection[2, 3]
    near, far = b / (a - 1.0), b / (a + 1.0)
    return 1.0, far / near


def sphere_hits(origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Both ray parameters (N, 2), sorted, where o + t d meets the unit sphere; inf if it misses."""
    a = np.einsum("ij,ij->i", direction, direction)
    b = 2.0 * direction @ origin
    c = origin @ origin - 1.0
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    # the cancellation-free form of the quadratic formula
    q = -0.5 * (b + np.copysign(root, b))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.stack([q / a, c / q], axis=1)
    t[~np.isfinite(t)] = np.inf
    t[disc < 0] = np.inf
    return np.sort(t, axis=1)


def torus_hits(origin: np.ndarray, direction: np.ndarray, major: float,
               minor: float) -> np.ndarray:
    """Real ray parameters (N, 4), sorted, where o + t d meets the torus about y; inf elsewhere.

    The quartic is solved for all rays at once as the eigenvalues of companion
    matrices, then each real root is polished by Newton steps in float64.
    """
    out = np.full((len(direction), 4), np.inf)
    for start in range(0, len(direction), _TORUS_BLOCK):
        block = slice(start, start + _TORUS_BLOCK)
        out[block] = _torus_block(origin, direction[block], major, minor)
    return out


def _torus_block(origin: np.ndarray, direction: np.ndarray, major: float,
                 minor: float) -> np.ndarray:
    length = np.linalg.norm(direction, axis=1)
    d = direction / length[:, None]
    # Start each ray where it enters the bounding sphere, so the quartic's
    # variable stays of the torus's size and its coefficients well scaled.
    entry = sphere_hits(origin / (major + minor), d)[:, 0] * (major + minor)
    hit_bound = np.isfinite(entry)
    s0 = np.maximum(np.where(hit_bound, entry, 0.0), 0.0)
    o = origin + s0[:, None] * d
    coeffs = _torus_quartic(o, d, major, minor)
    roots = np.full((len(d), 4), np.inf)
    roots[hit_bound] = _real_roots(coeffs[hit_bound], scale=major + minor)
    return np.sort((roots + s0[:, None]) / length[:, None], axis=1)


def _torus_quartic(o: np.ndarray, d: np.ndarray, major: float, minor: float) -> np.ndarray:
    """Coefficients (N, 5), highest first, of (|p|² + R² - r²)² - 4R²(x² + z²) along p = o + s d."""
    g = np.einsum("ij,ij->i", o, o) + major**2 - minor**2
    k = np.einsum("ij,ij->i", o, d)
    four_r2 = 4.0 * major**2
    dd_xz = d[:, 0] ** 2 + d[:, 2] ** 2
    od_xz = o[:, 0] * d[:, 0] + o[:, 2] * d[:, 2]
    oo_xz = o[:, 0] ** 2 + o[:, 2] ** 2
    return np.stack([np.ones_like(g), 4.0 * k, 4.0 * k * k + 2.0 * g - four_r2 * dd_xz,
                     4.0 * k * g - 2.0 * four_r2 * od_xz, g * g - four_r2 * oo_xz], axis=1)


def _real_roots(coeffs: np.ndarray, scale: float, newton_steps: int = 3) -> np.ndarray:
    """Real roots (N, 4) of monic quartics whose roots are of size `scale`; inf where complex."""
    companion = np.zeros((len(coeffs), 4, 4))
    companion[:, 0, :] = -coeffs[:, 1:]
    companion[:, [1, 2, 3], [0, 1, 2]] = 1.0
    eig = np.linalg.eigvals(companion)
    # A grazing ray's double root comes out as a complex pair with a tiny
    # imaginary part; Newton on the real part then settles it.
    real = np.where(np.abs(eig.imag) < 1e-6 * scale, eig.real, np.inf)
    for _ in range(newton_steps):
        real = _newton_step(coeffs, real)
    return real


def _newton_step(coeffs: np.ndarray, s: np.ndarray) -> np.ndarray:
    value, slope = np.zeros_like(s), np.zeros_like(s)
    with np.errstate(invalid="ignore", over="ignore"):
        for c in coeffs.T:  # Horner for the value and its derivative together
            slope = slope * s + value
            value = value * s + c[:, None]
        step = np.where(np.abs(slope) > 1e-12, value / np.where(slope == 0, 1.0, slope), 0.0)
    return np.where(np.isfinite(s), s - step, np.inf)


def _shape_hits(name: str, params: dict) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    if name in ("sphere", "icosphere"):
        return sphere_hits
    if name == "torus":
        p = {**BUILTIN_PARAMS["torus"], **params}
        return lambda o, d: torus_hits(o, d, float(p["major_radius"]), float(p["minor_radius"]))
    raise ValueError(f"no analytic form for shape {name!r}; the reference casts "
                     f"{', '.join(ANALYTIC_SHAPES)}")


def _nearest_visible(t: np.ndarray, t_near: float, t_far: float) -> tuple[np.ndarray, np.ndarray]:
    """The smallest parameter of each row inside the clip range (inf if none), and
    whether the ray leaves the solid there.

    Rows are sorted, so roots alternate entering, leaving: the parity of the
    root's rank says which side is seen, where n · v would be rounding noise on
    grazing rays.
    """
    visible = np.where((t >= t_near) & (t <= t_far), t, np.inf)
    rank = np.argmin(visible, axis=1)
    return np.take_along_axis(visible, rank[:, None], axis=1)[:, 0], rank % 2 == 1


def raycast(scene: Scene, size: tuple[int, int], rows: slice | None = None) -> Reference:
    """Ray-cast every object of `scene` (all must be analytic shapes, and the scene must
    have a camera) at `size` = (W, H); with `rows` (a slice of image rows, from the top)
    only that band, each pixel as in the whole image (so a viewer can cast in pieces)."""
    camera = scene.camera
    if camera is None:
        raise ValueError("the reference needs a camera: give the scene one")
    width, _ = size
    frame = prepare_frame(scene, camera, width / size[1])
    rays = pixel_rays(frame.projection, size, rows)
    height = rays.shape[0]
    rays = rays.reshape(-1, 3)
    t, index, leaving = _first_hits(scene, frame, rays)
    hit = index >= 0
    position = np.zeros_like(rays)
    position[hit] = t[hit, None] * rays[hit]
    normal = _normals(scene, frame, index, position)
    if scene.render.two_sided:  # the inside of a surface is lit with -N
        normal[leaving] = -normal[leaving]
    colour = _colours(scene, frame, index, position, normal)
    shape3 = (height, width, 3)
    return Reference(color=to_8bit(colour).reshape(shape3), colour=colour.reshape(shape3),
                     position=position.reshape(shape3), normal=normal.reshape(shape3),
                     covered=(index >= 0).reshape(height, width))


def _first_hits(scene: Scene, frame: Frame,
                rays: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest visible ray parameter per pixel over all objects, which object, and
    whether that hit sees the object's inside."""
    t_near, t_far = clip_range(frame.projection)
    best = np.full(len(rays), np.inf)
    index = np.full(len(rays), -1)
    leaving = np.zeros(len(rays), dtype=bool)
    for i, (obj, of) in enumerate(zip(scene.objects, frame.objects, strict=True)):
        hits = _shape_hits(obj.mesh, obj.params)
        to_object = np.linalg.inv(of.model_view)
        origin = to_object[:3, 3]  # the eye (eye-space origin) in object space
        t, inside = _nearest_visible(hits(origin, rays @ to_object[:3, :3].T), t_near, t_far)
        closer = t < best
        best[closer], index[closer], leaving[closer] = t[closer], i, inside[closer]
    return best, index, leaving


def _normals(scene: Scene, frame: Frame, index: np.ndarray, position: np.ndarray) -> np.ndarray:
    """Exact outward eye-space unit normals at the hit points."""
    normal = np.zeros_like(position)
    for i, (obj, of) in enumerate(zip(scene.objects, frame.objects, strict=True)):
        here = index == i
        to_object = np.linalg.inv(of.model_view)
        local = position[here] @ to_object[:3, :3].T + to_object[:3, 3]
        n = analytic_normals(obj.mesh, local, obj.params) @ of.normal_matrix.T
        normal[here] = n / np.linalg.norm(n, axis=1, keepdims=True)
    return normal


def _colours(scene: Scene, frame: Frame, index: np.ndarray, position: np.ndarray,
             normal: np.ndarray) -> np.ndarray:
    colour = np.broadcast_to(scene.render.background, position.shape).astype(np.float64)
    for i, obj in enumerate(scene.objects):
        here = index == i
        colour[here] = shade(position[here], normal[here], frame.lights, obj.material)
    return colour
