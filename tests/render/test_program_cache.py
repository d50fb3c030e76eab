"""The one program cache (shading and overlay programs alike) and the one uniform upload.

Compile errors are checked against lines this test writes itself, so the
expected file:line is known independently of the formatter.
"""

import shutil

import numpy as np
import pytest

from app.render.programs import ProgramCache, program_spec
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.render.shader_source import LINE_BLOCK, ShaderCompileError
from app.render.uniforms import set_lights, set_material, set_object
from app.render.variants import ProgramKey, Structure
from app.resources import shader_dir
from app.scene.contract import MODES, Camera, Material
from app.scene.frame import prepare_frame
from app.scene.parse import parse_scene
from app.viewer.overlays import OVERLAY_STAGES, OverlayPrograms, overlay_spec

PHONG = ProgramKey("phong", structure=Structure(dir_lights=1, specular=True),
                   normal_encoding="float32")
UBER = ProgramKey("phong", uber=True, normal_encoding="float32")


@pytest.fixture
def shaders(tmp_path):
    """A copy of the shader folder to break files in."""
    folder = tmp_path / "shaders"
    shutil.copytree(shader_dir(), folder)
    return folder


def test_the_cache_key_is_stage_files_and_defines_only():
    a = program_spec({"vertex_shader": "phong.vert"}, {"B": 1, "A": 2}, name="one", about="x")
    b = program_spec({"vertex_shader": "phong.vert"}, {"A": 2, "B": 1}, name="two")
    assert a == b and hash(a) == hash(b)  # labels and define order do not matter
    assert a != program_spec({"vertex_shader": "phong.vert"}, {"A": 2, "B": 0})
    assert a != program_spec({"vertex_shader": "gouraud.vert"}, {"A": 2, "B": 1})


def test_overlay_and_shading_programs_come_from_one_cache(gl_ctx):
    renderer = Renderer(gl_ctx)
    try:
        overlays = OverlayPrograms(renderer.programs)
        assert renderer.programs.compile_count == len(OVERLAY_STAGES)  # compiled up front
        shading = renderer.programs.get(PHONG.spec)
        cached = list(renderer.programs.programs.values())
        assert shading in cached and overlays["text"] in cached
        assert overlays.cache is renderer.programs
        for name in OVERLAY_STAGES:  # asking again compiles nothing
            assert overlays[name] is renderer.programs.get(overlay_spec(name))
        assert renderer.programs.get(PHONG.spec) is shading
        assert renderer.programs.compile_count == len(OVERLAY_STAGES) + 1
    finally:
        renderer.release()


def test_an_overlay_syntax_error_names_the_overlay_file_and_line(gl_ctx, shaders):
    (shaders / "overlay_text.frag").write_text("#version 330 core\n\nvoid main() { oops }\n")
    with pytest.raises(ShaderCompileError, match=r"overlay_text\.frag:3\b"):
        ProgramCache(gl_ctx, shaders).get(overlay_spec("text"))


def test_an_error_in_a_file_an_overlay_includes_names_that_file(gl_ctx, shaders):
    """Mesa drops the source-string number of semantic errors: the k*10000+n numbering names the file."""
    frag = (shaders / "overlay_color.frag").read_text().splitlines()
    frag.insert(1, '#include "broken.glsl"')
    (shaders / "overlay_color.frag").write_text("\n".join(frag) + "\n")
    (shaders / "broken.glsl").write_text("// fine\n// fine\nfloat broken() { return undeclared_x; }\n")
    cache = ProgramCache(gl_ctx, shaders)
    with pytest.raises(ShaderCompileError, match=r"broken\.glsl:3\b") as err:
        cache.get(overlay_spec("wire"))
    assert str(LINE_BLOCK + 3) not in str(err.value)
    assert cache.compile_count == 0 and not cache.programs


def test_reload_swaps_every_kind_of_program_all_or_none(gl_ctx, shaders):
    cache = ProgramCache(gl_ctx, shaders)
    try:
        overlays = OverlayPrograms(cache)
        cache.get(PHONG.spec)
        before, generation = dict(cache.programs), cache.generation
        (shaders / "overlay_quad.vert").write_text("#version 330 core\nvoid main() { oops }\n")
        lighting = shaders / "lighting.glsl"
        good_lighting = lighting.read_text()
        lighting.write_text(good_lighting.replace("vec3 shade(", "vec3 shade(nonsense ", 1))
        with pytest.raises(ShaderCompileError) as err:
            cache.reload()
        assert "overlay_quad.vert:2" in str(err.value) and "lighting.glsl:" in str(err.value)
        assert cache.programs == before and cache.generation == generation  # the last good ones
        (shaders / "overlay_quad.vert").write_text((shader_dir() / "overlay_quad.vert").read_text())
        lighting.write_text(good_lighting)
        compiles = cache.compile_count
        cache.reload()
        assert cache.generation == generation + 1
        assert cache.compile_count == compiles + len(before)  # each recompiled once
        assert set(cache.programs) == set(before)
        assert overlays["text"] is not before[overlay_spec("text")]
    finally:
        cache.release()


# ---------------------------------------------------------------- uniform upload


def _frame():
    scene = parse_scene({"light": [{"type": "point", "position": [1.0, 2.0, 3.0],
                                    "diffuse": [0.9, 0.3, 0.1], "attenuation": [1.0, 0.2, 0.0]},
                                   {"type": "spot", "position": [-1.0, 1.0, 2.0],
                                    "direction": [0.0, -1.0, -1.0], "cutoff": 30.0,
                                    "beam_width": 10.0}],
                         "object": [{"mesh": "cube", "scale": [1.0, -2.0, 0.5]}]})
    camera = Camera(eye=np.array([0.5, 1.0, 4.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    return prepare_frame(scene, camera, 1.5)


def test_uploads_land_in_the_uniforms_as_float32_and_column_major(gl_ctx):
    cache = ProgramCache(gl_ctx)
    try:
        program = cache.get(UBER.spec)
        frame = _frame()
        material = Material(diffuse=np.array([0.1, 0.2, 0.3]), shininess=7.5)
        set_lights(program, frame.lights)
        set_material(program, material, frame.lights)
        of = frame.objects[0]
        set_object(program, of)
        f32 = np.float32
        for i, light in enumerate(frame.lights):
            got = program[f"u_lights[{i}].position"].value
            np.testing.assert_array_equal(np.array(got, f32), light.position.astype(f32))
            assert program[f"u_lights[{i}].type"].value == light.code
            assert program[f"u_lights[{i}].cutoff"].value == pytest.approx(light.cutoff, rel=1e-6)
            # the light's colour times the material's, multiplied in float64 and rounded once
            np.testing.assert_array_equal(np.array(program[f"u_products[{i}].diffuse"].value, f32),
                                          (light.diffuse * material.diffuse).astype(f32))
        # no directional light here: the base colour is the emission
        np.testing.assert_array_equal(np.array(program["u_base"].value, f32),
                                      material.emission.astype(f32))
        assert program["u_shininess"].value == 7.5
        # moderngl reads a mat4 back column by column
        np.testing.assert_array_equal(np.array(program["u_mvp"].value, f32),
                                      of.mvp.T.astype(f32).ravel())
        if "u_winding" in program:
            assert program["u_winding"].value == (-1.0 if of.mirrored else 1.0)
    finally:
        cache.release()


def test_uploads_skip_what_a_program_does_not_have(gl_ctx):
    cache = ProgramCache(gl_ctx)
    try:
        text = cache.get(overlay_spec("text"))  # no lights, no material, no matrices
        assert "u_lights[0].position" not in text and "u_mvp" not in text
        frame = _frame()
        set_lights(text, frame.lights)
        set_material(text, Material(), frame.lights)
        set_object(text, frame.objects[0])
        assert "u_texture" in text  # still a working program, untouched
    finally:
        cache.release()


# ---------------------------------------------------------------- one cache per context

def _cube(renderer: Renderer, mode: str = "phong") -> np.ndarray:
    renderer.load(parse_scene({"object": [{"mesh": "cube", "rotate": [20.0, 30.0, 0.0]}]}))
    return renderer.render(DrawRequest(mode, (32, 32))).color


def test_a_second_renderer_on_the_context_compiles_nothing_new(gl_ctx, shaders):
    first, second = Renderer(gl_ctx), Renderer(gl_ctx)
    other = Renderer(gl_ctx, shaders)  # another shader folder: a cache of its own
    try:
        assert second.programs is first.programs and other.programs is not first.programs
        image = _cube(first)
        compiles = first.programs.compile_count
        assert compiles >= 1
        assert np.array_equal(_cube(second), image)  # the same programs, drawing the same
        assert second.programs.compile_count == compiles
        _cube(other)
        assert other.programs.compile_count >= 1 and first.programs.compile_count == compiles
    finally:
        for r in (first, second, other):
            r.release()


def test_the_last_renderer_to_let_go_releases_the_programs(gl_ctx):
    first, second = Renderer(gl_ctx), Renderer(gl_ctx)
    _cube(first)
    cache = first.programs
    first.release()
    assert cache.programs and cache.holders == 1  # second still draws with them
    _cube(second)
    second.release()
    second.release()  # twice is harmless: one hold each
    assert not cache.programs and cache.holders == 0
    fresh = Renderer(gl_ctx)
    try:
        assert fresh.programs is not cache and fresh.programs.compile_count == 0
    finally:
        fresh.release()


def test_hot_reload_recompiles_for_every_renderer_sharing_the_cache(gl_ctx, shaders):
    """One holder reloads (the viewer's hot reload); another drops its vertex arrays of the
    released programs on its next draw and draws with the new ones."""
    viewer, level = Renderer(gl_ctx, shaders), Renderer(gl_ctx, shaders)
    try:
        before = _cube(level, "gouraud")
        _cube(viewer, "gouraud")
        old = dict(viewer.programs.programs)
        compiles, generation = viewer.programs.compile_count, viewer.programs.generation
        frag = shaders / "gouraud.frag"
        frag.write_text(frag.read_text() + "\n// edited\n")
        viewer.programs.reload()
        assert viewer.programs.compile_count == compiles + len(old)
        assert level.programs.generation == generation + 1
        assert all(viewer.programs.programs[s] is not p for s, p in old.items())
        assert np.array_equal(level.render(DrawRequest("gouraud", (32, 32))).color, before)
        assert level.programs.compile_count == compiles + len(old)  # drawing compiled nothing
        fresh = set(level.programs.programs.values())
        assert all(vao.program in fresh for vao in level.gpu_meshes[0]._vaos.values())
    finally:
        viewer.release()
        level.release()


def test_an_adaptive_sessions_levels_share_the_programs(gl_ctx):
    from app.adaptive.session import Session

    scene = parse_scene({"object": [{"mesh": "sphere"}], "light": [{"type": "point"}]})
    session = Session(gl_ctx, scene, (32, 24))
    try:
        for lv in range(len(session.ladders[0])):
            session.renderer(0, lv).render(DrawRequest("phong", (32, 24)))
        cache = session.renderer(0, 0).programs
        assert len(session.renderers) >= 3 and cache.compiled(*MODES) == 1  # one structure
    finally:
        session.release()
