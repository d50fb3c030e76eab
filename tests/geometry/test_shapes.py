"""Built-in shapes with analytic normals (app/geometry/shapes.py)."""

import math

import numpy as np
import pytest

from app.geometry.normals import face_normals, weld
from app.geometry.shapes import BUILTIN_PARAMS, ShapeParamError, analytic_normals, make_shape

CLOSED = ["sphere", "icosphere", "cube", "cylinder", "cone", "torus"]


@pytest.mark.parametrize("name", list(BUILTIN_PARAMS))
def test_shape_is_finite_centred_with_unit_normals_and_real_faces(name):
    mesh = make_shape(name, {})
    assert mesh.positions.dtype == np.float64 and mesh.faces.dtype == np.int64
    assert np.all(np.isfinite(mesh.positions))
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-12)
    assert mesh.faces.min() == 0 and mesh.faces.max() == len(mesh.positions) - 1
    _, double_area = face_normals(mesh.positions, mesh.faces)
    assert np.all(double_area > 0)
    np.testing.assert_allclose(mesh.positions.min(axis=0), -mesh.positions.max(axis=0),
                               atol=1e-12)
    assert mesh.name == name


@pytest.mark.parametrize("name", list(BUILTIN_PARAMS))
def test_winding_is_counter_clockwise_outward(name):
    # the geometric face normal agrees with the analytic normals at all three corners
    mesh = make_shape(name, {})
    face_n, _ = face_normals(mesh.positions, mesh.faces)
    for k in range(3):
        cos = np.einsum("ij,ij->i", face_n, mesh.normals[mesh.faces[:, k]])
        assert cos.min() > 0.5, f"corner {k}: min cos {cos.min()}"


@pytest.mark.parametrize("name", CLOSED)
def test_closed_shapes_weld_into_a_closed_consistently_wound_surface(name):
    mesh = make_shape(name, {})
    _, faces = weld(mesh.positions, mesh.faces)
    assert len(faces) == len(mesh.faces)
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    keys = {tuple(e) for e in directed.tolist()}
    assert len(keys) == len(directed)  # no edge used twice in the same direction
    assert all((b, a) in keys for a, b in keys)  # every edge has its twin


@pytest.mark.parametrize("name", CLOSED)
def test_closed_shapes_enclose_the_origin_with_positive_volume(name):
    mesh = make_shape(name, {})
    v0, v1, v2 = (mesh.positions[mesh.faces[:, k]] for k in range(3))
    volume = np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6.0
    expected = {"sphere": 4 / 3 * math.pi, "icosphere": 4 / 3 * math.pi, "cube": 8.0,
                "cylinder": 2 * math.pi, "cone": 2 * math.pi / 3,
                "torus": 2 * math.pi**2 * 1.0 * 0.35**2}[name]
    assert volume == pytest.approx(expected, rel=0.02)


def test_sphere_grid_counts_and_normals_equal_positions():
    mesh = make_shape("sphere", {"segments": 12, "rings": 6})
    assert len(mesh.positions) == 13 * 7
    assert len(mesh.faces) == 12 * (2 * 6 - 2)
    np.testing.assert_array_equal(mesh.normals, mesh.positions)
    np.testing.assert_allclose(np.linalg.norm(mesh.positions, axis=1), 1.0, atol=1e-15)


def test_sphere_defaults_fill_missing_parameters():
    mesh = make_shape("sphere", {"segments": 8})
    assert len(mesh.positions) == 9 * (32 + 1)  # docs/scene-format.md: rings defaults to 32


@pytest.mark.parametrize("level", [0, 1, 2, 3])
def test_icosphere_counts_and_radius(level):
    mesh = make_shape("icosphere", {"subdivisions": level})
    assert len(mesh.faces) == 20 * 4**level
    assert len(mesh.positions) == 10 * 4**level + 2  # Euler: V - E + F = 2
    np.testing.assert_allclose(np.linalg.norm(mesh.positions, axis=1), 1.0, atol=1e-15)


def test_cube_has_24_vertices_with_axis_face_normals():
    mesh = make_shape("cube", {})
    assert mesh.positions.shape == (24, 3) and mesh.faces.shape == (12, 3)
    np.testing.assert_array_equal(np.abs(mesh.positions), 1.0)
    assert sorted(map(tuple, np.unique(mesh.normals, axis=0).tolist())) == sorted(
        map(tuple, np.concatenate([np.eye(3), -np.eye(3)]).tolist()))
    # each vertex lies on the face its normal names
    np.testing.assert_array_equal(np.einsum("ij,ij->i", mesh.positions, mesh.normals), 1.0)


def test_cylinder_side_and_cap_normals():
    mesh = make_shape("cylinder", {"segments": 8})
    side = np.abs(mesh.normals[:, 1]) < 0.5
    assert side.sum() == 16
    np.testing.assert_allclose(mesh.normals[side], mesh.positions[side] * [1, 0, 1], atol=1e-15)
    caps = ~side
    assert caps.sum() == 2 * 9  # centre plus its own copy of the ring, per cap
    np.testing.assert_array_equal(mesh.normals[caps][:, 1], np.sign(mesh.positions[caps][:, 1]))
    np.testing.assert_allclose(np.abs(mesh.positions[:, 1]), 1.0)


def test_cone_side_normals_are_perpendicular_to_the_slant_and_apex_is_per_segment():
    segments = 10
    mesh = make_shape("cone", {"segments": segments})
    apex = mesh.positions[:, 1] == 1.0
    assert apex.sum() == segments
    apex_normals = mesh.normals[apex]
    assert len(np.unique(apex_normals.round(12), axis=0)) == segments
    side = (mesh.normals[:, 1] > 0) & ~apex
    assert side.sum() == segments
    base = mesh.positions[side]
    slant = np.array([0.0, 1, 0]) - base  # from a base vertex up to the apex
    np.testing.assert_allclose(np.einsum("ij,ij->i", slant, mesh.normals[side]), 0.0, atol=1e-12)
    np.testing.assert_allclose(mesh.normals[side][:, 1], 0.5 / math.sqrt(1.25))
    cap = mesh.normals[:, 1] == -1.0
    assert cap.sum() == segments + 1


def test_torus_normals_match_the_analytic_formula():
    params = {"major_radius": 2.0, "minor_radius": 0.5, "segments": 16, "rings": 8}
    mesh = make_shape("torus", params)
    assert len(mesh.positions) == 16 * 8 and len(mesh.faces) == 2 * 16 * 8
    np.testing.assert_allclose(analytic_normals("torus", mesh.positions, params), mesh.normals,
                               atol=1e-12)
    radial = np.linalg.norm(mesh.positions[:, [0, 2]], axis=1)
    assert radial.min() == pytest.approx(1.5) and radial.max() == pytest.approx(2.5)
    assert np.abs(mesh.positions[:, 1]).max() == pytest.approx(0.5)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_plane_grid_faces_plus_y(n):
    mesh = make_shape("plane", {"subdivisions": n})
    assert len(mesh.positions) == (n + 1) ** 2 and len(mesh.faces) == 2 * n * n
    np.testing.assert_array_equal(mesh.positions[:, 1], 0.0)
    face_n, double_area = face_normals(mesh.positions, mesh.faces)
    np.testing.assert_allclose(face_n, np.tile([0, 1, 0], (len(mesh.faces), 1)), atol=1e-15)
    assert double_area.sum() / 2 == pytest.approx(4.0)


def test_analytic_normals_of_sphere_scale_free():
    positions = np.array([[0.0, 3, 0], [1, 1, 0]])
    np.testing.assert_allclose(analytic_normals("sphere", positions),
                               [[0, 1, 0], [1 / math.sqrt(2), 1 / math.sqrt(2), 0]])


def test_analytic_normals_unknown_shape():
    with pytest.raises(ValueError, match="cube"):
        analytic_normals("cube", np.zeros((1, 3)))


@pytest.mark.parametrize(
    ("name", "params", "param", "message"),
    [
        ("sphere", {"segments": 2}, "segments", "segments must be an integer from 3"),
        ("sphere", {"rings": 1}, "rings", "rings must be an integer from 2"),
        ("sphere", {"segments": 3.5}, "segments", "integer"),
        ("sphere", {"segments": True}, "segments", "integer"),
        ("sphere", {"segments": "64"}, "segments", "integer"),
        ("icosphere", {"subdivisions": 9}, "subdivisions", "from 0 to 8"),
        ("torus", {"minor_radius": -0.1}, "minor_radius", "positive number"),
        ("torus", {"major_radius": float("nan")}, "major_radius", "positive number"),
        ("torus", {"minor_radius": 1.5}, "minor_radius", "smaller than major_radius"),
        ("cube", {"segments": 8}, "segments", "unknown parameter 'segments' for cube"),
        ("sphere", {"radius": 2}, "radius", "expected: segments, rings"),
    ],
)
def test_bad_parameters_raise_value_error_naming_the_parameter(name, params, param, message):
    with pytest.raises(ValueError, match=message) as info:
        make_shape(name, params)
    assert isinstance(info.value, ShapeParamError)
    assert info.value.param == param


def test_unknown_shape_name():
    with pytest.raises(ShapeParamError, match="unknown shape 'dodecahedron'") as info:
        make_shape("dodecahedron", {})
    assert info.value.param is None


def test_integer_like_numpy_values_are_accepted():
    mesh = make_shape("sphere", {"segments": np.int64(5), "rings": 3})
    assert len(mesh.positions) == 6 * 4
