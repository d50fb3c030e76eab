"""Hostile views: cameras and scales under which a render could come out blank.

Each is an exact picture (drawn as physics says), or, where the exact picture is the
background alone, a one-line warning that says why; a view narrower than the pipeline
resolves is refused naming the key, the value and the limit. Never a background-coloured
PNG reported as success without a word.
"""

import numpy as np
import pytest
from PIL import Image

from tests.support.cli import shadelab
from tests.support.hostile import assert_one_line_error

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

CUBE_CAMERA = "[camera]\neye = [0.3, 0.2, 4.0]\ntarget = [0.3, 0.2, 0.0]\n"


def render_scene(tmp_path, text: str):
    (tmp_path / "s.toml").write_text(text)
    return shadelab("render", "s.toml", "--size", "64x48", "--out", "s.png", "--force",
                    cwd=tmp_path)


def png(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def assert_warned(r, *words: str) -> None:
    """Exit 0, the (blank) image written, and one warning line holding every word."""
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shadelab: warning: s.toml: nothing is visible"), \
        r.stderr
    for word in words:
        assert word in lines[0], lines[0]


@pytest.mark.parametrize("camera, words", [
    ("near = 1.0\nfar = 1.0000001\n", ["object[0] (cube)", "beyond camera.far = 1", "nearest point at 3"]),
    ("eye = [0.0, 0.0, 1e12]\ntarget = [0.0, 0.0, 0.0]\n", ["beyond camera.far = 50"]),
    ("eye = [0.0, 0.0, 1e6]\ntarget = [0.0, 0.0, 0.0]\nfar = 1e7\n", ["smaller than a pixel"]),
    ("fov_y = 179.9\n", ["smaller than a pixel", "fov_y = 179.9"]),
    ("fov_y = 179.99999999\n", ["smaller than a pixel", "fov_y = 179.99999999"]),
    ("eye = [0.3, 0.2, -4.0]\ntarget = [0.3, 0.2, -8.0]\n", ["behind the camera"]),
])
def test_a_view_that_shows_nothing_says_why(tmp_path, camera, words):
    r = render_scene(tmp_path, cube_scene(camera))
    assert_warned(r, *words)


def cube_scene(camera: str) -> str:
    """The cube seen from CUBE_CAMERA, with `camera`'s keys (TOML lines) replacing its own."""
    keys = dict(line.split(" = ", 1) for line in (CUBE_CAMERA + camera).strip().splitlines()[1:])
    return "[camera]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items()) + '[[object]]\nmesh = "cube"\n'


def test_a_wide_view_draws_what_it_can_see(tmp_path):
    """fov_y 179.9 through a cube face 0.001 in front of the eye: the face covers the middle
    87 % x 65 % of the image (tan 89.95° = 1146), drawn without a warning."""
    r = render_scene(tmp_path, "[camera]\neye = [0.0, 0.0, 1.001]\ntarget = [0.0, 0.0, 0.0]\n"
                     'near = 1e-4\nfar = 10.0\nfov_y = 179.9\n[[object]]\nmesh = "cube"\n')
    assert r.returncode == 0 and r.stderr == "", r.stderr
    image = png(tmp_path / "s.png")
    covered = np.abs(image - image[0, 0]).sum(axis=2) > 0
    rows, cols = covered.any(axis=1).sum(), covered.any(axis=0).sum()
    assert abs(rows - 0.873 * 48) <= 2 and abs(cols - 0.654 * 64) <= 2, (rows, cols)


def test_a_sheet_seen_edge_on_says_why(tmp_path):
    r = render_scene(tmp_path, '[[object]]\nmesh = "sphere"\nscale = [0.0, 1.0, 1.0]\n')
    assert_warned(r, "object[0] (sphere)", "thinner than a pixel", "0 x")


def test_a_tiny_object_scale_is_framed_and_drawn_as_at_scale_one(tmp_path):
    """Without a camera the view frames the object: a 1e-300 scale gives the scale-1 picture
    (the framing once squared the box's extent to 0 and framed a point)."""
    for scale in ("1.0", "1e-300"):
        r = render_scene(tmp_path, f'[[object]]\nmesh = "sphere"\nscale = [{scale}, {scale}, {scale}]\n')
        assert r.returncode == 0 and r.stderr == "", r.stderr
        (tmp_path / "s.png").rename(tmp_path / f"s{scale}.png")
    assert np.array_equal(png(tmp_path / "s1.0.png"), png(tmp_path / "s1e-300.png"))


@pytest.mark.parametrize("fov", ["1e-11", "1e-18", "1e-300"])
def test_a_view_narrower_than_the_pipeline_resolves_is_refused_with_the_limit(tmp_path, fov):
    r = render_scene(tmp_path, cube_scene(f"fov_y = {fov}\nnear = 1.0\nfar = 10.0\n"))
    assert_one_line_error(r, "s.toml", "camera.fov_y", ">= 1e-10", f"got {float(fov)!r}")
    assert not (tmp_path / "s.png").exists()
