"""The decision's ꟻLIP (app/adaptive/flip.py) against flip-evaluator, the package the budget
is stated in: the oracle, on renders whose two modes differ visibly."""


import flip_evaluator
import numpy as np
import pytest

from app.adaptive.flip import FlipReference, differing_region, reach
from app.adaptive.reference import with_camera
from app.bench.auto_scenes import auto_scene
from app.render.renderer import Renderer
from app.render.request import DrawRequest

SIZE = (200, 150)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHADELAB_CACHE", str(tmp_path / "cache"))


def whole_flip(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    error, _, _ = flip_evaluator.evaluate(reference.astype(np.float32) / 255,
                                          test.astype(np.float32) / 255, "LDR", applyMagma=False)
    return error[..., 0]


def close(mine: np.ndarray, oracle: np.ndarray) -> None:
    """Equal to float32 rounding: where the two images nearly agree, both implementations
    subtract filtered values of about 50 that agree to about 1e-5, and the colour pipeline's
    power 0.7 makes that up to 3e-4; so a pixel within 1e-3, 0.1 % of them beyond 1e-4, the
    means within 1e-6."""
    diff = np.abs(mine - oracle)
    assert diff.max() <= 1e-3 and (diff > 1e-4).mean() <= 1e-3
    assert abs(float(mine.mean()) - float(oracle.mean())) <= 1e-6


def renders(ctx, mesh_dir, mesh, distance=3.0):
    r = Renderer(ctx)
    try:
        r.load(with_camera(ctx, auto_scene(mesh, distance, 64.0, mesh_dir)))
        return [r.render(DrawRequest(m, SIZE)).color for m in ("phong", "gouraud", "flat")]
    finally:
        r.release()


@pytest.mark.parametrize("mesh", ["sphere", "bunny.ply", "torus"])
def test_flip_equals_flip_evaluators_to_float32_rounding(gl_ctx, mesh_dir, mesh):
    """Phong as the reference, Gouraud and flat as candidates, one FlipReference for both."""
    phong, *others = renders(gl_ctx, mesh_dir, mesh)
    ref = FlipReference(phong)
    for test in others:
        oracle, mine = whole_flip(phong, test), ref.error_map(test)
        assert oracle.max() > 0.1  # the modes differ visibly
        close(mine, oracle)


def test_a_reference_held_over_a_region_widens_when_a_candidate_differs_outside(gl_ctx, mesh_dir):
    phong, gouraud, _ = renders(gl_ctx, mesh_dir, "sphere", distance=8.0)
    small = (slice(60, 90), slice(90, 120))  # too small for the sphere's differences
    ref = FlipReference(phong, region=small)
    close(ref.error_map(gouraud), whole_flip(phong, gouraud))
    assert ref.region == (slice(0, SIZE[1]), slice(0, SIZE[0]))


def test_equal_images_have_no_error_and_the_region_is_where_they_differ():
    img = np.full((40, 50, 3), 90, np.uint8)
    assert not FlipReference(img).error_map(img.copy()).any()
    other = img.copy()
    other[10, 20] = 200
    assert differing_region(img, other, reach() + 1) == (slice(0, 22), slice(9, 32))
    oracle = whole_flip(img, other)
    close(FlipReference(img).error_map(other), oracle)
    assert oracle[10, 20] > 0.1
