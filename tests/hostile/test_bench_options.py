"""Hostile bench runs: options checked before the run, outputs that cannot be written,
failed and interrupted runs that leave nothing misleading behind.

Subprocesses watched for hangs (tests/support/cli.py) where a run could hang or take long; in-process
(monkeypatched failures, as tests/bench/test_bench.py does for Ctrl-C) where the
failure has to come from inside the run.
"""

import json

import pytest

import app.bench.plot as bench_plot
import app.bench.run as bench_run
from app.bench import main as bench_main
from app.errors import ShadelabError
from tests.support.cli import shadelab
from tests.support.hostile import assert_usage_error, no_core_and_small_files, without_dac_override

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

TINY = ["--quick", "--faces", "80", "--sizes", "64x48", "--shininess", "8,64"]


def assert_error_line(r, *words: str) -> None:
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and ": error: " in lines[0], r.stderr
    assert all(w in lines[0] for w in words), lines[0]


@pytest.mark.parametrize("option, words", [
    (["--budget", "nan"], ["--budget", "'nan'"]),
    (["--budget", "7"], ["--budget", "(0, 1]", "got 7"]),
    (["--modes", ","], ["--modes", "','"]),
    (["--shininess", "8,inf"], ["--shininess", "'inf'"]),
    (["--faces", "100000000"], ["--faces 100000000", "16,769,024 faces"]),
    (["--sizes", "16384x16384", "--max-memory", "8G"], ["16384x16384", "8.0 GiB memory limit"]),
    (["--sizes", "-1x5"], ["--sizes", "must be in 1..16384", "'-1x5'"]),
])
def test_options_are_checked_before_the_run_naming_what_was_typed(tmp_path, option, words):
    r = shadelab("bench", "--out", "b", *option, cwd=tmp_path, cpu_s=30)
    assert_error_line(r, *words)
    assert "segments" not in r.stderr and not (tmp_path / "b").exists()


@pytest.mark.parametrize("budget", ["nan", "-3", "inf", "1.5"])
def test_bench_scene_checks_its_budget_before_the_run(tmp_path, mesh_dir, budget):
    r = shadelab("bench", "scene", str(mesh_dir / "soup.stl"), "--budget", budget, "--out", "b",
                 cwd=tmp_path, cpu_s=30)
    assert_error_line(r, f"--budget {budget}", "(0, 1]")
    assert not (tmp_path / "b").exists()


def test_a_read_only_out_folder_fails_before_the_run(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        r = shadelab("bench", *TINY, "--out", str(ro), cwd=tmp_path, cpu_s=30,
                     preexec_fn=without_dac_override)
        assert_error_line(r, "ro", "cannot write")
        assert "shadelab bench (" not in r.stdout  # refused before it announced the run
    finally:
        ro.chmod(0o755)


def test_an_output_that_is_a_folder_is_refused_even_with_force(tmp_path):
    (tmp_path / "b" / "cells.json").mkdir(parents=True)
    r = shadelab("bench", *TINY, "--out", "b", "--force", cwd=tmp_path, cpu_s=30)
    assert_error_line(r, "cells.json", "not a regular file (a folder)")
    assert (tmp_path / "b" / "cells.json").is_dir() and sorted((tmp_path / "b").iterdir()) == [
        tmp_path / "b" / "cells.json"]


def test_a_full_disk_is_one_line_and_leaves_no_header_only_csv(tmp_path):
    r = shadelab("bench", *TINY, "--out", "b", cwd=tmp_path, cpu_s=300,
                 preexec_fn=no_core_and_small_files(200))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if "error" in ln]  # the rest is progress
    assert errors == [r.stderr.strip().splitlines()[-1]] and "cells.csv: cannot write" in errors[0]
    assert list((tmp_path / "b").iterdir()) == []


def test_a_failed_run_leaves_nothing_that_blocks_the_rerun(tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise ShadelabError("the first cell failed")

    with monkeypatch.context() as m:
        m.setattr(bench_run, "measure_cell", broken)
        with pytest.raises(ShadelabError):
            bench_main([*TINY, "--out", str(tmp_path)])
    assert list(tmp_path.iterdir()) == []
    assert bench_main([*TINY, "--out", str(tmp_path)]) == 0  # no --force needed
    assert json.loads((tmp_path / "cells.json").read_text())["meta"]["complete"] is True


def test_ctrl_c_while_plotting_does_not_record_a_complete_run(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(bench_plot, "pareto_plot", interrupted)
    assert bench_main([*TINY, "--out", str(tmp_path)]) == 130
    doc = json.loads((tmp_path / "cells.json").read_text())
    assert doc["meta"]["complete"] is False and len(doc["cells"]) == 6
    assert not (tmp_path / "pareto.png").exists() and not (tmp_path / "strip.png").exists()
    assert "interrupted" in (tmp_path / "summary.md").read_text()


def test_max_memory_is_an_option_error_when_malformed(tmp_path):
    r = shadelab("bench", "--max-memory", "lots", "--out", "b", cwd=tmp_path, cpu_s=30)
    assert_usage_error(r, "--max-memory", "'lots'")


@pytest.mark.parametrize("bench", [["normals", "--quick"],
                                   ["variants", "--size", "48x32", "--faces", "300", "--frames", "3",
                                    "--warmup", "1", "--only", "memory"]])
def test_every_bench_writes_its_files_atomically_and_a_full_disk_is_one_line(tmp_path, bench):
    r = shadelab("bench", *bench, "--out", "b", cwd=tmp_path, cpu_s=300,
                 preexec_fn=no_core_and_small_files(200))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "cannot write" in r.stderr.strip().splitlines()[-1]
    assert not [p for p in (tmp_path / "b").iterdir() if p.name.startswith(".shadelab-")]


def test_bench_variants_names_a_section_or_mode_it_does_not_have(tmp_path):
    r = shadelab("bench", "variants", "--only", "memory,lights", cwd=tmp_path, cpu_s=30)
    assert_error_line(r, "--only", "'lights' is not one of frames, compile, memory, normals")
    r = shadelab("bench", "variants", "--modes", "phong,toon", cwd=tmp_path, cpu_s=30)
    assert_error_line(r, "--modes", "'toon'")


@pytest.mark.parametrize("bench, option, words", [
    ([], ["--frames", "1000000000000"],
     ["--frames must be at least 30", "at most 10,000", "got 1000000000000"]),
    ([], ["--faces", "1"], ["--faces 1", "8 to 16,769,024 faces"]),
    ([], ["--faces", "80,-5"], ["--faces -5", "8 to 16,769,024 faces"]),
    ([], ["--warmup", "100000"], ["--warmup must be in 0..1,000"]),
    ([], ["--rounds", "0"], ["--rounds must be in 1..100"]),
    (["variants"], ["--random-normals", "-5"], ["--random-normals", "1..10,000,000", "'-5'"]),
    (["variants"], ["--frames", "0"], ["--frames", "1..10,000", "'0'"]),
    (["variants"], ["--faces", "1"], ["--faces", "'1'", "8 to 16,769,024 faces"]),
    (["peers"], ["--frames", "0"], ["--frames", "1..10,000", "'0'"]),
    (["peers"], ["--faces", "-5"], ["--faces", "'-5'"]),
    (["viewer"], ["--frames", "100000000"], ["--frames", "1..10,000"]),
    (["scene", "cube.obj"], ["--k", "1000"], ["--k", "1..8"]),
    (["scene", "cube.obj"], ["--rounds", "100000"], ["--rounds", "1..100"]),
    (["auto"], ["--budgets", "0.05,-1"], ["--budgets", "(0, 1]", "'-1'"]),
])
def test_every_bench_option_has_bounds_checked_before_the_run(tmp_path, bench, option, words):
    """An absurd count ran for days (`--frames 1e12`), a zero or negative one ended in a
    traceback or ran something else (`--faces 1`): refused in one line, nothing run."""
    (tmp_path / "cube.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    r = shadelab("bench", *bench, *option, "--out", "b", cwd=tmp_path, cpu_s=30)
    assert_error_line(r, *words)
    assert r.stdout == "" and not (tmp_path / "b").exists()


def test_a_peer_that_never_answers_is_stopped_and_reported():
    """A worker that says nothing (a broken install can hang in its import) is stopped at
    its deadline and reported as the peer's result, never waited on forever."""
    import subprocess
    import sys

    from app.bench.peers import Peer

    peer = Peer.__new__(Peer)
    peer.name, peer._pending = "stuck", b""
    peer.proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    peer.info = peer._read(0.5)
    assert peer.info == {"error": "no answer within 0.5 s (stopped)"}
    assert peer.proc.poll() is not None  # killed, not left behind
    assert peer.frame() != peer.frame()  # NaN: the failed peer is skipped, not waited on


def test_peers_not_installed_are_reported_without_a_worker(tmp_path, monkeypatch):
    import app.bench.peers as peers

    monkeypatch.setattr(peers, "_OPTIONAL", {"shadelab-msaa4": "no_such_module_here"})
    peer = peers.Peer("shadelab-msaa4", 2, (16, 12))
    assert peer.proc is None and peer.info["error"].startswith("not installed (no_such_module_here)")
    assert peer.close() == peer.info


@pytest.mark.parametrize("option, words", [
    (["--faces", "10000000000"], ["--faces", "16,769,024 faces"]),
    (["--frames", "-1"], ["--frames", "1..10,000", "'-1'"]),
    (["--warmup", "1e9"], ["--warmup", "'1e9'"]),
    (["--mode", "x"], ["--mode", "'x'"]),
    (["--sizes", "0x0"], ["--sizes", "'0x0'"]),
])
def test_the_guards_script_bounds_its_options(option, words, capsys):
    """`python -m app.bench.guards` (the guards' costs, docs/numerics.md) takes the benches'
    bounded option types: nothing unbounded reaches the timing loop."""
    from app.bench import guards

    with pytest.raises(SystemExit) as exit_:
        guards.main(option)
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and ": error: " in err[-1], err
    assert all(w in err[-1] for w in words), err[-1]


BEHIND = '[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 10]\n[[object]]\nmesh = "cube"\n'


def test_bench_scene_that_shows_nothing_is_one_line_and_leaves_nothing(tmp_path):
    """`bench SCENE` whose only object covers no pixel ended in a traceback (an error of
    None formatted) and left scene.csv and scene.json: its files are one output group now."""
    (tmp_path / "s.toml").write_text(BEHIND)
    r = shadelab("bench", "s.toml", "--sizes", "32x24", "--out", "b", cwd=tmp_path, cpu_s=120)
    assert_error_line(r, "s.toml", "nothing is visible at 32x24", "behind the camera",
                      "nothing to measure")
    assert [p.name for p in tmp_path.iterdir()] == ["s.toml"]  # not even the folder it made


def test_an_object_that_covers_no_pixel_is_said_so_not_picked_with_no_error():
    from app.bench.scene_bench import pick_lines

    row = {"width": 32, "height": 24, "scope": "object[1]", "mode": "flat", "lod": "as given",
           "ms_median": 1.0, "ms_p25": 1.0, "ms_p75": 1.0, "object_flip": 0.0, "object_mean_abs": None}
    line = pick_lines([row], 0.05)[1]
    assert line == "- 32x24 object[1]: covers no pixel at this size (nothing to compare)"
