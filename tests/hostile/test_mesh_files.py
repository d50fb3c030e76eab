"""Hostile mesh files: counts and lengths that lie, references to special or huge files, and
scene graphs that multiply one mesh.

The files are written here byte by byte (not by trimesh, the reader under test); each lie
must be a one-line error naming the file and what lies, each reference is read only as a
regular, size-limited file, and the memory estimate counts a glTF's node instances.
"""

import base64
import json
import os
import struct

import numpy as np
import pytest

from tests.support.cli import shadelab
from tests.support.hostile import SMALL, assert_one_line_error

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

QUAD = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)


def render(tmp_path, name: str, *extra: str):
    return shadelab("render", name, *SMALL, "--out", "out.png", *extra, cwd=tmp_path, cpu_s=60)


def assert_refused(tmp_path, name: str, *words: str, extra: tuple = ()) -> None:
    r = render(tmp_path, name, *extra)
    assert_one_line_error(r, name, *words)
    assert not (tmp_path / "out.png").exists()


# ------------------------------------------------------------------ PLY and OFF


def ply_header(faces: int, kind: str = "binary_little_endian", count: str = "uchar") -> bytes:
    return (f"ply\nformat {kind} 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            f"property float z\nelement face {faces}\nproperty list {count} int vertex_indices\n"
            "end_header\n").encode()


def ply_face(n: int, indices: list[int], count: str = "<B") -> bytes:
    return struct.pack(count, n) + struct.pack(f"<{len(indices)}i", *indices)


@pytest.mark.parametrize("name, data, words", [
    ("more.ply", ply_header(2) + QUAD.tobytes() + ply_face(3, [0, 1, 2]) + ply_face(4, [1, 3, 2]),
     ["face 1", "says 4 entries", "has 3"]),
    ("c255.ply", ply_header(2) + QUAD.tobytes() + ply_face(3, [0, 1, 2]) + ply_face(255, [1, 3, 2]),
     ["face 1", "says 255 entries"]),
    ("huge.ply", ply_header(2, count="int") + QUAD.tobytes() + ply_face(3, [0, 1, 2], "<i")
     + ply_face(2**30, [1, 3, 2], "<i"), ["face 1", "says 1073741824 entries"]),
    ("count.ply", ply_header(5) + QUAD.tobytes() + ply_face(3, [0, 1, 2]) + ply_face(3, [1, 3, 2]),
     ["element face", "count of 5", "a count that lies"]),
    ("fewer.ply", ply_header(1) + QUAD.tobytes() + ply_face(3, [0, 1, 2]) + ply_face(3, [1, 3, 2]),
     ["describes", "bytes of data", "a count that lies"]),
    ("more_a.ply", ply_header(2, "ascii") + b"0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 2\n3 1 3 2\n",
     ["face 0", "4 values, fewer than its vertex_indices needs"]),
    ("count_a.ply", ply_header(5, "ascii") + b"0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n",
     ["element face", "says 5", "has 2"]),
    ("list.off", b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 2\n3 1 3 2\n",
     ["face 0", "says 4 vertices but has 3 values"]),
    ("count.off", b"OFF\n4 5 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n",
     ["says 4 vertices and 5 faces", "2 face lines"]),
    ("two.obj", b"v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n", ["vertex 0", "2 numbers", "not 3"]),
    ("mixed.obj", b"v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", ["vertex 1", "2 numbers", "first has 3"]),
])
def test_counts_that_lie_are_one_line_naming_what_lies(tmp_path, name, data, words):
    (tmp_path / name).write_bytes(data)
    assert_refused(tmp_path, name, *words)


def test_honest_files_of_each_layout_still_render(tmp_path):
    """The checks' own oracle: the same quad, written truthfully in every layout above."""
    faces = ply_face(3, [0, 1, 2]) + ply_face(3, [1, 3, 2])
    files = {"b.ply": ply_header(2) + QUAD.tobytes() + faces,
             "a.ply": ply_header(2, "ascii") + b"0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n",
             "c.off": b"OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2 255 0 0\n",
             "w.obj": b"v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nf 1 2 3\n",
             "q.ply": ply_header(1) + QUAD.tobytes() + ply_face(4, [0, 1, 3, 2])}
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
        r = render(tmp_path, name, "--force")
        assert r.returncode == 0 and r.stderr == "", (name, r.stderr)


# ------------------------------------------------------------------ glTF


def gltf_doc(byte_length: int, uri: str | None = None, **extra) -> dict:
    buffer = {"byteLength": byte_length, **({"uri": uri} if uri else {})}
    return {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                           "min": [0, 0, 0], "max": [1, 1, 0]}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}], "buffers": [buffer], **extra}


def glb(doc: dict, binary: bytes, total_delta: int = 0) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    return struct.pack("<III", 0x46546C67, 2, 12 + len(chunks) + total_delta) + chunks


TRIANGLE = QUAD[:3].tobytes()  # 36 bytes


@pytest.mark.parametrize("said, words", [(48, ["says byteLength 48", "has 36 bytes"]),
                                         (24, ["says byteLength 24", "has 36 bytes"])])
def test_a_gltf_buffer_length_that_lies_is_refused(tmp_path, said, words):
    (tmp_path / "tri.bin").write_bytes(TRIANGLE)
    (tmp_path / "tri.gltf").write_text(json.dumps(gltf_doc(said, "tri.bin")))
    assert_refused(tmp_path, "tri.gltf", *words)


def test_a_data_uri_buffer_length_that_lies_is_refused(tmp_path):
    uri = "data:application/octet-stream;base64," + base64.b64encode(TRIANGLE).decode()
    (tmp_path / "tri.gltf").write_text(json.dumps(gltf_doc(40, uri)))
    assert_refused(tmp_path, "tri.gltf", "says byteLength 40", "has 36 bytes")


@pytest.mark.parametrize("name, data, words", [
    ("total.glb", glb(gltf_doc(36), TRIANGLE, total_delta=64), ["GLB header says", "the file has"]),
    ("short.glb", glb(gltf_doc(36), TRIANGLE, total_delta=-8), ["GLB header says"]),
    ("chunk.glb", glb(gltf_doc(48), TRIANGLE), ["buffer 0 says byteLength 48", "BIN chunk has 36"]),
    ("draco.glb", glb(gltf_doc(36, extensionsRequired=["KHR_draco_mesh_compression"],
                               extensionsUsed=["KHR_draco_mesh_compression"]), TRIANGLE),
     ["requires the glTF extension KHR_draco_mesh_compression"]),
    ("meshopt.glb", glb(gltf_doc(36, extensionsRequired=["EXT_meshopt_compression"]), TRIANGLE),
     ["EXT_meshopt_compression"]),
])
def test_a_glb_whose_lengths_lie_or_needs_an_extension_is_refused(tmp_path, name, data, words):
    (tmp_path / name).write_bytes(data)
    assert_refused(tmp_path, name, *words)


def test_an_honest_glb_and_a_harmless_required_extension_render(tmp_path):
    doc = gltf_doc(36, extensionsRequired=["KHR_materials_unlit"])
    (tmp_path / "ok.glb").write_bytes(glb(doc, TRIANGLE))
    r = render(tmp_path, "ok.glb")
    assert r.returncode == 0 and r.stderr == "", r.stderr


# ------------------------------------------------------------------ references


def obj_using(tmp_path, mtl: str) -> str:
    (tmp_path / "m.obj").write_text(f"mtllib {mtl}\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    return "m.obj"


def test_a_fifo_named_as_material_library_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "pipe.mtl")
    assert_refused(tmp_path, obj_using(tmp_path, "pipe.mtl"), "refers to pipe.mtl",
                   "not a regular file (a FIFO)")


def test_a_fifo_named_as_texture_is_never_opened(tmp_path):
    os.mkfifo(tmp_path / "tex.png")
    (tmp_path / "t.mtl").write_text("newmtl a\nKd 1 0 0\nmap_Kd tex.png\n")
    r = render(tmp_path, obj_using(tmp_path, "t.mtl"))
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip() == "shadelab: note: m.obj: texture ignored; material from the scene"


def test_a_huge_sparse_material_library_is_refused_before_reading(tmp_path):
    with (tmp_path / "big.mtl").open("wb") as f:
        f.truncate(3 << 30)  # costs no disk; reading it took 6.3 GB
    assert_refused(tmp_path, obj_using(tmp_path, "big.mtl"), "refers to big.mtl",
                   "over the 16 MiB limit for a material library")


def test_a_fifo_named_as_gltf_buffer_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "buf.bin")
    (tmp_path / "f.gltf").write_text(json.dumps(gltf_doc(36, "buf.bin")))
    assert_refused(tmp_path, "f.gltf", "buf.bin", "not a regular file (a FIFO)")


def test_a_huge_gltf_buffer_is_refused_and_a_big_one_counts_in_the_estimate(tmp_path):
    for name, size in (("huge.bin", 3 << 30), ("big.bin", 64 << 20)):
        with (tmp_path / name).open("wb") as f:
            f.truncate(size)
        (tmp_path / f"{name}.gltf").write_text(json.dumps(gltf_doc(size, name)))
    assert_refused(tmp_path, "huge.bin.gltf", "huge.bin", "over the 2048 MiB limit")
    # honest, and mostly unused: still read whole, so the estimate counts it
    assert_refused(tmp_path, "big.bin.gltf", "over the 48.0 MiB memory limit",
                   extra=("--max-memory", "48M"))


# ------------------------------------------------------------------ instances


def instanced_glb(path, instances: int) -> None:
    """One 20k-face sphere drawn by `instances` nodes in a grid."""
    from app.geometry.shapes import make_shape  # the oracle's mesh; the file is written here

    m = make_shape("sphere", {"segments": 128, "rings": 80})
    positions, indices = m.positions.astype(np.float32), m.faces.astype(np.uint32).ravel()
    side = int(np.ceil(np.sqrt(instances)))
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(instances))}],
           "nodes": [{"mesh": 0, "translation": [3.0 * (i % side), 3.0 * (i // side), 0.0]}
                     for i in range(instances)],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": len(positions),
                          "type": "VEC3", "min": positions.min(0).tolist(),
                          "max": positions.max(0).tolist()},
                         {"bufferView": 1, "componentType": 5125, "count": len(indices),
                          "type": "SCALAR"}],
           "bufferViews": [{"buffer": 0, "byteLength": positions.nbytes},
                           {"buffer": 0, "byteOffset": positions.nbytes, "byteLength": indices.nbytes}],
           "buffers": [{"byteLength": positions.nbytes + indices.nbytes}]}
    path.write_bytes(glb(doc, positions.tobytes() + indices.tobytes()))


def test_the_estimate_counts_every_node_instance_of_a_gltf(tmp_path):
    """100 instances of a 20k-face mesh are 2M faces (the file's size said 41k): over a
    256 MiB limit, refused before loading, where loading took 1.2 GB."""
    instanced_glb(tmp_path / "many.glb", 100)
    assert_refused(tmp_path, "many.glb", "needs about", "over the 256.0 MiB memory limit",
                   extra=("--max-memory", "256M"))
    instanced_glb(tmp_path / "one.glb", 1)
    r = render(tmp_path, "one.glb", "--max-memory", "256M")
    assert r.returncode == 0, r.stderr


def test_gltf_counts_multiply_by_instances_and_refuse_cycles(tmp_path):
    from app.errors import StructureError
    from app.geometry.gltf_check import gltf_counts

    instanced_glb(tmp_path / "i3000.glb", 3000)
    counts = gltf_counts(tmp_path / "i3000.glb")
    assert (counts.faces, counts.vertices) == (3000 * 20224, 3000 * 129 * 81)
    doc = gltf_doc(36, nodes=[{"mesh": 0, "children": [1]}, {"children": [0]}])
    (tmp_path / "cycle.glb").write_bytes(glb(doc, TRIANGLE))
    with pytest.raises(StructureError, match="the node graph has a cycle"):
        gltf_counts(tmp_path / "cycle.glb")
