"""Face and vertex normals, welding and crease splitting (app/geometry/normals.py)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from app.geometry.mesh_io import load_mesh_file
from app.geometry.normals import (
    FALLBACK_NORMAL,
    WEIGHTINGS,
    angular_error_deg,
    connected_components,
    face_normals,
    split_creases,
    vertex_normals,
    weld,
)
from app.geometry.shapes import analytic_normals, make_shape


def assert_unit(normals: np.ndarray) -> None:
    assert np.all(np.isfinite(normals))
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)


# --- face normals: the lecture's formula -----------------------------------


def test_face_normal_of_ccw_triangle_in_xy_plane_is_plus_z():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    normals, double_area = face_normals(positions, np.array([[0, 1, 2]]))
    np.testing.assert_array_equal(normals, [[0.0, 0.0, 1.0]])
    np.testing.assert_array_equal(double_area, [1.0])


def test_face_normal_of_clockwise_triangle_is_minus_z():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    normals, _ = face_normals(positions, np.array([[0, 2, 1]]))
    np.testing.assert_array_equal(normals, [[0.0, 0.0, -1.0]])


def test_face_normals_match_hand_computed_values():
    positions = np.array([
        [0.0, 0, 0], [2, 0, 0], [0, 0, -3],  # (2,0,0) x (0,0,-3) = (0,6,0)
        [1, 0, 0], [0, 1, 0], [0, 0, 1],  # (-1,1,0) x (-1,0,1) = (1,1,1)
    ])
    normals, double_area = face_normals(positions, np.array([[0, 1, 2], [3, 4, 5]]))
    np.testing.assert_allclose(normals, [[0, 1, 0], np.ones(3) / math.sqrt(3)], atol=1e-15)
    np.testing.assert_allclose(double_area, [6.0, math.sqrt(3)])


def test_zero_area_and_nan_faces_get_zero_normal_and_weight():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [np.nan, 0, 0], [0, 1, 0]])
    faces = np.array([[0, 1, 2], [0, 0, 4], [0, 3, 4], [0, 1, 4]])
    normals, double_area = face_normals(positions, faces)
    np.testing.assert_array_equal(normals[:3], 0.0)
    np.testing.assert_array_equal(double_area[:3], 0.0)
    np.testing.assert_array_equal(normals[3], [0, 0, 1])


def test_sliver_triangle_keeps_its_normal():
    eps = 1e-5  # thin but real: aspect ratio 1e-5
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, eps, 0]])
    normals, double_area = face_normals(positions, np.array([[0, 1, 2]]))
    np.testing.assert_allclose(normals, [[0, 0, 1]], atol=1e-12)
    assert double_area[0] == pytest.approx(eps)


# --- vertex normals and weighting ------------------------------------------


def fan_with_one_big_and_two_small_faces():
    """Vertex 0 at the origin with three faces of normals +z, +x, +y.

    +z: area 1/2, angle 90 deg; +x: area 0.005, angle 90 deg; +y: area 1/4, angle 30 deg.
    """
    s, a = 0.1, math.radians(30)
    positions = np.array([
        [0.0, 0, 0], [1, 0, 0], [0, 1, 0],
        [0, s, 0], [0, 0, s],
        [0, 0, 1], [math.sin(a), 0, math.cos(a)],
    ])
    faces = np.array([[0, 1, 2], [0, 3, 4], [0, 5, 6]])
    return positions, faces


@pytest.mark.parametrize(
    ("weighting", "expected"),
    [
        ("uniform", [1.0, 1.0, 1.0]),  # sum of unit normals (x, y, z)
        ("area", [0.005, 0.25, 0.5]),  # big +z face dominates
        ("angle", [math.pi / 2, math.pi / 6, math.pi / 2]),  # narrow +y corner counts less
    ],
)
def test_weightings_differ_as_expected_at_an_uneven_vertex(weighting, expected):
    positions, faces = fan_with_one_big_and_two_small_faces()
    normal = vertex_normals(positions, faces, weighting)[0]
    expected = np.array(expected)
    np.testing.assert_allclose(normal, expected / np.linalg.norm(expected), atol=1e-12)


@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_weightings_agree_on_a_symmetric_cube_corner(weighting):
    positions, faces = weld(*_cube_arrays())
    normals = vertex_normals(positions, faces, weighting)
    np.testing.assert_allclose(np.abs(normals), 1 / math.sqrt(3), atol=1e-12)
    np.testing.assert_allclose(np.sign(normals), np.sign(positions))


def test_unreferenced_vertex_gets_the_documented_fallback():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]])
    normals = vertex_normals(positions, np.array([[0, 1, 2]]), "angle")
    np.testing.assert_array_equal(normals[3], FALLBACK_NORMAL)
    assert_unit(normals)


def test_unknown_weighting_is_a_value_error():
    with pytest.raises(ValueError, match="weighting"):
        vertex_normals(np.eye(3), np.array([[0, 1, 2]]), "cotan")


SPHERE_LEVELS = [
    ("sphere", {"segments": 16, "rings": 8}),
    ("sphere", {"segments": 32, "rings": 16}),
    ("sphere", {"segments": 64, "rings": 32}),
    ("sphere", {"segments": 128, "rings": 64}),
]
# subdivision 1 is so symmetric that every weighting is exact there
ICOSPHERE_LEVELS = [("icosphere", {"subdivisions": s}) for s in (2, 3, 4, 5)]
# max angular error (degrees) allowed at the finest level; measured values are
# roughly 20% lower.  Area weighting is the worst on a UV sphere (its bands of
# long thin triangles near the poles), angle weighting the best.
FINEST_MAX_ERROR = {
    ("sphere", "uniform"): 0.35, ("sphere", "area"): 0.6, ("sphere", "angle"): 0.03,
    ("icosphere", "uniform"): 0.15, ("icosphere", "area"): 0.2, ("icosphere", "angle"): 0.09,
}


@pytest.mark.parametrize("levels", [SPHERE_LEVELS, ICOSPHERE_LEVELS], ids=["uv", "ico"])
@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_computed_sphere_normals_converge_to_analytic(levels, weighting):
    means, maxima = [], []
    for name, params in levels:
        mesh = make_shape(name, params)
        positions, faces = weld(mesh.positions, mesh.faces)
        error = angular_error_deg(vertex_normals(positions, faces, weighting),
                                  analytic_normals(name, positions))
        means.append(error.mean())
        maxima.append(error.max())
    assert all(b < a for a, b in zip(means, means[1:], strict=False)), means
    assert all(b < a for a, b in zip(maxima, maxima[1:], strict=False)), maxima
    assert maxima[-1] < FINEST_MAX_ERROR[(levels[0][0], weighting)]


# --- angular error helper ----------------------------------------------------


def test_angular_error_of_known_angles():
    a = np.array([[1.0, 0, 0], [0, 2, 0], [1, 0, 0], [1, 0, 0]])
    b = np.array([[0.0, 1, 0], [0, 1, 0], [-3, 0, 0], [1, 1e-9, 0]])
    np.testing.assert_allclose(angular_error_deg(a, b), [90, 0, 180, math.degrees(1e-9)],
                               rtol=1e-9, atol=1e-12)


# --- weld --------------------------------------------------------------------


def test_weld_closes_uv_sphere_seam_and_poles():
    mesh = make_shape("sphere", {"segments": 16, "rings": 8})
    positions, faces = weld(mesh.positions, mesh.faces)
    assert len(positions) == 16 * 7 + 2
    assert len(faces) == len(mesh.faces)
    _assert_closed(faces)


def test_weld_merges_signed_zeros_and_drops_collapsed_faces():
    positions = np.array([[0.0, 0, 0], [-0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    faces = np.array([[0, 2, 3], [1, 2, 3], [0, 1, 2]])  # the last collapses to an edge
    new_positions, new_faces = weld(positions, faces)
    assert len(new_positions) == 3
    assert len(new_faces) == 2
    np.testing.assert_array_equal(new_positions[new_faces], positions[faces[:2]])


# --- crease splitting ----------------------------------------------------------


def _cube_arrays():
    cube = make_shape("cube", {})
    return cube.positions, cube.faces


@pytest.mark.parametrize(("crease", "count"), [(30, 24), (89.9, 24), (90, 8), (180, 8)])
def test_welded_cube_crease_vertex_counts(crease, count):
    positions, faces = weld(*_cube_arrays())
    assert len(positions) == 8
    new_positions, new_faces, normals = split_creases(positions, faces, crease, "angle")
    assert len(new_positions) == count
    assert_unit(normals)
    np.testing.assert_array_equal(new_positions[new_faces], positions[faces])


def test_cube_split_at_30_degrees_gives_face_normals():
    positions, faces = weld(*_cube_arrays())
    new_positions, new_faces, normals = split_creases(positions, faces, 30, "uniform")
    face_n, _ = face_normals(new_positions, new_faces)
    for k in range(3):
        np.testing.assert_allclose(normals[new_faces[:, k]], face_n, atol=1e-12)


@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_split_at_180_on_a_closed_smooth_mesh_equals_vertex_normals(weighting):
    mesh = make_shape("torus", {"segments": 24, "rings": 12})
    positions, faces, normals = split_creases(mesh.positions, mesh.faces, 180, weighting)
    assert len(positions) == len(mesh.positions)
    np.testing.assert_allclose(normals[faces], vertex_normals(mesh.positions, mesh.faces,
                                                              weighting)[mesh.faces], atol=1e-12)


def test_fandisk_gets_more_vertices_at_30_than_at_180(mesh_dir):
    mesh = load_mesh_file(mesh_dir / "fandisk.obj")
    positions, faces = weld(mesh.positions, mesh.faces)
    sharp = split_creases(positions, faces, 30, "angle")
    smooth = split_creases(positions, faces, 180, "angle")
    assert len(sharp[0]) > len(smooth[0]) + 100  # fandisk has long sharp feature lines
    assert len(smooth[0]) == len(positions)
    assert_unit(sharp[2])
    assert_unit(smooth[2])


def test_boundary_edges_are_sharp_but_do_not_split_a_fan():
    plane = make_shape("plane", {"subdivisions": 3})
    positions, faces, normals = split_creases(plane.positions, plane.faces, 30, "angle")
    assert len(positions) == 16
    np.testing.assert_allclose(normals, np.tile([0, 1, 0], (16, 1)), atol=1e-12)


def test_bowtie_vertex_is_split_across_its_two_fans():
    # two triangles sharing only vertex 0: no edge joins them, so vertex 0 splits
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]])
    faces = np.array([[0, 1, 2], [0, 3, 4]])
    new_positions, _, _ = split_creases(positions, faces, 180, "angle")
    assert len(new_positions) == 6


def test_oppositely_wound_neighbours_are_not_glued():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    faces = np.array([[0, 1, 2], [1, 2, 3]])  # same direction along edge 1-2
    new_positions, _, normals = split_creases(positions, faces, 180, "angle")
    assert len(new_positions) == 6
    assert_unit(normals)


def test_non_manifold_edge_is_sharp():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]])
    faces = np.array([[0, 1, 2], [1, 0, 3], [1, 0, 4]])  # edge 0-1 has three faces
    new_positions, _, _ = split_creases(positions, faces, 180, "angle")
    assert len(new_positions) == 9


def test_crease_angle_out_of_range_is_a_value_error():
    with pytest.raises(ValueError, match="crease"):
        split_creases(*_cube_arrays(), 181, "angle")


# --- degenerate input --------------------------------------------------------


def test_collinear_face_inside_a_plane_adds_no_vertex_and_no_nan():
    plane = make_shape("plane", {"subdivisions": 2})
    faces = np.concatenate([plane.faces, [[0, 1, 2]]])  # 0, 1, 2 lie on one edge row
    for weighting in WEIGHTINGS:
        positions, new_faces, normals = split_creases(plane.positions, faces, 30, weighting)
        assert len(positions) == 9
        np.testing.assert_allclose(normals, np.tile([0, 1, 0], (9, 1)), atol=1e-12)
        assert len(new_faces) == len(faces)


def test_duplicate_and_sliver_faces_give_no_nan():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 1e-9, 0], [1, 1, 1]])
    faces = np.array([[0, 1, 2], [0, 1, 2], [0, 3, 1], [1, 4, 2], [0, 0, 0]])
    for weighting in WEIGHTINGS:
        assert_unit(vertex_normals(positions, faces, weighting))
        for crease in (0, 30, 180):
            _, _, normals = split_creases(positions, faces, crease, weighting)
            assert_unit(normals)


def test_all_degenerate_mesh_gives_fallback_normals_not_nan():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [np.nan, 1, 0]])
    faces = np.array([[0, 1, 2], [2, 1, 0], [0, 3, 1]])
    for weighting in WEIGHTINGS:
        np.testing.assert_array_equal(vertex_normals(positions, faces, weighting),
                                      np.tile(FALLBACK_NORMAL, (4, 1)))
        _, _, normals = split_creases(positions, faces, 30, weighting)
        np.testing.assert_array_equal(normals, np.tile(FALLBACK_NORMAL, (len(normals), 1)))


def test_empty_mesh():
    positions, faces, normals = split_creases(np.zeros((0, 3)), np.zeros((0, 3), int), 30, "area")
    assert positions.shape == (0, 3) and faces.shape == (0, 3) and normals.shape == (0, 3)
    assert weld(np.zeros((0, 3)), np.zeros((0, 3), int))[0].shape == (0, 3)


@settings(max_examples=60, deadline=None)
@given(
    positions=hnp.arrays(np.float64, st.tuples(st.integers(3, 12), st.just(3)),
                         elements=st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, 2.0, np.nan])),
    data=st.data(),
    crease=st.floats(0, 180),
    weighting=st.sampled_from(WEIGHTINGS),
)
def test_random_small_meshes_never_give_nan(positions, data, crease, weighting):
    count = len(positions)
    faces = data.draw(hnp.arrays(np.int64, st.tuples(st.integers(1, 20), st.just(3)),
                                 elements=st.integers(0, count - 1)))
    assert_unit(vertex_normals(positions, faces, weighting))
    new_positions, new_faces, normals = split_creases(positions, faces, crease, weighting)
    assert_unit(normals)
    np.testing.assert_array_equal(new_positions[new_faces], positions[faces])
    welded, welded_faces = weld(positions, faces)
    assert len(welded_faces) <= len(faces)


# --- connected components and speed --------------------------------------------


def test_connected_components_of_a_shuffled_chain_and_isolated_nodes():
    rng = np.random.default_rng(1)
    chain = rng.permutation(5000)
    edges = rng.permutation(4999)
    labels = connected_components(5003, chain[edges], chain[edges + 1])
    assert np.all(labels[:5000] == 0)
    np.testing.assert_array_equal(labels[5000:], [5000, 5001, 5002])


@pytest.mark.slow
def test_weld_and_split_a_large_soup_back_into_the_mesh():
    """About 330k faces as a soup of 1M corners weld back to the icosphere's vertices, and a
    smooth sphere splits nothing at 30 degrees (how fast: `shadelab bench normals`)."""
    mesh = make_shape("icosphere", {"subdivisions": 7})
    soup = mesh.positions[mesh.faces].reshape(-1, 3)
    positions, faces = weld(soup, np.arange(len(soup)).reshape(-1, 3))
    positions, faces, normals = split_creases(positions, faces, 30, "angle")
    assert len(positions) == len(mesh.positions) and len(faces) == len(mesh.faces)
    np.testing.assert_array_equal(positions[faces], soup.reshape(-1, 3, 3))
    assert_unit(normals)


def _assert_closed(faces: np.ndarray) -> None:
    """Every directed edge appears once and its reverse once: closed and consistently wound."""
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    keys = {tuple(e) for e in directed.tolist()}
    assert len(keys) == len(directed)
    assert all((b, a) in keys for a, b in keys)


def test_preparing_drops_unused_vertices_and_renumbers_in_order():
    """Vertices no face uses are dropped and the rest keep their order (a face's corners
    are renumbered by rank, as np.unique's inverse would), the positions unchanged."""
    from app.geometry.mesh import Mesh, prepare_mesh

    rng = np.random.default_rng(5)
    positions = rng.normal(size=(40, 3))
    faces = rng.choice(np.arange(0, 40, 3), size=(25, 3))
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])
                  & (faces[:, 0] != faces[:, 2])]
    normals = positions / np.linalg.norm(positions, axis=1, keepdims=True)
    out = prepare_mesh(Mesh(positions, faces, normals), "file", "uniform", 30.0, "test")
    used, inverse = np.unique(faces, return_inverse=True)
    assert np.array_equal(out.positions, positions[used])
    assert np.array_equal(out.faces, inverse.reshape(-1, 3))
    assert np.allclose(out.normals, normals[used])
