"""Hostile outputs: a command's files are one group, written all or nothing.

An image and its sidecar, a `--separate` set, a gallery: a full disk, a signal or a
target that is a folder must leave the complete group or nothing new, and never a part
that blocks the rerun (app/outputs.py `claim_outputs`). Signals are sent at a known point:
`SHADELAB_DEBUG_PAUSE_WRITING=N` pauses the N-th file written (tests only), so nothing
here races the command.
"""

import os
import signal

import pytest

from app.errors import ShadelabError
from app.output_steps import DEBUG_PAUSE_ENV
from app.outputs import claim_outputs
from tests.support.cli import cli_env, finish, shadelab, start, wait_until
from tests.support.hostile import SMALL, assert_one_line_error, leftovers, no_core_and_small_files

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

MODES = ("flat", "gouraud", "phong")


def names(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def paused(n: int) -> dict[str, str]:
    return cli_env(**{DEBUG_PAUSE_ENV: str(n)})


def limit_between(small: int, big: int) -> int:
    assert small < big, (small, big)
    return (small + big) // 2


# ------------------------------------------------------------------ full disk


def test_a_full_disk_leaves_no_part_of_a_separate_set(tmp_path):
    first = tmp_path / "first"
    first.mkdir()
    r = shadelab("render", *SMALL, "--mode", "all", "--separate", "--out", "x.png", cwd=first)
    assert r.returncode == 0, r.stderr
    sizes = [(first / f"x-{m}.png").stat().st_size for m in MODES]
    # room for the first file of the set, not for the largest of the others
    r = shadelab("render", *SMALL, "--mode", "all", "--separate", "--out", "x.png", cwd=tmp_path,
                 preexec_fn=no_core_and_small_files(limit_between(sizes[0], max(sizes[1:]))))
    assert_one_line_error(r, "cannot write")
    assert names(tmp_path) == ["first"]


def test_a_full_disk_leaves_no_auto_image_without_its_sidecar(tmp_path):
    first = tmp_path / "first"
    first.mkdir()
    r = shadelab("render", "--size", "16x12", "--mode", "auto", "--out", "a.png", cwd=first)
    assert r.returncode == 0, r.stderr
    png, sidecar = ((first / n).stat().st_size for n in ("a.png", "a.json"))
    r = shadelab("render", "--size", "16x12", "--mode", "auto", "--out", "a.png", cwd=tmp_path,
                 preexec_fn=no_core_and_small_files(limit_between(png, sidecar)))
    assert_one_line_error(r, "a.json", "cannot write")
    assert names(tmp_path) == ["first"]


def test_a_full_disk_leaves_no_new_dump_folder_nor_its_first_shader(tmp_path):
    """Issue 26: --dump-shaders onto a full disk was said to leave the new folder and the
    first shader. Room for the first file of the dump, not for the largest."""
    first = tmp_path / "first"
    first.mkdir()
    r = shadelab("render", *SMALL, "--mode", "phong", "--dump-shaders", "glsl", "--out", "a.png",
                 cwd=first)
    assert r.returncode == 0, r.stderr
    dumped = [first / line for line in r.stdout.split()[1:]]  # in the order they were written
    sizes = [p.stat().st_size for p in dumped]  # phong's .vert (~2.7 kB), then its .frag (~12 kB)
    r = shadelab("render", *SMALL, "--mode", "phong", "--dump-shaders", "glsl", "--out", "a.png",
                 cwd=tmp_path, preexec_fn=no_core_and_small_files(limit_between(sizes[0], max(sizes))))
    assert_one_line_error(r, "glsl", "cannot write")
    assert names(tmp_path) == ["first"]


def test_a_partial_gallery_never_blocks_the_rerun(tmp_path):
    out = tmp_path / "gallery"
    r = shadelab("lecture", "--out", str(out), "--only", "1", "--size", "64x64", cwd=tmp_path,
                 preexec_fn=no_core_and_small_files(1200))
    assert r.returncode == 2 and "cannot write" in r.stderr.strip().splitlines()[-1], r.stderr
    assert not out.exists()  # the folder it made, removed with the rest
    r = shadelab("lecture", "--out", str(out), "--only", "1", "--size", "64x64", cwd=tmp_path)
    assert r.returncode == 0, r.stderr  # no --force needed
    assert "index.html" in names(out) and leftovers(out) == []


# ------------------------------------------------------------------ signals


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 128 + 15), (signal.SIGHUP, 128 + 1),
                                       (signal.SIGINT, 130)])
def test_a_signal_in_the_middle_of_a_separate_set_leaves_none_of_it(tmp_path, sig, code):
    (tmp_path / "default-phong.png").write_bytes(b"mine")
    proc = start("render", *SMALL, "--mode", "all", "--separate", cwd=tmp_path, env=paused(2))
    wait_until(proc, lambda: len(leftovers(tmp_path)) == 2)  # the first file done, the second paused
    proc.send_signal(sig)
    finish(proc)
    assert proc.returncode == code
    assert names(tmp_path) == ["default-phong.png"]
    assert (tmp_path / "default-phong.png").read_bytes() == b"mine"


def test_default_names_are_claimed_before_the_work(tmp_path):
    """A second render while the first is still working gets the next free suffix."""
    proc = start("render", *SMALL, "--mode", "all", "--separate", cwd=tmp_path, env=paused(1))
    try:
        wait_until(proc, lambda: leftovers(tmp_path) != [])
        r = shadelab("render", *SMALL, "--mode", "all", "--separate", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert r.stdout.split() == [f"default-{m}-1.png" for m in MODES]
    finally:
        proc.send_signal(signal.SIGTERM)
        finish(proc)
    assert names(tmp_path) == sorted(f"default-{m}-1.png" for m in MODES)


def test_an_explicit_name_appears_only_complete(tmp_path):
    """While it is written, an explicit --out does not exist (a reader waiting for it, as the
    LOD cache's, never sees it empty or half made); a default name is a placeholder then."""
    proc = start("render", *SMALL, "--out", "x.png", cwd=tmp_path, env=paused(1))
    try:
        wait_until(proc, lambda: leftovers(tmp_path) != [])
        assert not (tmp_path / "x.png").exists()
    finally:
        proc.send_signal(signal.SIGTERM)
        finish(proc)
    assert names(tmp_path) == []


@pytest.mark.parametrize("count", [2, 3])
def test_concurrent_auto_renders_with_default_names_each_get_their_own_pair(tmp_path, count):
    procs = [start("render", "--size", "16x12", "--mode", "auto", cwd=tmp_path) for _ in range(count)]
    results = [finish(p) for p in procs]
    assert [p.returncode for p in procs] == [0] * count, results
    pairs = {tuple(out.split()[:2]) for out, _ in results}
    assert pairs == {(f"default-auto{s}.png", f"default-auto{s}.json")
                     for s in ["", *(f"-{n}" for n in range(1, count))]}
    assert len(names(tmp_path)) == 2 * count


# ------------------------------------------------------------------ targets


@pytest.mark.parametrize("kind", ["folder", "fifo"])
def test_force_never_writes_the_image_when_the_sidecar_cannot_be_replaced(tmp_path, kind):
    sidecar = tmp_path / "x.json"
    sidecar.mkdir() if kind == "folder" else os.mkfifo(sidecar)
    r = shadelab("render", "--size", "16x12", "--mode", "auto", "--out", "x.png", "--force",
                 cwd=tmp_path)
    assert_one_line_error(r, "x.json", "not a regular file")
    assert r.stdout == ""  # refused before the decision, not after it
    assert names(tmp_path) == ["x.json"]


def test_an_output_name_that_is_not_utf8_is_written_and_named_byte_for_byte(tmp_path):
    name = os.fsdecode(b"\xffout.png")
    r = shadelab("render", *SMALL, "--out", name, cwd=tmp_path, encoding="utf-8",
                 errors="surrogateescape", env=cli_env(PYTHONIOENCODING="utf-8"))
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout == name + "\n"
    assert os.listdir(os.fsencode(tmp_path)) == [b"\xffout.png"]


# ------------------------------------------------------------------ init

TRIANGLE_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


@pytest.mark.parametrize("name", ['we"ird.obj', "new\nline.obj", "back\\slash\t\x01.obj"])
def test_init_of_a_mesh_with_quotes_or_newlines_writes_valid_toml(tmp_path, name):
    import tomllib

    (tmp_path / name).write_text(TRIANGLE_OBJ)
    r = shadelab("init", name, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    scene = tomllib.loads((tmp_path / "scene.toml").read_text())
    assert scene["object"][0]["mesh"] == name
    r = shadelab("render", "scene.toml", *SMALL, cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_init_of_a_mesh_whose_name_is_not_utf8_is_one_line(tmp_path):
    name = os.fsdecode(b"\xffmesh.obj")
    (tmp_path / name).write_text(TRIANGLE_OBJ)
    r = shadelab("init", name, cwd=tmp_path, encoding="utf-8", errors="surrogateescape")
    assert_one_line_error(r, "not valid UTF-8", "rename the file")
    assert names(tmp_path) == [name]


def test_a_file_created_meanwhile_is_replaced_with_force_and_kept_without(tmp_path):
    """A name free when claimed and taken before the commit (a concurrent writer of the
    decision cache): with overwrite the commit replaces it; without, it is kept and refused."""
    forced, kept = tmp_path / "forced.json", tmp_path / "kept.json"
    with claim_outputs([forced], overwrite=True) as group:
        group.write_bytes(forced, b"ours")
        forced.write_bytes(b"theirs")
    assert forced.read_bytes() == b"ours"
    with pytest.raises(ShadelabError, match="already exists"):
        with claim_outputs([kept]) as group:
            group.write_bytes(kept, b"ours")
            kept.write_bytes(b"theirs")
    assert kept.read_bytes() == b"theirs"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["forced.json", "kept.json"]
