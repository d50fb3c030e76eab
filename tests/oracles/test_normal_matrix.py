"""The normal matrix: a non-uniformly scaled sphere must be lit as the analytic ellipsoid."""

import numpy as np
import pytest

from app.geometry.transforms import model_matrix, normal_matrix
from app.reference.lighting import shade, to_8bit
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest
from app.scene.parse import parse_scene

SIZE = (200, 150)
SCALE = [1.8, 0.6, 1.0]


def scene():
    return parse_scene({
        "camera": {"eye": [0.0, 0.8, 5.0]},
        "render": {"size": list(SIZE)},
        "light": [{"type": "directional", "direction": [-0.4, -0.5, -1.0]},
                  {"type": "point", "position": [2.0, 2.0, 3.0]}],
        "object": [{"mesh": "sphere", "segments": 128, "rings": 64, "scale": SCALE,
                    "rotate": [0.0, 0.0, 25.0], "material": {"shininess": 30.0}}],
    })


def ellipsoid_normals(p_eye: np.ndarray, model_view: np.ndarray) -> np.ndarray:
    """Exact normal of the ellipsoid at eye-space points: ∇ of |M⁻¹p|² is M⁻ᵀ M⁻¹ p."""
    inv = np.linalg.inv(model_view)
    p_obj = p_eye @ inv[:3, :3].T + inv[:3, 3]
    n = p_obj @ inv[:3, :3]  # (M⁻ᵀ n_obj) as row vectors
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def test_normal_matrix_is_inverse_transpose_up_to_scale():
    m = model_matrix(np.array([1.0, -2, 3]), np.array([10.0, 20, 30]), np.array([2.0, 0.5, 1.5]))
    expected = np.linalg.inv(m[:3, :3]).T
    got = normal_matrix(m)
    ratio = got / expected
    np.testing.assert_allclose(ratio, ratio[0, 0], rtol=1e-12)
    assert ratio[0, 0] > 0


def test_normal_matrix_of_a_mirror_keeps_outward_normals_outward():
    m = model_matrix(np.zeros(3), np.zeros(3), np.array([-1.0, 1.0, 1.0]))
    n = normal_matrix(m) @ np.array([1.0, 0.0, 0.0])  # outward at (1,0,0) → (-1,0,0) after
    assert n[0] < 0


@pytest.fixture
def rendered(gl_ctx):
    r = Renderer(gl_ctx)
    s = scene()
    r.load(s)
    t = r.render(DrawRequest("phong", outputs={TARGETS}, count_fragments=True))
    frame = r.frame(None, SIZE[0] / SIZE[1])
    yield s, t, frame
    r.release()


def test_scaled_sphere_is_lit_as_the_analytic_ellipsoid(rendered):
    s, t, frame = rendered
    mask = t.covered
    p = t.position[..., :3].astype(np.float64)[mask]
    exact = ellipsoid_normals(p, frame.objects[0].model_view)
    reference = to_8bit(shade(p, exact, frame.lights, s.objects[0].material)).astype(int)
    diff = np.abs(t.color[mask].astype(int) - reference).max(axis=-1)
    assert np.mean(diff <= 2) >= 0.99, f"max diff {diff.max()}"
    angle = np.degrees(np.arccos(np.clip(np.sum(t.normal[..., :3][mask] * exact, -1), -1, 1)))
    assert np.median(angle) < 0.5


def test_transforming_normals_by_the_model_view_itself_is_wrong(rendered):
    """The naive shortcut (N' = MV·N) visibly mis-lights the ellipsoid."""
    s, t, frame = rendered
    mask = t.covered
    p = t.position[..., :3].astype(np.float64)[mask]
    mv = frame.objects[0].model_view
    inv = np.linalg.inv(mv)
    n_obj = p @ inv[:3, :3].T + inv[:3, 3]  # sphere's normal in object space = position
    naive = n_obj @ mv[:3, :3].T
    naive /= np.linalg.norm(naive, axis=-1, keepdims=True)
    wrong = to_8bit(shade(p, naive, frame.lights, s.objects[0].material)).astype(int)
    diff = np.abs(t.color[mask].astype(int) - wrong).max(axis=-1)
    assert np.mean(diff > 2) > 0.3
