"""Mesh files (app/geometry/mesh_io.py) and the resolution of normal options (app/geometry/mesh.py)."""

import math

import numpy as np
import pytest
import trimesh

from app.errors import MeshError
from app.geometry.mesh import Mesh, prepare_mesh
from app.geometry.mesh_io import load_mesh_file
from app.geometry.normals import face_normals, weld

# face counts from assets/meshes/SOURCES.md
# Faces as loaded: bunny.ply holds 16301, of which 87 repeat an earlier face's corners
# (83 in the opposite winding) and are dropped (tests/hostile/test_meshes.py).
EXPECTED_FACES = {
    "bunny.ply": 16214, "fandisk.obj": 5750, "featuretype.STL": 3476, "suzanne.ply": 968,
    "monkey.glb": 968, "teapot.stl": 894, "torus.STL": 8700, "quadknot.obj": 2880,
    "rabbit.obj": 1252, "fuze.obj": 1000, "Duck.glb": 4212, "busted.STL": 3878,
    "soup.stl": 100, "7_8ths_cube.stl": 24,
}


def assert_unit(normals: np.ndarray) -> None:
    assert np.all(np.isfinite(normals))
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-9)


# --- the shared meshes -------------------------------------------------------


def test_every_shared_file_loads_or_gives_mesh_error(mesh_dir):
    loaded = 0
    for path in sorted(mesh_dir.iterdir()):
        try:
            mesh = load_mesh_file(path)
        except MeshError as exc:  # anything else fails the test
            assert str(path) in str(exc)
            continue
        loaded += 1
        assert len(mesh.faces) >= 1
        assert np.all(np.isfinite(mesh.positions))
        for mode, crease in (("auto", 180.0), ("computed", 30.0)):
            prepared = prepare_mesh(mesh, mode, "angle", crease, str(path))
            assert_unit(prepared.normals)
            assert np.all(np.isfinite(prepared.positions))
    assert loaded >= len(EXPECTED_FACES)


@pytest.mark.parametrize(("name", "faces"), sorted(EXPECTED_FACES.items()))
def test_shared_files_have_the_documented_face_counts(mesh_dir, name, faces):
    assert len(load_mesh_file(mesh_dir / name).faces) == faces


@pytest.mark.parametrize(
    ("name", "has_normals"),
    [("fandisk.obj", True), ("suzanne.ply", True), ("monkey.glb", True), ("Duck.glb", True),
     ("bunny.ply", False), ("teapot.stl", False), ("featuretype.STL", False)],
)
def test_file_normals_are_read_only_when_the_file_has_them(mesh_dir, name, has_normals):
    mesh = load_mesh_file(mesh_dir / name)
    assert (mesh.normals is not None) == has_normals


def test_ply_normals_and_vertex_order_survive_as_written(mesh_dir):
    mesh = load_mesh_file(mesh_dir / "suzanne.ply")
    # first vertex line of the file: x y z nx ny nz s t
    np.testing.assert_allclose(mesh.positions[0], [0.468750, 1.510122, 0.714372])
    np.testing.assert_allclose(mesh.normals[0], [0.664993, -0.200752, 0.719363])


def test_the_same_model_as_ply_and_glb_has_the_same_triangles(mesh_dir):
    ply = load_mesh_file(mesh_dir / "suzanne.ply")
    glb = load_mesh_file(mesh_dir / "monkey.glb")
    ply_area = face_normals(ply.positions, ply.faces)[1].sum()
    glb_area = face_normals(glb.positions, glb.faces)[1].sum()
    assert glb_area == pytest.approx(ply_area, rel=1e-3)


def test_stl_soups_weld_as_documented(mesh_dir):
    cube = load_mesh_file(mesh_dir / "7_8ths_cube.stl")
    assert cube.normals is None and len(cube.positions) == 3 * len(cube.faces)
    # 7 outer corners, 3 edge midpoints, 3 face centres and the cube centre
    assert len(prepare_mesh(cube, "computed", "angle", 180, "c").positions) == 14
    # at 30 degrees every planar region keeps its own copies: 3*4 + 3*6 + 3*4
    assert len(prepare_mesh(cube, "computed", "angle", 30, "c").positions) == 42
    busted = load_mesh_file(mesh_dir / "busted.STL")
    _, faces = weld(busted.positions, busted.faces)
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # "welds to a closed mesh"


def test_loading_never_asks_trimesh_to_compute_normals(mesh_dir, monkeypatch):
    # the property computes normals when none are cached; the loaders only set them
    original = trimesh.Trimesh.vertex_normals

    def refuse(self):
        raise AssertionError("trimesh was asked to compute vertex normals")

    monkeypatch.setattr(trimesh.Trimesh, "vertex_normals", property(refuse, original.fset))
    for name in ("bunny.ply", "teapot.stl", "fandisk.obj", "monkey.glb", "Duck.glb"):
        load_mesh_file(mesh_dir / name)


# --- small files written here ------------------------------------------------


TRIANGLE_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


def test_obj_vn_are_taken_as_given(tmp_path):
    path = tmp_path / "tilted.obj"
    path.write_text(TRIANGLE_OBJ + "vn 0 0.6 0.8\nvn 0 0 1\nvn 0.6 0 0.8\nf 1//1 2//2 3//3\n")
    mesh = load_mesh_file(path)
    np.testing.assert_allclose(mesh.normals, [[0, 0.6, 0.8], [0, 0, 1], [0.6, 0, 0.8]])
    assert mesh.name == "tilted"


def test_obj_without_vn_has_no_normals(tmp_path):
    path = tmp_path / "plain.obj"
    path.write_text(TRIANGLE_OBJ + "f 1 2 3\n")
    assert load_mesh_file(path).normals is None


def test_obj_with_a_latin1_comment_loads(tmp_path):
    path = tmp_path / "latin1.obj"
    path.write_bytes("# café\n".encode("latin-1") + (TRIANGLE_OBJ + "f 1 2 3\n").encode())
    assert len(load_mesh_file(path).faces) == 1


def test_off_and_ascii_ply_with_normals(tmp_path):
    off = tmp_path / "quad.off"
    off.write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n")
    assert len(load_mesh_file(off).faces) == 2  # the quad is triangulated
    ply = tmp_path / "tri.ply"
    ply.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                   "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                   "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                   "0 0 0 0 0 2\n1 0 0 0 0 2\n0 1 0 0 0 2\n3 0 1 2\n")
    np.testing.assert_allclose(load_mesh_file(ply).normals, np.tile([0, 0, 2.0], (3, 1)))


@pytest.mark.parametrize("binary", [True, False])
def test_stl_written_here_is_a_soup_welded_before_normals(tmp_path, binary):
    """A cube written as STL (ASCII and binary): 36 corners, no vertex normals; welded
    by position it has the 8 corners, split at 30 degrees the cube's 24."""
    box = trimesh.creation.box()
    path = tmp_path / "cube.stl"
    path.write_bytes(trimesh.exchange.stl.export_stl(box) if binary
                     else trimesh.exchange.stl.export_stl_ascii(box).encode())
    soup = load_mesh_file(path)
    assert soup.normals is None and len(soup.positions) == 36 and len(soup.faces) == 12
    assert len(prepare_mesh(soup, "auto", "angle", 180, "c").positions) == 8
    smooth = prepare_mesh(soup, "computed", "angle", 30, "c")
    assert len(smooth.positions) == 24
    assert_unit(smooth.normals)


def _glb_scene(with_normals: bool, transform: np.ndarray) -> trimesh.Scene:
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    normals = np.tile([0.0, 0, 1], (3, 1)) if with_normals else None
    mesh = trimesh.Trimesh(positions, [[0, 1, 2]], vertex_normals=normals, process=False)
    scene = trimesh.Scene()
    scene.add_geometry(mesh, transform=transform)
    return scene


def test_glb_without_normals_has_none(tmp_path):
    path = tmp_path / "bare.glb"
    path.write_bytes(_glb_scene(False, np.eye(4)).export(file_type="glb"))
    mesh = load_mesh_file(path)
    assert mesh.normals is None and len(mesh.faces) == 1


@pytest.mark.parametrize("mirror", [False, True])
def test_glb_node_transform_moves_positions_and_normals(tmp_path, mirror):
    # rotate 90 degrees about x (+z goes to +y), scale 2, translate, optionally mirror x
    transform = np.diag([-2.0 if mirror else 2.0, 2, 2, 1])
    transform[:3, :3] = transform[:3, :3] @ np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
    transform[:3, 3] = [5, 0, 0]
    path = tmp_path / "moved.glb"
    path.write_bytes(_glb_scene(True, transform).export(file_type="glb"))
    mesh = load_mesh_file(path)
    np.testing.assert_allclose(mesh.positions[0], [5, 0, 0], atol=1e-6)
    np.testing.assert_allclose(mesh.positions[1], [3 if mirror else 7, 0, 0], atol=1e-6)
    prepared = prepare_mesh(mesh, "file", "angle", 30, str(path))
    np.testing.assert_allclose(prepared.normals, np.tile([0, 1, 0], (3, 1)), atol=1e-6)
    face_n, _ = face_normals(prepared.positions, prepared.faces)
    np.testing.assert_allclose(face_n, [[0, 1, 0]], atol=1e-6)  # a mirror must not flip it


def test_multiple_glb_nodes_are_concatenated(tmp_path):
    scene = _glb_scene(True, np.eye(4))
    shifted = np.eye(4)
    shifted[:3, 3] = [0, 0, 3]
    scene.add_geometry(trimesh.Trimesh([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]],
                                       process=False), transform=shifted)
    path = tmp_path / "two.glb"
    path.write_bytes(scene.export(file_type="glb"))
    mesh = load_mesh_file(path)
    assert len(mesh.faces) == 2 and len(mesh.positions) == 6
    assert sorted(set(mesh.positions[:, 2].round(6))) == [0.0, 3.0]
    # one part without normals: its rows are zero and prepare_mesh computes them
    prepared = prepare_mesh(mesh, "auto", "angle", 30, str(path))
    np.testing.assert_allclose(prepared.normals, np.tile([0, 0, 1.0], (6, 1)), atol=1e-6)


BAD_FILES = {
    "empty.obj": b"",
    "empty.stl": b"",
    "empty.glb": b"",
    "garbage.obj": bytes(range(256)) * 4,
    "garbage.ply": bytes(range(256)) * 4,
    "garbage.stl": bytes(range(256)) * 4,
    "garbage.glb": bytes(range(256)) * 4,
    "garbage.off": bytes(range(256)) * 4,
    "points.obj": TRIANGLE_OBJ.encode(),
    "lines.obj": (TRIANGLE_OBJ + "l 1 2 3\n").encode(),
    "nan.obj": b"v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
    "index.obj": (TRIANGLE_OBJ + "f 1 2 9\n").encode(),
    "header.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n",
    "cube.xyz": b"0 0 0\n",
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_files_raise_mesh_error_naming_the_file(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(BAD_FILES[name])
    with pytest.raises(MeshError) as info:
        load_mesh_file(path)
    assert info.value.source == str(path)
    assert str(info.value).startswith(f"{path}: ")
    assert "\n" not in str(info.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(MeshError, match="no such mesh file"):
        load_mesh_file(tmp_path / "nope.obj")
    (tmp_path / "dir.obj").mkdir()
    with pytest.raises(MeshError, match=r"not a regular file \(a folder\)"):
        load_mesh_file(tmp_path / "dir.obj")


def test_unsupported_extension_lists_the_supported_ones(tmp_path):
    path = tmp_path / "model.fbx"
    path.write_bytes(b"x")
    with pytest.raises(MeshError, match=r"unsupported mesh format '\.fbx'.*\.obj"):
        load_mesh_file(path)


# --- prepare_mesh --------------------------------------------------------------


def _triangle(normals=None) -> Mesh:
    return Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]]), normals)


def test_file_mode_requires_normals():
    with pytest.raises(MeshError, match="no vertex normals") as info:
        prepare_mesh(_triangle(), "file", "angle", 30, "model.stl")
    assert info.value.source == "model.stl"


def test_auto_keeps_file_normals_renormalised_and_computed_ignores_them():
    given = np.array([[0.0, 0.6, 0.8], [0, 0, 2], [0.6, 0, 0.8]])
    auto = prepare_mesh(_triangle(given), "auto", "angle", 30, "t")
    np.testing.assert_allclose(auto.normals, [[0, 0.6, 0.8], [0, 0, 1], [0.6, 0, 0.8]])
    computed = prepare_mesh(_triangle(given), "computed", "angle", 30, "t")
    np.testing.assert_allclose(computed.normals, np.tile([0, 0, 1.0], (3, 1)))


def test_zero_and_non_finite_file_normals_are_replaced_by_computed_ones():
    given = np.array([[0.0, 0, 0], [np.nan, 0, 1], [0, 0, -3]])
    prepared = prepare_mesh(_triangle(given), "file", "uniform", 30, "t")
    np.testing.assert_allclose(prepared.normals, [[0, 0, 1], [0, 0, 1], [0, 0, -1]])


def test_auto_without_normals_welds_and_splits():
    cube = Mesh(*_soup_of(_unit_cube()), None)
    assert len(prepare_mesh(cube, "auto", "area", 30, "c").positions) == 24
    assert len(prepare_mesh(cube, "auto", "area", 180, "c").positions) == 8


def test_faces_touching_nan_positions_are_dropped_with_their_vertices():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [np.nan, 1, 0]])
    mesh = Mesh(positions, np.array([[0, 1, 2], [1, 3, 2]]), np.tile([0, 0, 1.0], (4, 1)))
    for mode in ("auto", "computed"):
        prepared = prepare_mesh(mesh, mode, "angle", 30, "t")
        assert len(prepared.faces) == 1 and len(prepared.positions) == 3
        assert np.all(np.isfinite(prepared.positions))
        assert_unit(prepared.normals)


def test_no_usable_triangle_is_a_mesh_error():
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [np.nan, 0, 0]])
    mesh = Mesh(positions, np.array([[0, 1, 2], [0, 3, 1]]), None)
    with pytest.raises(MeshError, match="no non-degenerate triangles") as info:
        prepare_mesh(mesh, "auto", "angle", 30, "flat.obj")
    assert info.value.source == "flat.obj"


@pytest.mark.parametrize(
    ("normals", "weighting", "crease"),
    [("smooth", "angle", 30), ("auto", "cotan", 30), ("auto", "angle", 200)],
)
def test_bad_options_are_value_errors(normals, weighting, crease):
    with pytest.raises(ValueError):
        prepare_mesh(_triangle(), normals, weighting, crease, "t")


def test_mesh_rejects_mismatched_normals():
    with pytest.raises(ValueError, match="normals"):
        Mesh(np.zeros((3, 3)), np.array([[0, 1, 2]]), np.zeros((2, 3)))


def _unit_cube():
    from app.geometry.shapes import make_shape

    cube = make_shape("cube", {})
    return cube.positions, cube.faces


def _soup_of(arrays):
    positions, faces = arrays
    soup = positions[faces].reshape(-1, 3)
    return soup, np.arange(len(soup)).reshape(-1, 3)


def test_prepared_cube_normals_are_exact():
    prepared = prepare_mesh(Mesh(*_soup_of(_unit_cube()), None), "computed", "angle", 180, "c")
    np.testing.assert_allclose(np.abs(prepared.normals), 1 / math.sqrt(3), atol=1e-12)


def test_mesh_rejects_arrays_that_are_not_rows_of_three():
    with pytest.raises(ValueError, match="positions must be an"):
        Mesh(np.zeros((3, 2)), np.array([[0, 1, 2]]), None)
