"""Each lecture figure's claim, checked on the gallery's own PNGs against an independent oracle:
the float64 equation written out here or in app/reference, analytic geometry, the ray caster."""

import numpy as np
import pytest

from app.api import render
from app.geometry.shapes import make_shape
from app.lecture.registry import figure
from app.reference.lighting import shade, to_8bit
from app.reference.raycast import pixel_rays, raycast
from app.scene.frame import prepare_frame
from app.scene.parse import load_scene
from tests.support.lecture import SIZE, gallery_run
from tests.support.numerics import quad_partners

# These read one gallery run (a subprocess of `shadelab lecture`) or drive a browser or a
# window: out of the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow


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
    clamped = []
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
        c = light.attenuation
        q = c[0] + c[1] * d + c[2] * d * d
        clamped.append(bool((q[sampled] < 0.9).any()))
    assert clamped[-1] and not any(clamped[:-1])  # the last setting is the one the min acts on
    c = scene.lights[-1].attenuation
    edge = (-c[1] + np.sqrt(c[1] ** 2 - 4 * c[2] * (c[0] - 1))) / (2 * c[2])  # c1 + c2·d + c3·d² = 1
    formula, measured = run.figure(2)["values"][f"clamp_{len(scene.lights)}"]
    assert formula == pytest.approx(edge, abs=1e-9) and measured == pytest.approx(edge, abs=0.15)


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


def eye_mesh(number: int, quads: bool = False):
    """Figure `number`'s first object as an analytic mesh in eye space, the scene's frame,
    and each face's centroid and unit normal N = (v1 − v0) × (v2 − v0), seen side out;
    with `quads`, a quad's two triangles (tests/support/numerics.py quad_partners) share
    the pair's area-weighted centroid and normal, as flat lights them, and a fourth value
    names each triangle's face (the lower index of a pair)."""
    scene = scene_of(number)
    obj = scene.objects[0]
    mesh = make_shape(obj.mesh, obj.params)
    frame = prepare_frame(scene, scene.camera, SIZE[0] / SIZE[1])
    mv = frame.objects[0].model_view
    p = mesh.positions @ mv[:3, :3].T + mv[:3, 3]
    v0, v1, v2 = (p[mesh.faces[:, k]] for k in range(3))
    n = np.cross(v1 - v0, v2 - v0)
    centre = (v0 + v1 + v2) / 3
    face = np.arange(len(n))
    if quads:
        mate = quad_partners(mesh.positions, mesh.faces)
        pair = mate >= 0
        area = np.linalg.norm(n, axis=1)[:, None]
        m = np.where(pair, mate, face)
        centre = np.where(pair[:, None], (area * centre + area[m] * centre[m]) / (area + area[m]), centre)
        n = np.where(pair[:, None], n + n[m], n)
        face = np.where(pair, np.minimum(face, mate), face)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return scene, frame, (v0, v1, v2), centre, n, face


def row_faces(frame, triangles, row: int) -> np.ndarray:
    """Index of the nearest triangle each pixel ray of `row` hits (Möller–Trumbore), -1 if none."""
    rays = pixel_rays(frame.projection, SIZE)[row]
    v0, v1, v2 = triangles
    e1, e2 = v1 - v0, v2 - v0
    pv = np.cross(rays[:, None, :], e2[None])
    det = np.einsum("fk,rfk->rf", e1, pv)
    tv = -v0[None]  # the eye is the origin
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.einsum("rfk,rfk->rf", np.broadcast_to(tv, pv.shape), pv) / det
        qv = np.cross(np.broadcast_to(tv, pv.shape), e1[None])
        v = np.einsum("rk,rfk->rf", rays, qv) / det
        t = np.einsum("fk,rfk->rf", e2, qv) / det
    hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    t = np.where(hit, t, np.inf)
    return np.where(np.isfinite(t.min(axis=1)), t.argmin(axis=1), -1)


def test_4_each_face_has_the_equations_colour_at_its_centroid(run):
    scene, frame, _, centre, n, _ = eye_mesh(4)
    facing = np.sum(n * -centre, axis=1) / np.linalg.norm(centre, axis=1)
    front = facing > 0.3  # faces seen well enough to cover several pixels
    expected = to_8bit(shade(centre[front], n[front], frame.lights, scene.objects[0].material))
    clip = np.c_[centre[front], np.ones(front.sum())] @ frame.projection.T
    ndc = clip[:, :2] / clip[:, 3:]
    col = np.floor((ndc[:, 0] + 1) / 2 * SIZE[0]).astype(int)
    row = np.floor((1 - ndc[:, 1]) / 2 * SIZE[1]).astype(int)
    image = run.panel(4, "flat")
    got = image[row, col].astype(int)
    assert front.sum() >= 15
    assert np.abs(got - expected.astype(int)).max() <= 1
    assert run.figure(4)["values"]["max_diff"] <= 1


def test_5_flat_shading_shows_false_edges_the_sphere_does_not_have(run):
    ref = raycast(scene_of(5), SIZE)
    inner = ref.covered.copy()
    for axis, shift in ((0, 2), (0, -2), (1, 2), (1, -2)):
        inner &= np.roll(ref.covered, shift, axis)

    def jumps(img):
        a = img.astype(int)
        return np.abs(a[:, 1:] - a[:, :-1]).max(axis=-1)[inner[:, 1:] & inner[:, :-1]]

    flat, exact = jumps(run.panel(5, "flat")), jumps(ref.color)
    assert flat.max() >= 20 and flat.max() >= 5 * exact.max()


@pytest.mark.parametrize("number", [6, 7])
def test_6_7_the_middle_row_is_the_staircase_of_the_face_normals(run, number):
    scene, frame, triangles, centre, n, lit_as = eye_mesh(number, quads=True)
    row = SIZE[1] // 2
    face = row_faces(frame, triangles, row)
    hit = face >= 0
    seen = np.where((np.sum(n * -centre, axis=1) < 0)[:, None], -n, n)
    expected = to_8bit(shade(centre[face[hit]], seen[face[hit]], frame.lights,
                             scene.objects[0].material))[:, 0].astype(int)
    got = run.panel(number, "flat")[row, hit, 0].astype(int)
    f = lit_as[face[hit]]  # a quad's two triangles are one face: no step at its diagonal
    # both sample pixel centres, so only a centre on an edge can pick the other face
    assert hit.sum() > SIZE[0] // 2
    assert (np.abs(got - expected) <= 1).mean() > 0.95
    steps = np.abs(np.diff(expected))[f[1:] != f[:-1]]
    assert steps.mean() >= 1.0  # the steps are still there, by the equation itself
    if number == 6:
        assert len(scene_of(6).objects) == 1 and len(triangles[0]) > 10_000
        light = frame.lights[0]  # directional: a face is lit where N·(-direction) > 0
        lit = (seen[f] @ -light.direction) > 0
        boundary = (f[1:] != f[:-1]) & lit[1:] & lit[:-1]
        values = run.figure(6)["values"]
        assert values["mean_step"] == pytest.approx(np.abs(np.diff(got))[boundary].mean(), abs=1e-6)
        sweep = [values[k][0] for k in sorted((k for k in values if k.startswith("steps_")),
                                              key=lambda k: int(k.split("_")[1]))]
        assert len(sweep) == 4 and sweep == sorted(sweep, reverse=True)  # fewer levels per step
        assert sweep[-1] > 0  # ... and still steps at 80k faces


def test_7_the_bands_are_the_flat_rows_plateaus_uniform(run):
    flat_row = run.panel(7, "flat")[SIZE[1] // 2, :, 0].astype(int)
    background = round(scene_of(7).render.background[0] * 255)
    inside = np.flatnonzero(flat_row != background)
    values = flat_row[inside[0]:inside[-1] + 1]
    plateaus = values[np.r_[True, values[1:] != values[:-1]]]
    strip = run.panel(7, "bands")
    assert (strip == strip[:1]).all()  # every column one uniform colour
    top = strip[0, :, 0].astype(int)
    assert list(top[np.r_[True, top[1:] != top[:-1]]]) == list(plateaus)
    assert run.figure(7)["values"]["levels"] == list(plateaus)


def inner_mask(covered: np.ndarray, steps: int = 2) -> np.ndarray:
    m = covered.copy()
    for axis, shift in ((0, steps), (0, -steps), (1, steps), (1, -steps)):
        m &= np.roll(covered, shift, axis)
    return m


def error_against(image: np.ndarray, ref_color: np.ndarray, mask: np.ndarray) -> float:
    return float(np.abs(image.astype(int) - ref_color.astype(int)).max(axis=-1)[mask].mean())


def test_8_evaluations_are_faces_vertices_and_fragments(run):
    scene = scene_of(8)
    obj = scene.objects[0]
    mesh = make_shape(obj.mesh, obj.params)
    values = run.figure(8)["values"]
    assert not scene.render.two_sided
    assert values["evaluations_flat"] == len(mesh.faces)
    assert values["evaluations_gouraud"] == len(np.unique(mesh.faces))  # every vertex a face uses
    covered = raycast(scene, SIZE).covered.sum()
    assert covered * 0.9 <= values["evaluations_phong"] <= 2 * covered  # fragments, with overdraw
    assert values["evaluations_flat"] < values["evaluations_phong"]


def drawn(number: int, mode: str, samples: int) -> np.ndarray:
    """Figure `number`'s scene in `mode` at SIZE, rendered here with `samples`."""
    scene = scene_of(number)
    scene.render.samples = samples
    return render(scene, mode, SIZE).astype(int)


@pytest.mark.parametrize("number, shown, measured", [(5, "phong", "flat"), (8, "phong", None)])
def test_shown_pictures_are_multisampled_and_measured_ones_single_sampled(run, number, shown, measured):
    """Issue 24: the lecture's pictures are anti-aliased like `shadelab render`'s, while a panel
    its numbers read keeps one sample per pixel; each figure says which (numbers.json, page)."""
    panel, single = run.panel(number, shown).astype(int), drawn(number, shown, 0)
    assert np.abs(panel - drawn(number, shown, 4)).max() <= 1
    edge = np.abs(panel - single).max(axis=-1) > 8  # the silhouette's blended pixels
    assert edge.sum() > 50
    if measured:
        assert np.abs(run.panel(number, measured).astype(int) - drawn(number, measured, 0)).max() <= 1
    for n, f in run.numbers["figures"].items():
        assert f["sampling"].startswith(("single-sampled", "4x multisampled")), n
    assert run.figure(number)["sampling"].startswith("4x multisampled")
    assert run.figure(16)["sampling"].startswith("single-sampled")  # its panels are measured


def welded(obj):
    """The shape's faces on its unique positions (the seam and poles closed)."""
    mesh = make_shape(obj.mesh, obj.params)
    positions, inverse = np.unique(mesh.positions, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[mesh.faces]
    return positions, faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])
                            & (faces[:, 0] != faces[:, 2])]


def summed_normals(positions, faces, weighting: str) -> np.ndarray:
    """The lecture's N = Σ wᵢ N̂ᵢ over the faces around each vertex, normalised."""
    corners = positions[faces]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    unit = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    total = np.zeros_like(positions)
    for k in range(3):
        if weighting == "uniform":
            w = np.ones(len(faces))
        elif weighting == "area":
            w = np.linalg.norm(cross, axis=1) / 2
        else:
            a = corners[:, (k + 1) % 3] - corners[:, k]
            b = corners[:, (k + 2) % 3] - corners[:, k]
            w = np.arccos(np.clip(np.sum(a * b, 1) / np.linalg.norm(a, axis=1)
                                  / np.linalg.norm(b, axis=1), -1, 1))
        np.add.at(total, faces[:, k], w[:, None] * unit)
    return total / np.linalg.norm(total, axis=1, keepdims=True)


def degrees(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1) / np.linalg.norm(b, axis=1), -1, 1)))


@pytest.mark.parametrize("weighting", ["uniform", "area", "angle"])
def test_9_each_weightings_error_against_the_analytic_normal(run, weighting):
    positions, faces = welded(scene_of(9).objects[0])
    err = degrees(summed_normals(positions, faces, weighting), positions)
    mean, worst = run.figure(9)["values"][f"error_{weighting}"]
    assert mean == pytest.approx(err.mean(), abs=1e-3) and worst == pytest.approx(err.max(), abs=1e-3)
    assert 0.1 < err.mean() < 10  # a real, visible error on this irregular mesh


def obj_mesh(path):
    """Vertices and faces of a plain OBJ file (v and f lines), parsed here."""
    v, f = [], []
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts and parts[0] == "v":
            v.append([float(x) for x in parts[1:4]])
        elif parts and parts[0] == "f":
            f.append([int(x.split("/")[0]) - 1 for x in parts[1:4]])
    return np.array(v), np.array(f)


def test_9_uniform_weighting_leans_the_fanned_corner_angle_weighting_does_not(run):
    positions, faces = obj_mesh(figure(9).scene_path().parent / "corner-fan.obj")
    corner = np.argmin(np.linalg.norm(positions - 1.0, axis=1))
    quoted = run.figure(9)["values"]["fan_corner"]
    for weighting, low, high in (("uniform", 20, 90), ("angle", 0, 0.01)):
        n = summed_normals(positions, faces, weighting)[corner]
        angle = degrees(n[None], np.ones((1, 3)))[0]
        assert low <= angle <= high and quoted[weighting] == pytest.approx(angle, abs=1e-3)


def test_10_computed_normals_differ_from_the_analytic_ones_by_what_is_quoted(run):
    scene = scene_of(10)
    positions, faces = welded(scene.objects[0])
    err = degrees(summed_normals(positions, faces, "angle"), positions)
    mean, worst = run.figure(10)["values"]["angle"]
    assert mean == pytest.approx(err.mean(), abs=1e-3) and worst == pytest.approx(err.max(), abs=1e-3)
    ref = raycast(scene, SIZE)
    mask = inner_mask(ref.covered)
    born, computed = run.panel(10, "born"), run.panel(10, "computed")
    assert error_against(born, ref.color, mask) < 6 and error_against(computed, ref.color, mask) < 6
    assert not np.array_equal(born, computed)


def test_11_renormalising_brings_phong_to_the_reference(run):
    ref = raycast(scene_of(11), SIZE)
    mask = inner_mask(ref.covered, 3)
    right, wrong = run.panel(11, "phong"), run.panel(11, "unnormalised")
    # clearly closer: measured 3.6 against 10.7 (8-bit levels) at 320x240 on llvmpipe
    assert error_against(right, ref.color, mask) < 0.75 * error_against(wrong, ref.color, mask)
    assert wrong[mask].astype(int).sum() < right[mask].astype(int).sum()  # too dark, not too bright
    peak = {name: int(img[mask].min(axis=-1).max()) for name, img in
            (("exact", ref.color), ("phong", right), ("naive", wrong))}
    assert abs(peak["phong"] - peak["exact"]) <= 3 and peak["naive"] < peak["exact"] - 40  # dim
    assert run.figure(11)["values"]["peaks"] == pytest.approx(peak, abs=0)
    shortest, _ = run.figure(11)["values"]["length"]
    assert shortest < 0.97  # |N| falls well below 1 inside the faces


def test_12_phong_finds_the_small_highlight_gouraud_misses(run):
    ref = raycast(scene_of(12), SIZE)
    mask = inner_mask(ref.covered, 3)
    phong, gouraud = run.panel(12, "phong"), run.panel(12, "gouraud")
    assert error_against(phong, ref.color, mask) < error_against(gouraud, ref.color, mask)
    peak = ref.color[mask].astype(int).sum(axis=-1).max()
    assert phong[mask].astype(int).sum(axis=-1).max() > peak - 60
    values = run.figure(12)["values"]
    assert values["error_phong"] < values["error_gouraud"]
    peaks = {name: int(img[mask].min(axis=-1).max()) for name, img in
             (("exact", ref.color), ("phong", phong), ("gouraud", gouraud))}
    assert abs(peaks["phong"] - peaks["exact"]) <= 10 and peaks["gouraud"] < peaks["exact"] - 100
    assert values["ms_phong"] > 0 and values["ms_gouraud"] > 0


def cube_truth(scene):
    """Ray-cast the first object, the cube [-1, 1]³, with its exact face normals (slab method)."""
    frame = prepare_frame(scene, scene.camera, SIZE[0] / SIZE[1])
    of = frame.objects[0]
    rays = pixel_rays(frame.projection, SIZE).reshape(-1, 3)
    to_obj = np.linalg.inv(of.model_view)
    o, d = to_obj[:3, 3], rays @ to_obj[:3, :3].T
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-1 - o) / d, (1 - o) / d
    t_in = np.minimum(t1, t2)
    t_enter, axis = t_in.max(axis=1), t_in.argmax(axis=1)
    hit = t_enter <= np.maximum(t1, t2).min(axis=1)
    local = o + t_enter[:, None] * d
    n = np.zeros_like(local)
    n[np.arange(len(n)), axis] = np.sign(local[np.arange(len(n)), axis])
    n = n @ of.normal_matrix.T
    colour = to_8bit(shade(t_enter[:, None] * rays, n, frame.lights, scene.objects[0].material))
    return colour.reshape(SIZE[1], SIZE[0], 3), hit.reshape(SIZE[1], SIZE[0])


def test_13_duplicated_vertices_keep_the_cubes_real_edges(run):
    truth, hit = cube_truth(scene_of(13))
    left = np.zeros_like(hit)
    left[:, : SIZE[0] // 2] = True  # the cube's half of the image (the cylinder is on the right)
    mask = inner_mask(hit & left, 2)
    right, wrong = run.panel(13, "duplicated"), run.panel(13, "averaged")
    e_right, e_wrong = error_against(right, truth, mask), error_against(wrong, truth, mask)
    assert e_right < 1.5 and e_wrong > 5 * e_right
    values = run.figure(13)["values"]
    assert values["error_duplicated"] < values["error_averaged"]
    assert values["vertices_duplicated"] > values["vertices_averaged"]


@pytest.mark.parametrize("number", [14, 15])
def test_14_15_normals_get_the_inverse_transpose_of_the_model_view_only(run, number):
    ref = raycast(scene_of(number), SIZE)  # the exact sphere or ellipsoid
    mask = inner_mask(ref.covered)
    right = error_against(run.panel(number, "right"), ref.color, mask)
    wrong = error_against(run.panel(number, "wrong"), ref.color, mask)
    assert right < 1.0  # within the suite's tolerance for a finely tessellated surface
    assert wrong > 10 and wrong > 20 * right  # clearly wrong
    values = run.figure(number)["values"]
    assert values["angle_right"] < 0.5 < 5 < values["angle_wrong"]


SWEEP_16 = ((8, 5), (16, 9), (32, 17), (64, 33), (128, 65), (256, 129))  # figure 16's tessellations


def test_16_the_table_counts_faces_vertices_fragments_and_phong_is_closest(run):
    scene = scene_of(16)
    obj = scene.objects[0]
    mesh = make_shape(obj.mesh, obj.params)
    values = run.figure(16)["values"]
    sides = 2 if scene.render.two_sided else 1
    assert values["evaluations_flat"] == len(mesh.faces)
    assert values["evaluations_gouraud"] == sides * len(np.unique(mesh.faces))
    assert values["evaluations_phong"] >= raycast(scene, SIZE).covered.sum() * 0.9
    ref = raycast(scene, SIZE)
    mask = inner_mask(ref.covered)
    errors = {m: error_against(run.panel(16, m), ref.color, mask) for m in ("flat", "gouraud", "phong")}
    assert errors["phong"] < errors["gouraud"] < errors["flat"]
    assert all(values[f"ms_{m}"] > 0 for m in errors)
    sweep = values["sweep"]  # cost against tessellation: vertices for Gouraud, pixels for Phong
    for segments, faces in zip((s for s, _ in SWEEP_16), sweep["faces"], strict=True):
        assert faces == len(make_shape(obj.mesh, {**obj.params, "segments": segments,
                                                  "rings": dict(SWEEP_16)[segments]}).faces)
    assert sweep["flat"] == sweep["faces"]
    assert sweep["gouraud"][-1] > 100 * sweep["gouraud"][0]
    assert max(sweep["phong"]) < 2 * min(sweep["phong"])  # the covered pixels, about the same
