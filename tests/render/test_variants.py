"""Shader variants: scene structure -> key, the program cache, uber = specialised, dumps.

The reference comparisons of every mode run under both kinds of program in
tests/oracles/test_render_reference.py; here the two kinds are compared with each
other (within 1/255) on more structures, and the cache's compile counts are
held to the issue's rule: values never recompile, structure compiles once.
"""

import dataclasses
import json
import shutil

import numpy as np
import pytest

from app.reference.lighting import attenuation, to_8bit
from app.render import variants as variants_module
from app.render.programs import ProgramCache
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest, RenderOptions
from app.render.shader_source import ShaderCompileError
from app.render.variants import (
    Structure,
    group_lights,
    is_attenuated,
    program_key,
    structure,
    uses_specular,
)
from app.resources import shader_dir
from app.scene.contract import MODES, Camera
from app.scene.frame import prepare_frame
from app.scene.parse import parse_scene
from tests.support.cli import shadelab

SIZE = (96, 72)
DIRECTIONAL = {"type": "directional", "direction": [0.3, -0.6, -1.0], "ambient": [0.1, 0.1, 0.1],
               "diffuse": [0.7, 0.6, 0.5], "specular": [0.8, 0.8, 0.8]}
POINT = {"type": "point", "position": [1.5, 2.0, 2.5], "attenuation": [0.5, 0.1, 0.05],
         "diffuse": [0.9, 0.8, 0.7], "specular": [1.0, 1.0, 1.0]}
SPOT = {"type": "spot", "position": [-1.0, 2.5, 2.0], "direction": [0.35, -0.8, -0.6],
        "cutoff": 25.0, "beam_width": 12.0, "diffuse": [0.9, 0.8, 0.5], "specular": [1.0, 1.0, 1.0]}


def mixed_lights(n: int) -> list[dict]:
    """n lights cycling directional, point, spot, each a little different."""
    out = []
    for i in range(n):
        base = (DIRECTIONAL, POINT, SPOT)[i % 3]
        angle = 2 * np.pi * i / max(n, 1)
        light = dict(base, diffuse=[0.9 / n * 3, 0.7 / n * 3, 0.5 / n * 3])
        if base is not DIRECTIONAL:
            light["position"] = [2.5 * np.cos(angle), 2.0, 2.5 * np.sin(angle) + 1.0]
        out.append(light)
    return out


def make_scene(lights: list[dict], specular=(0.6, 0.6, 0.6), emission=(0.0, 0.0, 0.0),
               two_sided: bool = True, scale=(1.2, 0.9, 1.0), mesh: str = "sphere"):
    obj = {"mesh": mesh, "rotate": [20.0, 35.0, 10.0], "scale": list(scale),
           "material": {"ambient": [0.3, 0.2, 0.2], "diffuse": [0.8, 0.3, 0.25],
                        "specular": list(specular), "emission": list(emission), "shininess": 30.0}}
    if mesh == "sphere":
        obj.update(segments=32, rings=16)
    return parse_scene({"camera": {"eye": [0.0, 1.2, 4.0], "target": [0, 0, 0]},
                        # single-sampled: the keys name the fast forms a single sample proves
                        "render": {"size": list(SIZE), "two_sided": two_sided, "samples": 0},
                        "light": lights, "object": [obj]})


def structure_of(scene) -> Structure:
    frame = prepare_frame(scene, scene.camera, 1.0)
    return structure(frame.lights, scene.objects[0].material, scene.render.two_sided)


@pytest.fixture
def renderer(gl_ctx):
    r = Renderer(gl_ctx)
    yield r
    r.release()


# ---------------------------------------------------------------- structure -> key (no GL)


def test_structure_counts_lights_by_type_and_skips_disabled_ones():
    lights = [DIRECTIONAL, POINT, dict(SPOT, enabled=False), SPOT, POINT]
    s = structure_of(make_scene(lights))
    assert (s.dir_lights, s.point_lights, s.spot_lights) == (1, 2, 1)
    assert s.attenuation and s.specular and s.two_sided


def test_no_lights_means_the_headlight_and_all_disabled_means_none():
    assert structure_of(make_scene([])) == Structure(dir_lights=1, specular=True, two_sided=True)
    dark = structure_of(make_scene([dict(POINT, enabled=False)]))
    assert dark.num_lights == 0 and not dark.specular


@pytest.mark.parametrize(("c", "attenuated"), [
    ([1, 0, 0], False), ([0.5, 0, 0], False), ([0, 0, 0], False),  # max(c1, 1) = 1: f_att = 1
    ([1.5, 0, 0], True), ([1, 0.1, 0], True), ([1, 0, 0.01], True)])
def test_attenuation_is_structure_only_when_it_can_change_a_colour(c, attenuated):
    frame = prepare_frame(make_scene([dict(POINT, attenuation=c)]), Camera(
        eye=np.array([0, 0, 4.0]), target=np.zeros(3), up=np.array([0, 1.0, 0])), 1.0)
    assert is_attenuated(frame.lights[0]) is attenuated
    # f_att really is 1 where the key says unattenuated (the reference agrees)
    d = np.linspace(0, 100, 11)
    assert bool(np.all(attenuation(np.array(c, float), d) == 1.0)) is (not attenuated)


def test_specular_is_used_only_where_some_ks_times_is_is_non_zero():
    scene = make_scene([dict(POINT, specular=[0, 1, 0])], specular=(1, 0, 1))
    frame = prepare_frame(scene, scene.camera, 1.0)
    assert not uses_specular(frame.lights, scene.objects[0].material)  # products all 0
    scene.objects[0].material.specular = np.array([0, 0.1, 0])
    assert uses_specular(frame.lights, scene.objects[0].material)
    assert not structure_of(make_scene([DIRECTIONAL], specular=(0, 0, 0))).specular


def test_defines_name_the_structure_and_the_uber_key_ignores_it():
    s = Structure(dir_lights=1, spot_lights=2, attenuation=True, specular=False)
    key = program_key("phong", s, "specialised", "packed")
    assert key.defines() == {"NORMAL_ENCODING": 2, "NUM_DIR_LIGHTS": 1, "NUM_POINT_LIGHTS": 0,
                             "NUM_SPOT_LIGHTS": 2, "USE_ATTENUATION": 1, "USE_SPECULAR": 0,
                             "TWO_SIDED": 0}
    assert key.label == "phong 1d 0p 2s att packed"
    assert program_key("phong", s, "uber") == program_key("phong", Structure(), "uber")
    assert "NUM_DIR_LIGHTS" not in program_key("phong", s, "uber").defines()
    assert program_key("flat", s).normal_encoding is None  # flat reads no vertex normals
    with pytest.raises(ValueError, match="uber"):  # the renderer's options check the kind, once
        RenderOptions(shaders="fast")
    with pytest.raises(ValueError, match="geometry"):
        RenderOptions(flat_path="compute")


def test_lights_upload_grouped_by_type_in_scene_order_within_a_type():
    scene = make_scene([SPOT, dict(POINT, diffuse=[1, 0, 0]), DIRECTIONAL, dict(POINT, diffuse=[0, 1, 0])])
    lights = group_lights(prepare_frame(scene, scene.camera, 1.0).lights)
    assert [light.type for light in lights] == ["directional", "point", "point", "spot"]
    assert lights[1].diffuse[0] == 1 and lights[2].diffuse[1] == 1


# ---------------------------------------------------------------- the program cache


def test_values_never_recompile_and_structure_compiles_once(renderer):
    scene = make_scene([DIRECTIONAL, POINT])
    renderer.load(scene)
    renderer.render(DrawRequest("phong"))
    assert renderer.programs.compiled(*MODES) == 1
    # values: colours, positions, shininess, the camera
    scene.lights[0].diffuse = np.array([0.2, 0.9, 0.1])
    scene.lights[1].position = np.array([-2.0, 1.0, 3.0])
    scene.objects[0].material.shininess = 5.0
    scene.objects[0].material.diffuse = np.array([0.1, 0.2, 0.9])
    camera = dataclasses.replace(renderer.scene_camera, eye=np.array([1.0, 2.0, 4.0]))
    renderer.render(DrawRequest("phong", camera=camera))
    assert renderer.programs.compiled(*MODES) == 1
    # structure: a spot light compiles one new program, once
    scene.lights.append(parse_scene({"light": [SPOT], "object": [{"mesh": "cube"}]}).lights[0])
    for _ in range(3):
        renderer.render(DrawRequest("phong"))
    assert renderer.programs.compiled(*MODES) == 2
    scene.lights[2].enabled = False  # back to the first structure: cached
    renderer.render(DrawRequest("phong"))
    assert renderer.programs.compiled(*MODES) == 2
    assert renderer.active_keys[0].label == "phong 1d 1p 0s att spec 2-sided float32"


def test_a_session_toggling_modes_compiles_one_program_per_mode_and_structure(gl_ctx):
    scene = make_scene([DIRECTIONAL, POINT, SPOT])
    for shaders, expected in (("specialised", 6), ("uber", 3)):
        r = Renderer(gl_ctx, options=RenderOptions(shaders=shaders))
        r.load(scene)
        for two_sided in (True, False, True):
            scene.render.two_sided = two_sided
            for mode in (*MODES, *MODES):
                r.render(DrawRequest(mode))
        assert r.programs.compiled(*MODES) == expected, shaders
        r.release()


def test_two_objects_with_different_materials_get_their_own_programs(renderer):
    scene = make_scene([POINT])
    shiny = scene.objects[0]
    matte = dataclasses.replace(shiny, translate=np.array([1.5, 0, 0]),
                                material=dataclasses.replace(shiny.material, specular=np.zeros(3)))
    scene.objects.append(matte)
    renderer.load(scene)
    renderer.render(DrawRequest("gouraud"))
    assert [k.structure.specular for k in renderer.active_keys] == [True, False]
    assert renderer.programs.compiled(*MODES) == 2


# ---------------------------------------------------------------- uber == specialised

SCENES = {
    "1 light": lambda: make_scene(mixed_lights(1)),
    "4 lights": lambda: make_scene(mixed_lights(4), emission=(0.05, 0.0, 0.1)),
    "16 lights": lambda: make_scene(mixed_lights(16)),
    "specular off": lambda: make_scene(mixed_lights(4), specular=(0, 0, 0)),
    "unattenuated": lambda: make_scene([dict(POINT, attenuation=[1, 0, 0]),
                                        dict(SPOT, attenuation=[0.8, 0, 0])]),
    "one-sided": lambda: make_scene(mixed_lights(3), two_sided=False, mesh="torus"),
    "headlight": lambda: make_scene([]),
    "all disabled": lambda: make_scene([dict(POINT, enabled=False)], emission=(0.2, 0.1, 0.0)),
    "mirrored": lambda: make_scene(mixed_lights(3), scale=(-1.0, 1.0, 1.0)),
}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", SCENES)
def test_uber_and_specialised_programs_give_the_same_image(gl_ctx, name, mode):
    scene = SCENES[name]()
    images = {}
    for shaders in ("specialised", "uber"):
        r = Renderer(gl_ctx, options=RenderOptions(shaders=shaders))
        r.load(scene)
        images[shaders] = r.render(DrawRequest(mode)).color.astype(int)
        r.release()
    diff = np.abs(images["specialised"] - images["uber"])
    assert diff.max() <= 1, f"{name} {mode}: max diff {diff.max()}/255"
    assert images["uber"].std() > 1  # something was drawn


def _force(monkeypatch, **fields) -> None:
    """Make the renderer build keys with some structure flags overridden."""
    real = variants_module.structure
    monkeypatch.setattr(variants_module, "structure",
                        lambda *a, **k: dataclasses.replace(real(*a, **k), **fields))


# (ke has no code to remove: it reaches the shader folded into u_base with the directional
# lights' ambient, multiplied on the CPU; tests/render/test_fast_paths.py checks that constant.)
@pytest.mark.parametrize(("flag", "value_off"), [("specular", {"specular": np.zeros(3)})])
def test_a_switched_off_term_is_really_gone_from_the_program(renderer, monkeypatch, flag, value_off):
    """With the flag forced off, non-zero ks / ke uniforms change nothing: the code is not there."""
    scene = make_scene([DIRECTIONAL, POINT], emission=(0.2, 0.1, 0.0))
    renderer.load(scene)
    with_term = renderer.render(DrawRequest("phong")).color.astype(int)
    _force(monkeypatch, **{flag: False})
    forced = renderer.render(DrawRequest("phong")).color.astype(int)
    monkeypatch.undo()
    for name, value in value_off.items():
        setattr(scene.objects[0].material, name, value)
    without_term = renderer.render(DrawRequest("phong")).color.astype(int)
    assert np.abs(forced - without_term).max() == 0
    assert np.abs(with_term - without_term).max() > 20


def test_all_lights_disabled_leaves_the_emission(renderer):
    scene = make_scene([dict(SPOT, enabled=False)], emission=(0.2, 0.4, 0.0))
    renderer.load(scene)
    t = renderer.render(DrawRequest("phong", outputs={TARGETS}, count_fragments=True))
    assert renderer.active_keys[0].structure.num_lights == 0
    expected = to_8bit(scene.objects[0].material.emission)  # ke alone, clamped
    assert (t.color[t.covered] == expected).all()


# ---------------------------------------------------------------- sources, errors, dumps


def test_a_compile_error_names_the_source_file_and_line_with_defines_in_front(gl_ctx, tmp_path):
    shaders = tmp_path / "shaders"
    shutil.copytree(shader_dir(), shaders)
    lighting = (shaders / "lighting.glsl").read_text().splitlines()
    line = next(i for i, text in enumerate(lighting, 1) if text.startswith("vec3 shade("))
    lighting.insert(line, "    this_is_not_glsl;")
    (shaders / "lighting.glsl").write_text("\n".join(lighting) + "\n")
    key = program_key("phong", Structure(dir_lights=1, specular=True))
    with pytest.raises(ShaderCompileError, match=rf"lighting\.glsl:{line + 1}\b"):
        ProgramCache(gl_ctx, shaders).get(key.spec)


def test_dump_writes_each_program_with_its_key(renderer, tmp_path):
    renderer.load(make_scene([DIRECTIONAL, SPOT]))
    for mode in MODES:
        renderer.render(DrawRequest(mode))
    renderer.options = dataclasses.replace(renderer.options, flat_path="geometry")
    renderer.render(DrawRequest("flat"))
    files = renderer.programs.dump(tmp_path / "dump")
    names = sorted(p.name for p in files)
    # the file names end in the normalisations this frame proved fast (ProgramKey.slug)
    assert "flat-1d-0p-1s-spec-2-sided-fast-normal.vert" in names
    assert "flat-1d-0p-1s-spec-2-sided-fast-normal.geom" not in names
    assert "flat-geometry-1d-0p-1s-spec-2-sided.geom" in names  # no fast normal there
    phong = "phong-1d-0p-1s-spec-2-sided-float32-fast-normal-fast-view.frag"
    assert phong in names
    frag = (tmp_path / "dump" / phong).read_text()
    assert frag.startswith("// shadelab program key: ProgramKey(mode='phong'")
    assert "#define NUM_SPOT_LIGHTS 1" in frag and '#include' not in frag and "#line" in frag
    assert "#define FAST_VIEW" in frag and "#define FAST_NORMAL" in frag
    index = json.loads((tmp_path / "dump" / "index.json").read_text())
    # the four shading programs, and Phong's depth-only pre-pass program (app/render/passes.py)
    assert len(index) == 5 and {e["mode"] for e in index} == {*MODES, "depth"}
    with pytest.raises(Exception, match="already exists"):
        renderer.programs.dump(tmp_path / "dump")


def test_cli_renders_with_uber_shaders_and_dumps_them(tmp_path):
    out, dump = tmp_path / "a.png", tmp_path / "glsl"
    r = shadelab("render", "--mode", "all", "--size", "64x48", "--shaders", "uber",
                 "--dump-shaders", str(dump), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    keys = [e["key"] for e in json.loads((dump / "index.json").read_text())]
    shading = [k for k in keys if not k.startswith("depth only")]  # and Phong's depth pass
    assert len(keys) == 4 and len(shading) == 3 and all("uber=True" in k for k in shading)
    assert str(dump / "index.json") in r.stdout and out.exists()


@pytest.mark.slow
def test_bench_variants_runs_and_prints_every_section(tmp_path):
    """A tiny run of `shadelab bench variants` (the real figures come from the full-size run)."""
    r = shadelab("bench", "variants", "--size", "48x32", "--faces", "300", "--frames", "1",
                 "--warmup", "0", "--random-normals", "1000", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for title in ("specialised vs uber", "toggling all modes", "buffer memory", "normal encodings"):
        assert title in r.stdout
    assert "| 16 lights | phong |" in r.stdout and "| octahedral |" in r.stdout
    # 4 structures x 3 modes against one uber program per mode; nothing more on the second pass,
    # cold (Mesa's shader cache off, in a child process) and warm
    for cache in ("off", "warm"):
        assert f"| specialised | {cache} | 12 | 0 |" in r.stdout
        assert f"| uber | {cache} | 3 | 0 |" in r.stdout


def test_bench_buffer_memory_counts_a_lazy_flat_layout_smaller_than_a_flat_copy(gl_ctx):
    from app.bench.variants import Options, buffer_memory

    rows = buffer_memory(gl_ctx, Options(size=(64, 64), faces=20_000, frames=1, warmup=0,
                                         modes=MODES))
    cells = {row.split(" | ")[0].strip("| "): row.strip(" |").split(" | ")[1:]
             for row in rows if row.startswith("| ") and "MiB" not in row}
    here = [float(c) for c in cells["this renderer (measured: shared indexed, uploaded on first draw; "
                                    "lazy flat layout)"]]
    lazy = [float(c) for c in cells["conventional, lazy flat copy (computed)"]]
    eager = [float(c) for c in cells["conventional, eager flat copy (computed)"]]
    assert here[0] == 0 and here[2] > here[1] > 0  # nothing at load; the flat layout once flat draws
    assert lazy[:2] == [here[1], here[1]]  # the shared buffers, as a conventional renderer's
    # 20k faces: the layout's ~20k x 48 B = 0.92 MiB against a copy's 20k x 3 x 24 B = 1.37 MiB
    assert 0.8 < here[3] < 1.0 and lazy[3] > 1.3 and lazy[2] == eager[0]

