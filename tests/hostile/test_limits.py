"""Hostile limits: the memory budget, the driver's sample counts, shader files, shader dumps.

Commands run in a subprocess watched for hangs (a hang fails the test); each
failure must be one line on stderr, exit code 2, and leave nothing behind.
"""

import os
import shutil
import struct
from pathlib import Path

import pytest

from app.errors import ShadelabError
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.render.shader_source import ShaderCompileError
from app.resources import shader_dir
from app.scene.budget import check_budget, estimate, image_bytes, parse_memory, shape_counts
from app.scene.parse import parse_scene
from tests.support.cli import python, shadelab
from tests.support.hostile import (
    SMALL,
    assert_one_line_error,
    assert_usage_error,
    leftovers,
    no_core_and_small_files,
    without_dac_override,
)

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow


BIG_SPHERES = "".join('[[object]]\nmesh = "sphere"\nsegments = 4096\nrings = 4096\n' for _ in range(4))


# ------------------------------------------------------------------ memory budget


def test_huge_tessellations_are_refused_with_estimate_and_limit_before_building(tmp_path):
    scene = tmp_path / "spheres.toml"
    scene.write_text(BIG_SPHERES)
    # 4 spheres of 33.5M faces: building one alone takes seconds and gigabytes
    r = shadelab("render", str(scene), *SMALL, "--max-memory", "2G", cwd=tmp_path, cpu_s=20)
    assert_one_line_error(r, "spheres.toml", "GiB", "over the 2.0 GiB memory limit")


def test_a_huge_image_is_refused_and_max_memory_lets_a_small_one_through(tmp_path):
    r = shadelab("render", "--size", "16000x16000", "--max-memory", "256M", cwd=tmp_path)
    assert_one_line_error(r, "16000x16000", "images", "256.0 MiB memory limit")
    assert list(tmp_path.iterdir()) == []
    r = shadelab("render", *SMALL, "--max-memory", "256M", cwd=tmp_path)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("text", ["1x", "-5G", "0", "nan", ""])
def test_max_memory_names_what_the_user_typed(tmp_path, text):
    r = shadelab("render", *SMALL, f"--max-memory={text}", cwd=tmp_path)
    assert_usage_error(r, "--max-memory", repr(text))


def test_the_estimate_counts_every_object_and_grows_with_tessellation():
    def scene(n: int, segments: int) -> object:
        return parse_scene({"object": [{"mesh": "sphere", "segments": segments}] * n})

    one, two, fine = estimate(scene(1, 64)), estimate(scene(2, 64)), estimate(scene(1, 4096))
    assert two.meshes == 2 * one.meshes and fine.meshes > 50 * one.meshes
    assert shape_counts("icosphere", {"subdivisions": 8}) == (655362, 1310720)
    assert parse_memory("1.5g") == 3 << 29 and parse_memory("512M") == 512 << 20
    with pytest.raises(ShadelabError, match="over the 1.0 MiB memory limit"):
        check_budget(fine, 1 << 20, "x")


def test_the_estimate_bounds_what_building_really_allocates():
    """An independent check: the built meshes' own arrays fit inside the estimate."""
    from app.scene.object_mesh import object_mesh

    for obj in ({"mesh": "torus", "segments": 300}, {"mesh": "cube"},
                {"mesh": "sphere", "normals": "computed"}, {"mesh": "cylinder", "segments": 999}):
        scene = parse_scene({"object": [obj]})
        mesh = object_mesh(scene.objects[0], "<t>", "object[0].mesh")
        arrays = mesh.positions.nbytes + mesh.normals.nbytes + mesh.faces.nbytes
        assert arrays < estimate(scene).meshes < 40 * arrays, obj


SINGLE_SAMPLED = '[render]\nsamples = 0\n[[object]]\nmesh = "sphere"\n'


def test_mode_all_counts_every_image_it_keeps_and_its_strip(tmp_path):
    (tmp_path / "s.toml").write_text(SINGLE_SAMPLED)
    # one image at 16384x16384 is 6.5 GiB (it passed an 8G limit), the three modes and their
    # strip 13.5 (measured near 10 GiB)
    r = shadelab("render", "s.toml", "--mode", "all", "--size", "16384x16384", "--max-memory",
                 "8G", cwd=tmp_path)
    assert_one_line_error(r, "s.toml at 16384x16384 (3 images and their strip)", "13.5 GiB",
                          "over the 8.0 GiB memory limit")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
    one, kept, strip = (image_bytes((1000, 1000), 0, n, s) for n, s in
                        ((1, False), (3, False), (3, True)))
    assert one < kept < strip


def test_the_estimate_of_mode_all_bounds_its_measured_peak(tmp_path):
    """Peak resident memory of `render --mode all` at 1536x1536 over the same at 64x64, each
    in a process of its own: more than one image's estimate, within the estimate of all it
    keeps. The peak is the process's own (VmHWM): getrusage's ru_maxrss keeps, across exec,
    the RSS of the forked copy of the test process (several hundred MB late in the suite),
    which hid both peaks and measured no growth at all."""
    (tmp_path / "s.toml").write_text(SINGLE_SAMPLED)
    code = ("import sys; from app.cli import main\n"
            "assert main(['render', 's.toml', '--mode', 'all', '--size', sys.argv[1], "
            "'--out', sys.argv[1] + '.png']) == 0\n"
            "hwm = [x for x in open('/proc/self/status') if x.startswith('VmHWM:')][0]\n"
            "print(int(hwm.split()[1]) * 1024)")
    peaks = {}
    for size in ("64x64", "1536x1536"):
        r = python(code, size, cwd=tmp_path, cpu_s=120)
        assert r.returncode == 0, r.stderr
        peaks[size] = int(r.stdout.split()[-1])
    grown = peaks["1536x1536"] - peaks["64x64"]
    small, big = ((image_bytes((n, n), 0, 3, True), image_bytes((n, n), 0)) for n in (64, 1536))
    assert big[1] - small[1] < grown <= big[0] - small[0], (grown, big, small)


def test_a_mesh_file_on_the_command_line_is_refused_before_it_is_read(tmp_path):
    """Its estimate with the image's fits no longer only without it: the file (whose face
    count lies, so a read would say so) is refused by its size, never parsed."""
    vertex = struct.pack("<3f", 0, 0, 0) * 3
    face = struct.pack("<B3i", 3, 0, 1, 2)
    (tmp_path / "big.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        b"property float y\nproperty float z\nelement face 99\n"
        b"property list uchar int vertex_indices\nend_header\n" + vertex + face * 60_000)
    # meshes: about 48 MiB by its size; one 4096x4096 image with 4 samples: 864 MiB
    r = shadelab("render", "big.ply", "--size", "4096x4096", "--max-memory", "800M",
                 "--out", "o.png", cwd=tmp_path)
    assert_one_line_error(r, "big.ply", "needs about", "images 864.0 MiB",
                          "over the 800.0 MiB memory limit")


def test_lecture_has_a_memory_budget_checked_before_any_figure(tmp_path):
    r = shadelab("lecture", "--out", "gallery", "--only", "1", "--size", "8192x8192",
                 "--max-memory", "4G", cwd=tmp_path)
    assert_one_line_error(r, "lecture figure 1 at 8192x8192", "over the 4.0 GiB memory limit")
    assert list(tmp_path.iterdir()) == []  # nothing claimed, nothing drawn


# ------------------------------------------------------------------ driver limits


@pytest.mark.parametrize("samples", [3, 64])
def test_samples_the_driver_lacks_are_refused_naming_what_it_supports(tmp_path, samples):
    scene = tmp_path / "ms.toml"
    scene.write_text(f'[[object]]\nmesh = "cube"\n[render]\nsamples = {samples}\n')
    r = shadelab("render", str(scene), *SMALL, cwd=tmp_path)
    assert_one_line_error(r, "ms.toml", f"render.samples = {samples}", "supports 0, 1")


def test_an_incomplete_multisampled_target_is_one_line(tmp_path):
    scene = tmp_path / "ms.toml"
    scene.write_text('[[object]]\nmesh = "cube"\n[render]\nsamples = 4\n')
    r = shadelab("render", str(scene), "--size", "16384x16384", "--max-memory", "64G",
                 "--out", "x.png", cwd=tmp_path, cpu_s=120)
    if r.returncode == 0:  # a driver that can: then the image must be there, whole
        assert (tmp_path / "x.png").stat().st_size > 0
        return
    assert_one_line_error(r, "ms.toml", "render.samples = 4 at 16384x16384")
    assert list(tmp_path.iterdir()) == [scene]


# ------------------------------------------------------------------ shader files


@pytest.fixture
def shaders_copy(tmp_path) -> Path:
    copy = tmp_path / "shaders"
    shutil.copytree(shader_dir(), copy)
    return copy


def _rendered(gl_ctx, shaders: Path) -> Renderer:
    renderer = Renderer(gl_ctx, shaders)
    renderer.load(parse_scene({"object": [{"mesh": "cube"}]}))
    renderer.render(DrawRequest("phong", (16, 16)))
    return renderer


def test_a_shader_that_is_not_utf8_is_one_line_at_compile_and_at_reload(gl_ctx, shaders_copy):
    renderer = _rendered(gl_ctx, shaders_copy)
    try:
        before = dict(renderer.programs.programs)
        (shaders_copy / "lighting.glsl").write_bytes(b"// caf\xe9\n")
        with pytest.raises(ShaderCompileError, match=r"lighting\.glsl: not UTF-8 text \(byte 6\)") as e:
            renderer.programs.reload()  # the viewer's hot reload: the old programs stay
        assert "\n" not in str(e.value) and renderer.programs.programs == before
        renderer.release()  # the context's shared cache goes with its last renderer: compile anew
        with pytest.raises(ShaderCompileError, match="not UTF-8"):
            _rendered(gl_ctx, shaders_copy)
    finally:
        renderer.release()


def test_a_shader_swapped_for_a_fifo_does_not_block(gl_ctx, shaders_copy):
    (shaders_copy / "lighting.glsl").unlink()
    os.mkfifo(shaders_copy / "lighting.glsl")
    with pytest.raises(ShaderCompileError, match="not a regular file"):
        _rendered(gl_ctx, shaders_copy)


# ------------------------------------------------------------------ --dump-shaders


def test_dump_shaders_onto_an_existing_file_is_one_line(tmp_path):
    (tmp_path / "glsl").write_text("mine")
    r = shadelab("render", *SMALL, "--dump-shaders", "glsl", "--out", "a.png", cwd=tmp_path)
    assert_one_line_error(r, "glsl")
    assert (tmp_path / "glsl").read_text() == "mine" and not (tmp_path / "a.png").exists()


def test_dump_shaders_into_a_read_only_folder_is_one_line(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = shadelab("render", *SMALL, "--dump-shaders", str(ro), "--out", "a.png",
                     cwd=tmp_path, preexec_fn=without_dac_override)
        assert_one_line_error(r, "ro", "cannot write")
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_dump_shaders_on_a_full_disk_keeps_the_old_dump_whole(tmp_path):
    r = shadelab("render", *SMALL, "--dump-shaders", "glsl", "--out", "a.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    before = {p.name: p.read_bytes() for p in (tmp_path / "glsl").iterdir()}
    r = shadelab("render", *SMALL, "--dump-shaders", "glsl", "--out", "b.png", "--force",
                 cwd=tmp_path, preexec_fn=no_core_and_small_files(512))
    assert_one_line_error(r, "glsl", "cannot write")
    assert {p.name: p.read_bytes() for p in (tmp_path / "glsl").iterdir()} == before
    assert leftovers(tmp_path / "glsl") == []


@pytest.mark.parametrize("size", ["-1x5", "0x5", "5x-1"])
def test_a_negative_or_zero_size_is_a_bad_value_not_a_missing_one(tmp_path, size):
    r = shadelab("render", "--size", size, cwd=tmp_path)
    assert_usage_error(r, "--size", "must be in 1..16384", repr(size))
