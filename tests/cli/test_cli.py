"""`shadelab` as a user runs it: real subprocesses, real files, exit codes."""

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from tests.support.cli import REPO, shadelab


def png(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"))


def test_render_default_scene_one_mode(tmp_path):
    out = tmp_path / "phong.png"
    r = shadelab("render", "--mode", "phong", "--size", "96x64", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    img = png(out)
    assert img.shape == (64, 96, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # a lit scene, not a flat fill


@pytest.mark.slow
def test_render_all_writes_a_labelled_strip_or_separate_files(tmp_path):
    r = shadelab("render", "--mode", "all", "--size", "80x60", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    strip = png(tmp_path / "default-all.png")
    assert strip.shape == (60, 3 * 80 + 2 * 4, 3)
    r = shadelab("render", "--mode", "all", "--separate", "--size", "80x60",
                 "--out", str(tmp_path / "s.png"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    images = [png(tmp_path / f"s-{m}.png") for m in ("flat", "gouraud", "phong")]
    assert all(i.shape == (60, 80, 3) for i in images)
    assert not np.array_equal(images[0], images[2])


@pytest.mark.slow
def test_default_names_never_overwrite_and_explicit_out_is_protected(tmp_path):
    for _ in range(2):
        assert shadelab("render", "--size", "32x24", cwd=tmp_path).returncode == 0
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["default-phong-1.png",
                                                             "default-phong.png"]
    keep = tmp_path / "mine.png"
    keep.write_bytes(b"precious")
    r = shadelab("render", "--size", "32x24", "--out", str(keep), cwd=tmp_path)
    assert r.returncode == 2 and "already exists" in r.stderr
    assert keep.read_bytes() == b"precious"
    assert shadelab("render", "--size", "32x24", "--out", str(keep), "--force",
                    cwd=tmp_path).returncode == 0
    assert png(keep).shape == (24, 32, 3)


@pytest.mark.parametrize(("scene", "expected"), [
    ("[[object]]\nmesh = 'sphere'\nrotate = [0, 0]\n", "object[0].rotate"),
    ("[[light]]\ntype = 'laser'\n[[object]]\nmesh = 'sphere'\n", "light[0].type"),
    ("[[object]\n", "invalid TOML"),
    ("[[object]]\nmesh = 'garbage.obj'\n", "garbage.obj"),
])
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, scene, expected):
    (tmp_path / "garbage.obj").write_bytes(b"\x00\x01 not an obj \xff" * 10)
    path = tmp_path / "bad.toml"
    path.write_text(scene)
    out = tmp_path / "out.png"
    r = shadelab("render", str(path), "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert expected in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("args, named", [
    (("render", "--size", "big"), "WxH"),
    (("render", "--size", "0x10"), "0x10"),
    (("render", "--mode", "gourand"), "gourand"),
    (("view", "--size", "10"), "WxH"),
    (("frob",), "frob"),
    pytest.param(("bench", "viewer", "--size", "x"), "WxH", marks=pytest.mark.slow),  # imports the bench
])
def test_usage_errors_are_one_line_naming_the_value(tmp_path, args, named):
    r = shadelab(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and named in r.stderr, r.stderr
    assert not list(tmp_path.iterdir())


def test_info_names_backend_renderer_and_glsl(tmp_path):
    r = shadelab("info", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "backend: egl" in r.stdout
    assert "llvmpipe" in r.stdout.lower() or "GL_RENDERER" in r.stdout
    assert "GLSL" in r.stdout or "SHADING_LANGUAGE" in r.stdout


@pytest.mark.slow
def test_plain_shadelab_without_display_renders_headless(tmp_path):
    r = shadelab(cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "no display" in r.stderr
    assert (tmp_path / "default-all.png").exists()


@pytest.mark.slow
def test_egl_and_osmesa_give_the_same_image(tmp_path):
    for backend in ("egl", "osmesa"):
        r = shadelab("render", "--mode", "all", "--separate", "--size", "120x80", "--backend",
                     backend, "--out", str(tmp_path / f"{backend}.png"), cwd=tmp_path)
        assert r.returncode == 0, r.stderr
    for mode in ("flat", "gouraud", "phong"):
        a, b = png(tmp_path / f"egl-{mode}.png"), png(tmp_path / f"osmesa-{mode}.png")
        assert np.array_equal(a, b), f"{mode}: {np.abs(a.astype(int) - b).max()}"


@pytest.mark.slow
def test_render_takes_a_mesh_file_and_notes_what_it_ignores(tmp_path, mesh_dir):
    r = shadelab("render", str(mesh_dir / "Duck.glb"), "--size", "64x48", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip() == "shadelab: note: Duck.glb: texture ignored; material from the scene"
    assert png(tmp_path / "Duck-phong.png").shape == (48, 64, 3)
    r = shadelab("render", str(mesh_dir / "bunny.ply"), "--size", "64x48", cwd=tmp_path)
    assert r.returncode == 0, r.stderr  # said once, although framing and drawing both read it
    assert r.stderr.strip() == (f"shadelab: note: {mesh_dir / 'bunny.ply'}: dropped 87 duplicated "
                                "faces of 16301 (each surface is drawn once)")


BUNNY_NOTE = "dropped 87 duplicated faces of 16301 (each surface is drawn once)"


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["all", "auto"])
def test_a_scene_with_a_mesh_prints_its_notes_once(tmp_path, mesh_dir, mode):
    """The bunny in two objects of a scene file: one note, in the words of the mesh-as-scene's."""
    bunny = mesh_dir / "bunny.ply"
    (tmp_path / "s.toml").write_text(f'[[object]]\nmesh = "{bunny}"\n[[object]]\nmesh = "{bunny}"\n'
                                     'translate = [0.3, 0, 0]\n')
    r = shadelab("render", "s.toml", "--size", "48x32", "--mode", mode, "--out", "s.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    notes = [ln for ln in r.stderr.splitlines() if ln.startswith("shadelab: note:")]
    assert notes == [f"shadelab: note: {bunny}: {BUNNY_NOTE}"]


@pytest.mark.slow
def test_bench_scene_prints_a_meshs_notes_once_for_all_sizes(tmp_path, mesh_dir):
    r = shadelab("bench", "scene", str(mesh_dir / "bunny.ply"), "--sizes", "32x24,48x32",
                 "--frames", "30", "--warmup", "0", "--rounds", "1", "--k", "1",
                 "--out", str(tmp_path / "b"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count(BUNNY_NOTE) == 1, r.stderr


@pytest.mark.slow
def test_init_writes_a_scene_that_renders_like_the_mesh_and_never_overwrites(tmp_path, mesh_dir):
    teapot = str(mesh_dir / "teapot.stl")
    r = shadelab("init", teapot, "--up", "z", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == "scene.toml", r.stderr
    text = (tmp_path / "scene.toml").read_text()
    for args in (("render", teapot, "--up", "z"), ("render", "scene.toml")):
        r = shadelab(*args, "--mode", "all", "--separate", "--out", f"{args[1][-4:]}.png",
                     cwd=tmp_path)
        assert r.returncode == 0, r.stderr
    for m in ("flat", "gouraud", "phong"):
        assert np.array_equal(png(tmp_path / f".stl-{m}.png"), png(tmp_path / f"toml-{m}.png")), m
    r = shadelab("init", str(mesh_dir / "bunny.ply"), "--out", "scene.toml", cwd=tmp_path)
    assert r.returncode == 2 and "already exists" in r.stderr and "--force" not in r.stderr
    assert (tmp_path / "scene.toml").read_text() == text
    r = shadelab("init", cwd=tmp_path)  # no mesh: the bundled scene, under a free name
    assert r.returncode == 0 and r.stdout.strip() == "scene-1.toml", r.stderr
    assert (tmp_path / "scene-1.toml").read_bytes() == (REPO / "assets/scenes/default.toml").read_bytes()


def test_version_prints_the_pyproject_version(tmp_path):
    import tomllib

    version = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    r = shadelab("--version", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == f"shadelab {version}"


def test_backend_help_names_every_backend_and_says_auto_tries_egl_then_osmesa(tmp_path):
    from app.platforms.headless import BACKENDS

    r = shadelab("render", "--help", cwd=tmp_path)
    assert "{" + ",".join(BACKENDS) + "}" in r.stdout
    assert "tries EGL, then OSMesa" in " ".join(r.stdout.split())
