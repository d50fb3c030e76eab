"""Vertex normal encodings: bit layouts, error bounds, the GPU decoding what numpy decodes."""

import moderngl
import numpy as np
import pytest

from app.errors import SceneError
from app.geometry import normal_encoding as ne
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.render.shader_source import load_source
from app.resources import shader_dir
from app.scene.parse import parse_scene

# Worst-case angular error, degrees: half has 11 significant bits, packed 10-bit
# snorm steps of 1/511, octahedral 16-bit steps of 1/32767 over the unfolded square.
MAX_ERROR_DEG = {"float32": 0.0, "half": 0.05, "packed": 0.2, "octahedral": 0.01}


def unit_vectors(n: int = 20000, seed: int = 1) -> np.ndarray:
    """Random unit vectors plus the awkward ones: axes, octahedron edges and fold lines."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    special = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1],
               [1, 1, 0], [-1, 1, 0], [1, -1, 0], [1, 1, 1], [-1, -1, -1], [1, 0, -1], [0, -1, -1],
               [1e-9, 0, -1], [-1e-9, 1e-9, -1]]
    v = np.vstack([v, special])
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.mark.parametrize("name", ne.NORMAL_ENCODINGS)
def test_round_trip_error_is_within_the_encodings_bound(name):
    n = unit_vectors()
    err = ne.measure(n, name)
    assert err.max_deg <= MAX_ERROR_DEG[name], err
    assert err.mean_deg <= err.max_deg
    np.testing.assert_allclose(np.linalg.norm(ne.decode(ne.encode(n, name), name), axis=1), 1.0,
                               atol=1e-12)


def test_finer_encodings_are_more_accurate_and_smaller_ones_save_bytes():
    n = unit_vectors()
    errors = {name: ne.measure(n, name) for name in ne.NORMAL_ENCODINGS}
    assert errors["octahedral"].max_deg < errors["half"].max_deg < errors["packed"].max_deg
    assert [errors[k].bytes_per_vertex for k in ne.NORMAL_ENCODINGS] == [24, 20, 16, 16]


def test_packed_layout_is_10_10_10_2_twos_complement():
    bits = ne.encode(np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]), "packed")
    assert [hex(b) for b in bits] == ["0x1ff", "0x201", "0x7fc00", "0x20100000"]


def test_octahedral_maps_the_hemispheres_to_the_square_and_its_corners():
    e = ne.octahedral_encode(np.array([[0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 0]]))
    np.testing.assert_allclose(np.abs(e), [[0, 0], [1, 1], [1, 0]])


def test_unknown_encoding_is_an_error_naming_the_choices():
    with pytest.raises(ValueError, match="octahedral"):
        ne.encoding("bfloat16")
    with pytest.raises(SceneError, match="render.normal_encoding"):
        parse_scene({"render": {"normal_encoding": "bfloat16"}, "object": [{"mesh": "cube"}]})


DECODE_VS = """
void main() {
    o_normal = object_normal();
}
"""


def gpu_decode(ctx: moderngl.Context, normals: np.ndarray, name: str) -> np.ndarray:
    """Run shaders/normal_encoding.glsl's decoder over the encoded buffer (transform feedback)."""
    enc = ne.encoding(name)
    include = load_source(shader_dir(), "normal_encoding.glsl").text
    source = (f"#version 330 core\n#define NORMAL_ENCODING {enc.code}\n{include}\n"
              f"out vec3 o_normal;\n{DECODE_VS}")
    program = ctx.program(vertex_shader=source, varyings=["o_normal"])
    vbo = ctx.buffer(ne.interleave(np.zeros_like(normals), normals, name))
    vao = ctx.vertex_array(program, [(vbo, f"12x {enc.vertex_format}", "in_normal")])
    out = ctx.buffer(reserve=len(normals) * 12)
    fbo = ctx.simple_framebuffer((1, 1))  # a surfaceless context has no default framebuffer
    fbo.use()
    ctx.enable(moderngl.RASTERIZER_DISCARD)
    try:
        vao.transform(out, moderngl.POINTS, vertices=len(normals))
    finally:
        ctx.disable(moderngl.RASTERIZER_DISCARD)
    decoded = np.frombuffer(out.read(), np.float32).reshape(-1, 3).astype(np.float64)
    for obj in (vao, vbo, out, fbo, program):
        obj.release()
    return decoded / np.linalg.norm(decoded, axis=1, keepdims=True)


@pytest.mark.parametrize("name", ne.NORMAL_ENCODINGS)
def test_the_vertex_shader_decodes_what_numpy_decodes(gl_ctx, name):
    n = unit_vectors(4000)
    gpu = gpu_decode(gl_ctx, n, name)
    cpu = ne.decode(ne.encode(n, name), name)
    assert ne.angle_deg(gpu, cpu).max() < 1e-4  # float32 arithmetic on the GPU, float64 here
    # and against the true directions, not only numpy's twin decoder: within the encoding's bound
    cos = np.clip(np.sum(gpu * n, axis=1), -1.0, 1.0)
    assert np.degrees(np.arccos(cos)).max() <= MAX_ERROR_DEG[name] + 1e-3


@pytest.mark.parametrize("mode", ["gouraud", "phong"])
@pytest.mark.parametrize("name", ["half", "packed", "octahedral"])
def test_images_with_compact_normals_stay_close_to_float32(gl_ctx, name, mode):
    images = {}
    for encoding in ("float32", name):
        scene = parse_scene({"render": {"size": [96, 72], "normal_encoding": encoding},
                             "light": [{"type": "point", "position": [1.0, 2.0, 3.0]}],
                             "object": [{"mesh": "torus", "material": {"shininess": 60.0}}]})
        r = Renderer(gl_ctx)
        r.load(scene)
        images[encoding] = r.render(DrawRequest(mode)).color.astype(int)
        assert r.active_keys[0].normal_encoding == encoding
        r.release()
    diff = np.abs(images["float32"] - images[name]).max(axis=-1)
    assert np.mean(diff <= 2) > 0.995 and diff.max() <= 8, (name, diff.max())
