"""GPU buffers: uploaded lazily, once, shared by all modes; normals computed only when needed."""

import dataclasses

import numpy as np
import pytest

from app.geometry import normals as nrm
from app.geometry.normal_encoding import NORMAL_ENCODINGS
from app.render.renderer import Renderer
from app.render.request import DrawRequest, RenderOptions
from app.scene.contract import MODES
from app.scene.parse import parse_scene

SIZE = (64, 48)


def make_scene(mesh: dict, normal_encoding: str = "float32", **obj):
    return parse_scene({"render": {"size": list(SIZE), "normal_encoding": normal_encoding},
                        "light": [{"type": "point", "position": [1.0, 2.0, 3.0]}],
                        "object": [dict(mesh, **obj)]})


@pytest.fixture
def renderer(gl_ctx):
    r = Renderer(gl_ctx)
    yield r
    r.release()


def test_buffers_are_uploaded_on_first_draw_not_on_load(renderer):
    renderer.load(make_scene({"mesh": "sphere"}))
    gpu = renderer.gpu_meshes[0]
    assert not gpu.uploaded and gpu.nbytes == 0 and gpu.buffer_writes == 0
    renderer.render(DrawRequest("phong"))
    assert gpu.uploaded and gpu.buffer_writes == 2  # one vertex and one index buffer


def test_nothing_is_re_uploaded_when_only_uniforms_change(renderer):
    scene = make_scene({"mesh": "torus"})
    renderer.load(scene)
    renderer.render(DrawRequest("gouraud"))
    gpu = renderer.gpu_meshes[0]
    ids, size = (gpu.vbo.glo, gpu.ibo.glo), gpu.nbytes
    for step in range(4):  # values only: light, material, camera, object transform
        scene.lights[0].position = np.array([step, 2.0, 3.0])
        scene.objects[0].material.diffuse = np.array([0.2 * step, 0.5, 0.5])
        scene.objects[0].material.shininess = 4.0 + step
        scene.objects[0].rotate = np.array([10.0 * step, 0.0, 0.0])
        camera = dataclasses.replace(renderer.scene_camera, fov_y=30.0 + step)
        for mode in MODES:
            renderer.render(DrawRequest(mode, camera=camera))
    assert gpu.buffer_writes == 4  # the shared buffers and, on the first flat draw, the flat layout
    assert (gpu.vbo.glo, gpu.ibo.glo) == ids and gpu.nbytes == size


def test_flat_builds_its_layout_once_and_its_geometry_path_draws_the_shared_buffers(renderer, gl_ctx):
    """The vertex path's flat layout is built on the first flat draw, once; Gouraud and
    Phong draw the shared indexed buffers, and the geometry-shader flat path the shared
    vertices with 6 adjacency indices a face (a face's quad partner in reach)."""
    scene = make_scene({"mesh": "sphere", "segments": 24, "rings": 12})
    renderer.load(scene)
    renderer.render(DrawRequest("flat"))
    gpu = renderer.gpu_meshes[0]
    assert gpu.nbytes == 0 and gpu.flat_nbytes > 0 and gpu.buffer_writes == 2
    layout = gpu.flat_nbytes
    for mode in ("phong", "gouraud", "flat"):
        renderer.render(DrawRequest(mode))
    assert gpu.flat_nbytes == layout and gpu.buffer_writes == 4
    # exactly the indexed layout: V vertices of position + normal, 3 u4 indices per face
    assert gpu.nbytes == gpu.vertex_count * 24 + gpu.face_count * 12
    geometry = Renderer(gl_ctx, options=RenderOptions(flat_path="geometry"))
    try:
        geometry.load(scene)
        geometry.render(DrawRequest("flat"))
        other = geometry.gpu_meshes[0]
        assert other.nbytes == gpu.nbytes and other.flat_nbytes == other.face_count * 24
        assert other.buffer_writes == 3
    finally:
        geometry.release()


# Bytes per vertex: 3 x float32 position, then the normal as docs/variants.md's encoding table
# stores it (3 x float32; 3 x float16 + 2 padding; one uint32; 2 x int16).
VERTEX_BYTES = {"float32": 12 + 12, "half": 12 + 8, "packed": 12 + 4, "octahedral": 12 + 4}


@pytest.mark.parametrize("encoding", NORMAL_ENCODINGS)
def test_vertex_buffer_size_follows_the_normal_encoding(renderer, encoding):
    renderer.load(make_scene({"mesh": "icosphere"}, normal_encoding=encoding))
    renderer.render(DrawRequest("phong"))
    gpu = renderer.gpu_meshes[0]
    assert gpu.vbo.size == gpu.vertex_count * VERTEX_BYTES[encoding]


def _count_normal_computation(monkeypatch) -> dict[str, int]:
    calls = {"vertex_normals": 0, "split_creases": 0}
    for name in calls:
        real = getattr(nrm, name)

        def counted(*args, _real=real, _name=name, **kwargs):
            calls[_name] += 1
            return _real(*args, **kwargs)

        monkeypatch.setattr(nrm, name, counted)
    return calls


OBJ_WITH_NORMALS = """\
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
vn 0 0 1
vn 0 0 1
vn 0 0 1
vn 0 0 1
f 1//1 2//2 3//3
f 2//2 4//4 3//3
"""
OBJ_WITHOUT_NORMALS = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"


@pytest.mark.parametrize(("with_normals", "option", "computed"), [
    (True, "auto", False), (True, "file", False), (True, "computed", True), (False, "auto", True)])
def test_normals_are_computed_only_when_missing_or_asked_for(renderer, monkeypatch, tmp_path,
                                                              with_normals, option, computed):
    (tmp_path / "quad.obj").write_text(OBJ_WITH_NORMALS if with_normals else OBJ_WITHOUT_NORMALS)
    scene = parse_scene({"object": [{"mesh": "quad.obj", "normals": option}]}, base_dir=tmp_path)
    calls = _count_normal_computation(monkeypatch)
    renderer.load(scene)
    renderer.render(DrawRequest("phong"))
    assert (sum(calls.values()) > 0) is computed, calls
    np.testing.assert_allclose(renderer.meshes[0].normals, [[0, 0, 1]] * 4, atol=1e-12)


def test_a_new_scene_releases_the_old_buffers(renderer):
    renderer.load(make_scene({"mesh": "cube"}))
    renderer.render(DrawRequest("phong"))
    old = renderer.gpu_meshes[0]
    renderer.load(make_scene({"mesh": "cube"}))
    assert not old.uploaded and renderer.gpu_meshes[0] is not old


def test_one_program_drawing_two_layouts_gets_a_vertex_array_per_layout(renderer):
    """The depth pre-pass draws flat's layout and the shared one with the same program: each
    layout keeps its own vertex array (index buffer), and releasing the program drops both."""
    renderer.load(make_scene({"mesh": "sphere", "segments": 16, "rings": 8}))
    gpu = renderer.gpu_meshes[0]
    program = renderer.programs.get(renderer.keys(DrawRequest("phong"))[0].spec)
    flat, shared = gpu.vao(program, "flat"), gpu.vao(program, "shared")
    assert flat is not shared
    assert flat.index_buffer.glo != gpu.ibo.glo
    assert shared.index_buffer.glo == gpu.ibo.glo
    assert gpu.vao(program, "shared") is shared
    gpu.forget(program)
    assert gpu.vao(program, "shared") is not shared
