"""Each lecture figure's claim, checked on the gallery's own PNGs against an independent oracle:
the float64 equation written out here or in app/reference, analytic geometry, the ray caster."""

import numpy as np
import pytest
from lecture_support import SIZE, gallery_run

from app.lecture.registry import figure
from app.reference.raycast import pixel_rays, raycast
from app.scene.frame import prepare_frame
from app.scene.parse import load_scene


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    return gallery_run(tmp_path_factory.getbasetemp())


def scene_of(number: int):
    return load_scene(figure(number).scene_path())


def plane_hits(scene, size=SIZE):
    """World-space points where each pixel's ray meets the plane y = 0 (analytic), and whether
    they fall on the scene's plane (|x|, |z| inside its scale)."""
    frame = prepare_frame(scene, scene.camera, size[0] / size[1])
    rays = pixel_rays(frame.projection, size)
    to_world = np.linalg.inv(frame.view)
    origin = to_world[:3, 3]
    d = rays @ to_world[:3, :3].T
    t = -origin[1] / d[..., 1]
    world = origin + t[..., None] * d
    half = scene.objects[0].scale
    inside = (np.abs(world[..., 0]) < half[0]) & (np.abs(world[..., 2]) < half[2]) & (t > 0)
    return world, inside


def f_att(c, d):
    """The lecture's min(1 / (c1 + c2·d + c3·d²), 1)."""
    return np.minimum(1.0 / (c[0] + c[1] * d + c[2] * d * d), 1.0)


def test_1_the_sum_image_is_the_clamped_sum_of_the_four_factors(run):
    parts = [run.panel(1, f).astype(int) for f in ("ambient", "diffuse", "specular", "emission")]
    total = run.panel(1, "sum").astype(int)
    diff = np.abs(total - np.clip(sum(parts), 0, 255)).max(axis=-1)
    assert diff.max() <= 2  # four parts rounded to 8 bits each: at most 2 levels apart
    assert (diff <= 1).mean() > 0.999
    assert all(p.max() > 20 for p in parts)  # each factor really lights something
    ref = raycast(scene_of(1), SIZE)  # and the sum is the float64 equation on the exact sphere
    inner = ref.covered & np.roll(ref.covered, 2, 0) & np.roll(ref.covered, -2, 0) \
        & np.roll(ref.covered, 2, 1) & np.roll(ref.covered, -2, 1)
    err = np.abs(total - ref.color.astype(int)).max(axis=-1)[inner]
    assert err.mean() < 1.0 and np.percentile(err, 99) <= 3
    assert run.figure(1)["values"]["max_diff"] == diff.max()  # the page quotes this run's value


def test_2_the_profile_follows_the_attenuation_formula(run):
    scene = scene_of(2)
    world, inside = plane_hits(scene)
    row = SIZE[1] // 2
    for i, light in enumerate(scene.lights):
        red = run.panel(2, f"c{i + 1}")[row, :, 0] / 255.0
        p, ok = world[row], inside[row]
        to_light = light.position - p
        d = np.linalg.norm(to_light, axis=1)
        n_dot_l = to_light[:, 1] / d  # the plane's normal is +y
        expected = light.diffuse[0] * scene.objects[0].material.diffuse[0] * n_dot_l \
            * f_att(light.attenuation, d)
        sampled = ok & (np.abs(p[:, 0]) < scene.objects[0].scale[0] - 0.1)
        assert sampled.sum() > SIZE[0] // 2
        assert np.abs(red[sampled] - expected[sampled]).max() <= 1.5 / 255, light.attenuation


def test_3_the_measured_core_and_cone_radii_match_the_angles(run):
    scene = scene_of(3)
    world, inside = plane_hits(scene)
    row = SIZE[1] // 2
    pixel = np.abs(np.diff(world[row, :, 0])).max()  # one pixel's width on the plane
    values = run.figure(3)["values"]
    for i, light in enumerate(scene.lights):
        red = run.panel(3, f"spot{i + 1}")[row, :, 0]
        h = light.position[1]
        r = np.hypot(world[row, :, 0], world[row, :, 2])
        core = r[inside[row] & (red >= 254)].max()
        cone = r[inside[row] & (red > 0)].max()
        assert core == pytest.approx(h * np.tan(np.radians(light.beam_width)), abs=1.5 * pixel)
        assert cone == pytest.approx(h * np.tan(np.radians(light.cutoff)), abs=1.5 * pixel)
        assert values[f"core_{i + 1}"] == pytest.approx(core, abs=1.5 * pixel)
        assert values[f"cone_{i + 1}"] == pytest.approx(cone, abs=1.5 * pixel)
        assert (red[inside[row] & (r > cone + pixel)] == 0).all()  # nothing outside the cone
