"""Hostile meshes that once made noise: a library's raw warning on the terminal, or one note
said twice. Each becomes one line or one note (issue 26). In-process, with every warning
recorded: any fails the test.
"""

import struct
import warnings
import zlib

import pytest

import app.geometry.mesh_io as mesh_io
from app.cli import main
from app.errors import MeshError
from app.geometry.mesh_io import load_mesh_file
from tests.hostile.test_mesh_files import TRIANGLE, glb, gltf_doc

# A triangle that repeats: the load drops one copy, with a note.
REPEATED = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 3\n"


def png_header(width: int, height: int) -> bytes:
    """A PNG's signature, IHDR and the start of its pixels: enough for Pillow to open it and
    see its size (it reads up to the first IDAT), never to decode it."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\0" * 64)))


@pytest.fixture
def strict():
    """Every warning recorded (not raised: trimesh would catch the exception and carry on
    quietly) and none allowed."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("node", [{"matrix": [float("nan")] * 16}, {"translation": [0, float("nan"), 0]},
                                  {"matrix": [1e308 * 10] * 16}])
def test_a_gltf_node_transform_that_is_not_finite_is_refused_naming_the_node(tmp_path, strict, node):
    """A node matrix of NaN reached the terminal as numpy's `invalid value encountered in
    det`, then `no triangle has finite vertex positions`."""
    doc = gltf_doc(36, nodes=[{"mesh": 0, "name": "bad", **node}])
    path = tmp_path / "nan.glb"
    path.write_bytes(glb(doc, TRIANGLE))  # json writes NaN and Infinity, as trimesh reads them
    with pytest.raises(MeshError) as caught:
        load_mesh_file(path)
    assert str(caught.value).startswith(f"{path}: node 'bad': its transform")
    assert "not finite" in str(caught.value)


@pytest.mark.parametrize("name", ["big", "big.dat"])
def test_a_huge_texture_named_without_an_image_suffix_is_not_read(tmp_path, strict, name):
    """A 12000x12000 texture the .mtl names without `.png` was read and opened by Pillow:
    its DecompressionBombWarning reached the terminal."""
    (tmp_path / name).write_bytes(png_header(12000, 12000))
    (tmp_path / "t.mtl").write_text(f"newmtl m\nKd 1 1 1\nmap_Kd {name}\n")
    (tmp_path / "t.obj").write_text("mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")
    assert "texture" in load_mesh_file(tmp_path / "t.obj").unused


def test_a_huge_texture_a_glb_embeds_makes_no_warning(tmp_path, strict):
    image = png_header(12000, 12000)
    doc = gltf_doc(36 + len(image), images=[{"bufferView": 1, "mimeType": "image/png"}],
                   textures=[{"source": 0}],
                   materials=[{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    doc["bufferViews"].append({"buffer": 0, "byteOffset": 36, "byteLength": len(image)})
    doc["meshes"][0]["primitives"][0]["material"] = 0
    (tmp_path / "img.glb").write_bytes(glb(doc, TRIANGLE + image))
    assert "material" in load_mesh_file(tmp_path / "img.glb").unused


def test_a_mesh_named_by_a_relative_path_is_parsed_once_and_its_note_said_once(
        tmp_path, monkeypatch, capsys):
    """The framing read `rep.obj`, the render the scene's absolute path: two parses (the
    cache was keyed by the path's spelling) and the note twice, once per spelling."""
    (tmp_path / "rep.obj").write_bytes(REPEATED)
    monkeypatch.chdir(tmp_path)
    parsed = []
    read = mesh_io._read_mesh_file
    monkeypatch.setattr(mesh_io, "_read_mesh_file", lambda path: parsed.append(path) or read(path))
    assert main(["render", "rep.obj", "--size", "16x12", "--out", "r.png"]) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if "note:" in line]
    assert len(parsed) == 1 and len(notes) == 1 and "rep.obj: dropped 1 duplicated" in notes[0], notes
