"""Hostile geometry: values float32 cannot carry, a view too narrow to rasterise, repeated
and degenerate faces, numpy warnings, and messages that quote what the user wrote.

Oracles are independent of the code under test: the limits as numbers, face sets
computed here in plain Python, and a render of the same surface written once.
"""

import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from app.errors import one_line
from app.geometry.mesh_io import load_mesh_file
from app.render.request import TARGETS, DrawRequest
from tests.support.cli import python, shadelab
from tests.support.hostile import SMALL, assert_one_line_error

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

WARNINGS_ARE_ERRORS = {**os.environ, "PYTHONWARNINGS": "error::RuntimeWarning"}


def render_mesh(tmp_path: Path, mesh: str, *extra: str, keys: str = "", **kw):
    scene = tmp_path / "scene.toml"
    scene.write_text(f'[[object]]\nmesh = "{mesh}"\n{keys}')
    return shadelab("render", str(scene), *SMALL, "--out", "out.png", "--force", *extra,
                    cwd=tmp_path, env=WARNINGS_ARE_ERRORS, **kw)


def triangle_obj(path: Path, v: float) -> Path:
    path.write_text(f"v 0 0 0\nv {v!r} 0 0\nv 0 {v!r} 0\nf 1 2 3\n")
    return path


def glb_with_node_scale(path: Path, scale: float) -> Path:
    """A one-triangle GLB written by hand (not by trimesh, the reader under test)."""
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0, "scale": [scale] * 3}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]}],
           "bufferViews": [{"buffer": 0, "byteLength": len(positions)}],
           "buffers": [{"byteLength": len(positions)}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    chunks += struct.pack("<II", len(positions), 0x004E4942) + positions
    path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks)
    return path


# ------------------------------------------------------------------ float32's range


@pytest.mark.parametrize("v", [1e300, 3e38, 1.0000001e30])
def test_mesh_coordinates_beyond_the_contract_limit_are_refused(tmp_path, v):
    triangle_obj(tmp_path / "big.obj", v)
    r = render_mesh(tmp_path, "big.obj")
    assert_one_line_error(r, "big.obj", f"{v:.3g}", "±1e+30 limit")
    assert not (tmp_path / "out.png").exists()


def test_coordinates_at_the_limit_render(tmp_path):
    triangle_obj(tmp_path / "edge.obj", 1e30)
    r = render_mesh(tmp_path, "edge.obj")
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_coordinates_too_small_for_float32_are_refused_not_called_degenerate(tmp_path):
    triangle_obj(tmp_path / "tiny.obj", 1e-300)
    r = render_mesh(tmp_path, "tiny.obj")
    assert_one_line_error(r, "tiny.obj", "1e-300", "below the 1e-30")


def test_a_gltf_node_scale_beyond_the_limit_is_refused(tmp_path):
    glb_with_node_scale(tmp_path / "huge.glb", 1e39)
    assert_one_line_error(render_mesh(tmp_path, "huge.glb"), "huge.glb", "1e+39", "±1e+30")
    glb_with_node_scale(tmp_path / "fine.glb", 1e20)
    r = render_mesh(tmp_path, "fine.glb")
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_a_builtin_whose_radius_overflows_names_the_scene_key(tmp_path):
    r = render_mesh(tmp_path, "torus", keys="major_radius = 1e300\nminor_radius = 1e299\n")
    assert_one_line_error(r, "scene.toml: object[0] (torus)", "±1e+30 limit")


# ------------------------------------------------------------------ narrow views


def test_a_narrow_view_within_the_documented_ratio_has_no_holes(renderer):
    """The oracle: a cube face seen head-on through a 0.001° view (its triangles ~3e4 view
    widths across; narrower views: tests/render/test_narrow_views.py) covers every pixel."""
    from app.scene.parse import parse_scene

    renderer.load(parse_scene({"camera": {"eye": [0.3, 0.2, 4.0], "target": [0.3, 0.2, 0.0],
                                          "fov_y": 1e-3, "near": 1.0, "far": 10.0},
                               "object": [{"mesh": "cube"}]}))
    for mode in ("flat", "gouraud", "phong"):
        shot = renderer.render(DrawRequest(mode, (64, 64), outputs={TARGETS}))
        assert shot.covered.all(), mode


# ------------------------------------------------------------------ repeated faces


def _corner_sets(path: Path) -> set:
    mesh = load_mesh_file(path)
    return {frozenset(map(tuple, mesh.positions[f])) for f in mesh.faces}


def test_duplicated_faces_of_opposite_winding_are_drawn_once(tmp_path):
    quad = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
    (tmp_path / "once.obj").write_text(quad + "f 1 2 3\nf 1 3 4\n")
    # the same two faces again, reversed; a degenerate one (two corners at one place)
    (tmp_path / "twice.obj").write_text(quad + "v 1 1 0\nf 1 2 3\nf 1 3 4\nf 3 2 1\nf 4 3 1\nf 1 3 5\n")
    assert len(load_mesh_file(tmp_path / "twice.obj").faces) == 2
    images = []
    for name in ("once", "twice"):
        r = render_mesh(tmp_path, f"{name}.obj", "--mode", "phong",
                        keys='[camera]\neye = [0.2, 0.3, 3.0]\n')
        assert r.returncode == 0, r.stderr
        images.append((tmp_path / "out.png").read_bytes())
        if name == "twice":
            notes = r.stderr.strip().splitlines()
            assert notes == ["shadelab: note: " + str(tmp_path / "twice.obj") + ": dropped 2 "
                             "duplicated and 1 degenerate faces of 5 (each surface is drawn once)"]
    assert images[0] == images[1]


def test_the_shared_bunny_keeps_each_surface_once(mesh_dir, tmp_path):
    """Oracle: the file's faces as sets of corner positions, deduplicated here."""
    import trimesh

    raw = trimesh.load(mesh_dir / "bunny.ply", process=False)
    distinct = {frozenset(map(tuple, np.asarray(raw.vertices)[f])) for f in np.asarray(raw.faces)}
    assert len(raw.faces) - len(distinct) == 87
    assert _corner_sets(mesh_dir / "bunny.ply") == distinct
    assert len(load_mesh_file(mesh_dir / "bunny.ply").faces) == len(distinct)
    r = render_mesh(tmp_path, str(mesh_dir / "bunny.ply"))
    assert r.returncode == 0 and r.stderr.count("\n") == 1 and "dropped 87 duplicated" in r.stderr


# ------------------------------------------------------------------ numpy warnings


@pytest.mark.parametrize("obj", [
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1e300 1e300 0\nvn 0 0 1e-320\nvn nan 0 1\nf 1//1 2//2 3//3\n",
    "v 0 0 0\nv 1e30 0 0\nv 0 1e30 0\nv nan 0 0\nf 1 2 3\nf 1 2 4\n",
])
@pytest.mark.parametrize("keys", ["", "scale = [1e30, 1e30, 1e30]\n", "scale = [1e-30, 1e-30, 1e-30]\n",
                                  'normals = "computed"\n'])
def test_extreme_values_raise_no_numpy_warning(tmp_path, obj, keys):
    (tmp_path / "m.obj").write_text(obj)
    r = render_mesh(tmp_path, "m.obj", "--mode", "all", keys=keys)
    assert r.returncode == 0 and "Warning" not in r.stderr and "Traceback" not in r.stderr, r.stderr


# ------------------------------------------------------------------ messages


@pytest.mark.parametrize("content, words", [
    (b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\n"
     b"property float y\nproperty float z\nelement face 50\nproperty list uchar int vertex_indices\n"
     b"end_header\n" + b"\0" * 40, ("bad.ply", "count of 100 needs 1,200 bytes", "truncated")),
])
def test_malformed_files_say_what_is_wrong_not_the_library_internals(tmp_path, content, words):
    (tmp_path / "bad.ply").write_bytes(content)
    r = render_mesh(tmp_path, "bad.ply")
    assert_one_line_error(r, *words)
    assert "Trimesh" not in r.stderr and "sequence" not in r.stderr


def test_gltf_errors_say_what_is_wrong(tmp_path):
    (tmp_path / "refs.gltf").write_text(json.dumps({
        "asset": {"version": "2.0"}, "meshes": [{"primitives": [{"attributes": {"POSITION": 5}}]}]}))
    r = render_mesh(tmp_path, "refs.gltf")
    assert_one_line_error(r, "refs.gltf", "malformed")
    assert "variable" not in r.stderr
    (tmp_path / "out.gltf").write_text(json.dumps({
        "asset": {"version": "2.0"}, "buffers": [{"uri": "../../etc/passwd", "byteLength": 10}]}))
    r = render_mesh(tmp_path, "out.gltf")
    assert_one_line_error(r, "out.gltf", "../../etc/passwd", "outside the file's folder")
    assert "FilePathResolver" not in r.stderr


def test_a_huge_value_in_a_message_is_cut_and_nul_is_escaped(tmp_path):
    scene = tmp_path / "arr.toml"
    scene.write_text('[[object]]\nmesh = "sphere"\nsegments = [' + ",".join(["1"] * 200_000) + "]\n")
    r = shadelab("render", str(scene), *SMALL, cwd=tmp_path)
    assert_one_line_error(r, "arr.toml", "object[0].segments")
    assert len(r.stderr) < 600
    scene.write_text('[[object]]\nmesh = "a\\u0000b\\u001b[2J"\n')
    r = shadelab("render", str(scene), *SMALL, cwd=tmp_path)
    assert_one_line_error(r, "arr.toml", "\\x00", "\\x1b")
    assert "\0" not in r.stderr and "\x1b" not in r.stderr


def test_one_line_escapes_and_caps():
    assert one_line("a\nb\0c\x1b") == "a b\\x00c\\x1b"
    long = one_line("x" * 10_000)
    assert len(long) <= 400 and long.endswith("(10000 chars)")


def test_the_cli_runs_clean_in_process_with_warnings_as_errors(tmp_path):
    code = ("import warnings, sys; warnings.simplefilter('error', RuntimeWarning); "
            "from app.cli import main; sys.exit(main(sys.argv[1:]))")
    r = python(code, "render", *SMALL, "--mode", "all", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
