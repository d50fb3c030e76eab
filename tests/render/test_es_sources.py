"""The programs emitted as GLSL ES 3.00 (for the lecture's WebGL2 views) are the renderer's own:
same includes and defines, and, compiled by Mesa (GL_ARB_ES3_compatibility), the same pixels."""

import moderngl
import numpy as np
import pytest

from app.render.programs import es_sources, load_source, program_spec
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.render.shader_source import ShaderCompileError
from app.render.targets import OffscreenTarget
from app.render.uniforms import set_lights, set_material, set_object
from app.render.variants import Structure, program_key
from app.resources import shader_dir
from app.scene.parse import load_scene
from tests.support.cli import REPO

SCENE = REPO / "assets" / "scenes" / "lecture" / "16-where-computed.toml"
KEY = program_key("phong", Structure(point_lights=1, attenuation=True, specular=True, two_sided=True))


def test_es_text_is_the_desktop_text_with_version_and_precision_only():
    desktop = load_source(shader_dir(), "phong.frag", KEY.defines()).text.split("\n")
    es = es_sources(KEY.spec)["fragment_shader"].split("\n")
    assert desktop[0] == "#version 330 core" and es[0] == "#version 300 es"
    n = next(i for i, line in enumerate(desktop[1:]) if not line.startswith("#define "))
    defines = desktop[1:1 + n]
    assert es[1:1 + len(defines)] == desktop[1:1 + len(defines)]  # the same defines, first
    assert es[1 + len(defines):3 + len(defines)] == ["precision highp float;", "precision highp int;"]
    assert es[3 + len(defines):] == desktop[1 + len(defines):]  # then every line the same
    assert "#define USE_SPECULAR 1" in es and any("specular_factor" in line for line in es)


def test_a_geometry_stage_is_refused_with_one_line():
    spec = program_spec({"vertex_shader": "flat.vert", "geometry_shader": "flat.geom",
                         "fragment_shader": "flat.frag"}, name="flat-geometry")
    with pytest.raises(ShaderCompileError, match="geometry_shader"):
        es_sources(spec)


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_the_es_program_draws_the_renderers_pixels(gl_ctx, mode):
    scene = load_scene(SCENE)
    size = (160, 120)
    r = Renderer(gl_ctx)
    target = OffscreenTarget(gl_ctx, size)
    try:
        r.load(scene)
        request = DrawRequest(mode, size, samples=0)  # the test draws single-sampled too
        expected = r.render(request).color
        keys = r.keys(request)
        frame = r.frame(None, size[0] / size[1])
        target.clear(scene.render.background)
        gl_ctx.viewport = (0, 0, *size)
        gl_ctx.enable(moderngl.DEPTH_TEST)
        gl_ctx.provoking_vertex = moderngl.LAST_VERTEX_CONVENTION
        lights = r.lights
        for obj, of, gpu, key in zip(scene.objects, frame.objects, r.gpu_meshes, keys, strict=True):
            program = gl_ctx.program(**es_sources(key.spec))
            set_lights(program, lights)
            set_object(program, of)
            set_material(program, obj.material, lights)
            gpu.vao(program, key.layout).render(moderngl.TRIANGLES)
            gpu.forget(program)
            program.release()
        got = target.read_color()
    finally:
        target.release()
        r.release()
    diff = np.abs(got.astype(int) - expected.astype(int)).max(axis=-1)
    assert (diff <= 1).mean() > 0.999 and (expected != scene.render.background * 255).any()
