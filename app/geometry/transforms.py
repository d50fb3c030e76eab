"""Camera and model matrices in float64, column-vector convention (p' = M @ p).

pyrr builds row-major matrices for row vectors; we transpose once here so the
rest of the code reads like the OpenGL books. Everything is composed in float64
on the CPU and only the final products go to the GPU as float32: that is what
keeps a scene far from the origin as sharp as one at the origin.
"""

import numpy as np
import pyrr


def translation(t: np.ndarray) -> np.ndarray:
    """4x4 translation matrix."""
    m = np.eye(4)
    m[:3, 3] = t
    return m


def rotation_xyz(degrees: np.ndarray) -> np.ndarray:
    """Rz · Ry · Rx for angles in degrees about x, then y, then z."""
    ax, ay, az = np.radians(np.asarray(degrees, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx
    return m


def scaling(s: np.ndarray) -> np.ndarray:
    """4x4 (possibly non-uniform) scale matrix."""
    return np.diag([*np.asarray(s, dtype=np.float64), 1.0])


def model_matrix(translate: np.ndarray, rotate: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The scene contract's model matrix: T · Rz · Ry · Rx · S."""
    return translation(translate) @ rotation_xyz(rotate) @ scaling(scale)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """View matrix as gluLookAt(eye, target, up).

    The rotation is built from target - eye and up scaled by powers of two (so
    pyrr's normalisations neither underflow nor overflow at any scene scale);
    the translation is -R·eye, as gluLookAt's.
    """
    eye = np.asarray(eye, np.float64)
    forward = _power_of_two_scaled(np.asarray(target, np.float64) - eye)
    up = _power_of_two_scaled(np.asarray(up, np.float64))
    m = np.ascontiguousarray(pyrr.matrix44.create_look_at(np.zeros(3), forward, up, dtype=np.float64).T)
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """Projection matrix as gluPerspective(fov_y in degrees, aspect, near, far)."""
    m = pyrr.matrix44.create_perspective_projection(fov_y, aspect, near, far, dtype=np.float64)
    return np.ascontiguousarray(m.T)


def cofactor3(m: np.ndarray) -> np.ndarray:
    """Cofactor matrix of a 3x3: det(M) · M^-T, defined even when M is singular."""
    a, b, c = m[:, 0], m[:, 1], m[:, 2]
    return np.stack([np.cross(b, c), np.cross(c, a), np.cross(a, b)], axis=1)


def _power_of_two_scaled(m: np.ndarray) -> np.ndarray:
    """m times the power of two that puts its largest |entry| in [0.5, 1).

    Exact in binary floating point, and it keeps products of entries (cofactors,
    determinants) from overflowing or underflowing at scales like 1e±200.
    """
    peak = float(np.abs(m).max())
    if not (peak > 0 and np.isfinite(peak)):
        return m
    return np.ldexp(m, -int(np.frexp(peak)[1]))


def orientation(model_view: np.ndarray) -> int:
    """Sign of det of the upper 3x3: -1 mirrors, 1 keeps handedness, 0 when singular."""
    m3 = _power_of_two_scaled(np.asarray(model_view, dtype=np.float64)[:3, :3])
    return int(np.sign(m3[:, 0] @ np.cross(m3[:, 1], m3[:, 2])))


def normal_matrix(model_view: np.ndarray, sign: int | None = None) -> np.ndarray:
    """Inverse transpose of the model-view's upper 3x3, up to a positive scale.

    Computed as the cofactor matrix times sign(det), so it exists for singular
    scales too, then divided by its largest entry so that huge or tiny scales
    survive the float32 upload; the shaders renormalise, so only the direction
    of each transformed normal matters. `sign` overrides sign(det) (the frame
    passes the sign of its scale, which stays defined when an axis is 0); a
    singular matrix without one counts as positive. The all-zero matrix gives
    the identity.
    """
    m3 = _power_of_two_scaled(np.asarray(model_view, dtype=np.float64)[:3, :3])
    cof = cofactor3(m3)
    if (orientation(m3) if sign is None else sign) < 0:
        cof = -cof
    peak = np.abs(cof).max()
    return cof / peak if peak > 0 and np.isfinite(peak) else np.eye(3)
