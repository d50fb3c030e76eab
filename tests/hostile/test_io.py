"""Hostile files and faults: special files, huge or deep inputs, unwritable or full outputs, signals.

Each case runs the real command in a subprocess watched for hangs (tests/support/cli.py),
so a hang fails the test instead of stalling the suite, and checks the three promises: one line
on stderr with exit code 2, nothing of the user's changed, nothing left behind.
"""

import os
import signal

import numpy as np
import pytest
from PIL import Image

from app.output_steps import DEBUG_PAUSE_ENV
from tests.support.cli import REPO, cli_env, finish, python, shadelab, start, wait_until
from tests.support.hostile import (
    SMALL,
    assert_one_line_error,
    leftovers,
    no_core_and_small_files,
    without_dac_override,
)

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

# ------------------------------------------------------------------ inputs


@pytest.mark.parametrize("kind", ["fifo", "folder"])
@pytest.mark.parametrize("role", ["scene.toml", "mesh.obj"])
def test_special_files_are_refused_without_blocking(tmp_path, kind, role):
    path = tmp_path / role
    os.mkfifo(path) if kind == "fifo" else path.mkdir()
    target = path
    if role == "mesh.obj":  # the mesh is reached through a scene
        target = tmp_path / "uses-mesh.toml"
        target.write_text('[[object]]\nmesh = "mesh.obj"\n')
    r = shadelab("render", str(target), *SMALL, cwd=tmp_path)
    assert_one_line_error(r, str(path.name), "not a regular file")


def test_a_device_is_refused_and_never_read(tmp_path):
    r = shadelab("render", "/dev/zero", *SMALL, cwd=tmp_path)
    assert_one_line_error(r, "/dev/zero", "not a regular file (a device)")


@pytest.mark.parametrize("name, limit", [("big.toml", "16 MiB"), ("big.stl", "2048 MiB")])
def test_inputs_over_the_size_limit_are_refused_before_reading(tmp_path, name, limit):
    big = tmp_path / name
    with big.open("wb") as f:  # sparse: costs no disk, but stat() says it is huge
        f.truncate(3 << 30)
    target = big
    if name.endswith(".stl"):
        target = tmp_path / "scene.toml"
        target.write_text(f'[[object]]\nmesh = "{name}"\n')
    r = shadelab("render", str(target), *SMALL, cwd=tmp_path)
    assert_one_line_error(r, name, f"over the {limit} limit")


@pytest.mark.slow
def test_deeply_nested_toml_and_overlong_names_are_one_line(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    assert_one_line_error(shadelab("render", str(deep), *SMALL, cwd=tmp_path), "deep.toml")
    long = "x" * 300 + ".toml"
    assert_one_line_error(shadelab("render", long, *SMALL, cwd=tmp_path), "file name too long")


def test_a_table_name_of_many_parts_is_refused_before_tomllib_reads_it(tmp_path):
    # 290 KiB: one 20,000-part table name and 20,000 keys under it took tomllib 6 minutes
    deep = tmp_path / "dotted.toml"
    deep.write_text("[" + ".".join(f"k{i}" for i in range(20_000)) + "]\n"
                    + "".join(f"x{j} = 1\n" for j in range(20_000)))
    r = shadelab("render", str(deep), *SMALL, cwd=tmp_path)
    assert_one_line_error(r, "dotted.toml", "line 1", "20,000 parts", "limit of 8")


@pytest.mark.parametrize("text, refused", [
    (".".join(['"a"'] * 9) + " = 1\n", True),           # quoted parts count too
    ("x = 1\n" + " . ".join(["a"] * 9) + " = 1\n", True),
    ("[" + ".".join(["a"] * 8) + "]\nx = 1\n", False),  # 8 parts: at the limit
    ('mesh = "' + ".".join(["a"] * 40) + '"\n', False),  # dots inside a string
    ("# " + ".".join(["a"] * 40) + "\nx = 1\n", False),  # ... or a comment
    ('x = """\n' + ".".join(["a"] * 40) + '\n"""\n', False),
    ("x = [" + ", ".join(["1.5"] * 40) + "]\n", False),   # many floats on a line
])
def test_key_parts_are_counted_outside_strings_and_comments(text, refused):
    from app.errors import SceneError
    from app.scene.parse import check_key_parts

    try:
        check_key_parts(text, "s.toml")
    except SceneError as exc:
        assert refused and "over the limit of 8" in str(exc), exc
    else:
        assert not refused


def test_a_scene_that_is_not_utf8_names_the_byte(tmp_path):
    bad = tmp_path / "latin.toml"
    bad.write_bytes(b"# caf\xe9\n")
    assert_one_line_error(shadelab("render", str(bad), *SMALL, cwd=tmp_path), "not UTF-8")


# ------------------------------------------------------------------ outputs


@pytest.mark.slow
def test_read_only_output_folder_and_current_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = shadelab("render", *SMALL, "--out", str(ro / "x.png"), cwd=tmp_path,
                     preexec_fn=without_dac_override)
        assert_one_line_error(r, "x.png", "cannot write")
        r = shadelab("render", *SMALL, cwd=ro, preexec_fn=without_dac_override)
        assert_one_line_error(r, "cannot write")
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_force_never_replaces_a_special_file(tmp_path):
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    r = shadelab("render", *SMALL, "--out", str(fifo), "--force", cwd=tmp_path)
    assert_one_line_error(r, "pipe.png", "not a regular file")
    assert fifo.is_fifo() and leftovers(tmp_path) == []


def test_a_full_disk_leaves_the_old_file_and_no_temporary(tmp_path):
    old = tmp_path / "out.png"
    old.write_bytes(b"precious")
    r = shadelab("render", "--size", "512x512", "--out", str(old), "--force", cwd=tmp_path,
                 preexec_fn=no_core_and_small_files(4096))
    assert_one_line_error(r, "out.png", "cannot write")
    assert old.read_bytes() == b"precious"
    assert leftovers(tmp_path) == []


def test_a_full_stdout_after_the_image_is_one_line(tmp_path):
    with open("/dev/full", "w") as full:
        r = shadelab("render", *SMALL, cwd=tmp_path, stdout=full)
    assert_one_line_error(r, "standard output")
    assert Image.open(tmp_path / "default-phong.png").size == (32, 24)  # the image is kept


@pytest.mark.slow
def test_sigterm_while_encoding_removes_the_temporary_file(tmp_path):
    """The write pauses with its content in the temporary file (SHADELAB_DEBUG_PAUSE_WRITING,
    app/output_steps.py): the signal lands while it is there, whatever the machine's load."""
    proc = start("render", *SMALL, "--out", "big.png", cwd=tmp_path,
                 env=cli_env(**{DEBUG_PAUSE_ENV: "1"}))
    wait_until(proc, lambda: leftovers(tmp_path) != [])
    proc.send_signal(signal.SIGTERM)
    finish(proc)
    assert proc.returncode == 128 + signal.SIGTERM
    assert list(tmp_path.iterdir()) == []  # neither the temporary file nor a placeholder


SWALLOWS_EVERYTHING = """
import os, signal, time
from app.signals import install_signal_exit
install_signal_exit()
try:  # as trimesh's import guards and readers do
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(5)
except BaseException:
    pass
print("carried on")
"""


def test_sigterm_is_not_swallowed_by_code_that_catches_baseexception(tmp_path):
    """SIGTERM during `render --mode auto` once went on working: the handler raised
    SystemExit inside trimesh's `except BaseException` import guards. It now exits."""
    r = python(SWALLOWS_EVERYTHING, cwd=tmp_path)
    assert r.returncode == 128 + signal.SIGTERM and "carried on" not in r.stdout


INTERRUPTED_AT = """
import os, runpy, signal, sys
where = sys.argv.pop(1)
class At:  # Ctrl-C as the named module starts importing: the same point whatever the load
    def find_spec(self, name, path=None, target=None):
        if name == where:
            os.kill(os.getpid(), signal.SIGINT)
sys.meta_path.insert(0, At())
if where == "render":  # mid-render, outside any import
    from app.render.renderer import Renderer
    draw = Renderer.render
    def render(self, request):
        os.kill(os.getpid(), signal.SIGINT)
        return draw(self, request)
    Renderer.render = render
sys.argv[0] = "shadelab"
runpy.run_module("app", run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize("where", ["numpy", "trimesh.path", "render"])
def test_ctrl_c_at_any_point_is_one_line_and_130(tmp_path, where):
    """Ctrl-C during the command's own start-up imports (numpy: ~0.2 s) was a traceback;
    inside trimesh's `except BaseException` import guards (0.4-0.7 s) it was swallowed and
    the render ran to exit 0. The signal is sent at a point named by what runs, not by a
    delay, so the test sees the same on any machine."""
    r = python(INTERRUPTED_AT, where, "render", *SMALL, "--mode", "all", "--dump-shaders", "d",
               cwd=tmp_path)
    assert (r.returncode, r.stderr, r.stdout) == (130, "shadelab: interrupted\n", "")
    assert list(tmp_path.iterdir()) == []


HELD_ACROSS_THREADS = """
import signal, sys, threading, time
import app.signals
from app.signals import install_signal_exit, signals_held
install_signal_exit()
other = threading.Thread(target=time.sleep, args=(30,), daemon=True)
other.start()  # before the block: it does not inherit the block's mask
with signals_held():
    signal.pthread_kill(other.ident, getattr(signal, sys.argv[1]))
    # until the handler has run (in the main thread, whoever got the signal) and deferred
    # it: however late a busy machine schedules the other thread, nothing races
    start = time.monotonic()  # bounded: a lost signal fails the test, never hangs it
    while not app.signals._pending_signals and time.monotonic() - start < 120:
        time.sleep(0.01)
    print("held", flush=True)
print("after the block", flush=True)
"""


@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGINT", -signal.SIGINT)])  # KeyboardInterrupt
def test_a_signal_another_thread_receives_still_waits_for_the_held_block(tmp_path, sig, code):
    """The signal tests once raced: a SIGTERM delivered to a driver's thread ran its handler
    between the temporary file's creation and its recording, and the file stayed."""
    r = python(HELD_ACROSS_THREADS, sig, cwd=tmp_path)
    assert r.stdout == "held\n" and r.returncode == code, (r.stdout, r.stderr)


@pytest.mark.slow
def test_sigterm_during_an_auto_render_exits_and_leaves_nothing(tmp_path):
    proc = start("render", "--size", "64x48", "--mode", "auto", cwd=tmp_path)
    wait_until(proc, lambda: (tmp_path / "default-auto.json").exists())  # claimed: working
    proc.send_signal(signal.SIGTERM)
    finish(proc)
    assert proc.returncode == 128 + signal.SIGTERM
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_concurrent_renders_with_default_names_each_get_a_file(tmp_path):
    procs = [start("render", *SMALL, cwd=tmp_path) for _ in range(4)]
    results = [finish(p) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, results
    written = sorted(out.strip() for out, _ in results)
    assert len(set(written)) == 4
    assert sorted(p.name for p in tmp_path.glob("*.png")) == written


def test_separate_default_names_share_one_suffix(tmp_path):
    (tmp_path / "default-phong.png").write_bytes(b"mine")
    r = shadelab("render", *SMALL, "--mode", "all", "--separate", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [f"default-{m}-1.png" for m in ("flat", "gouraud", "phong")]
    assert (tmp_path / "default-phong.png").read_bytes() == b"mine"


@pytest.mark.slow
def test_jpeg_by_suffix_and_unknown_suffixes_refused_before_rendering(tmp_path):
    r = shadelab("render", *SMALL, "--out", "x.jpg", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with Image.open(tmp_path / "x.jpg") as im:
        assert im.format == "JPEG" and np.asarray(im).std() > 0
    assert_one_line_error(shadelab("render", *SMALL, "--out", "x.bmp", cwd=tmp_path), "'.bmp'")
    assert not (tmp_path / "x.bmp").exists()


# ------------------------------------------------------------------ leaks

LEAK_PROBE = """
import sys, threading
from app.api import render
from tests.support.memory import growth_per_call
backend, threads = sys.argv[1], sys.argv[2] == "threads"
def call():
    render("assets/scenes/default.toml", size=(32, 24), backend=backend)
def in_a_new_thread():
    t = threading.Thread(target=call)
    t.start()
    t.join()
print(growth_per_call(in_a_new_thread, blocks=6, per_block=10) if threads else
      growth_per_call(call, blocks=10, per_block=50))
"""


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_api_renders_grow_memory_by_less_than_2_kb_a_call(backend):
    """The slope of resident memory over ten blocks of calls (tests/support/memory.py).
    Measured: about 1.0 KB a call (EGL) and 1.3 KB (OSMesa), in the driver's draws; each
    call compiling its programs anew, as the API did before its pool held them, 3.6 KB."""
    r = python(LEAK_PROBE, backend, "one", cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert float(r.stdout) < 2048, f"{float(r.stdout):.0f} B a call"


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_api_renders_each_from_a_new_thread_do_not_keep_a_context_each(backend):
    """One context per thread, never released when the thread ended, grew 5-6 MB a call."""
    r = python(LEAK_PROBE, backend, "threads", cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert float(r.stdout) < 100 << 10, f"{float(r.stdout) / 1024:.0f} KB a call"
