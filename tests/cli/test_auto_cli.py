"""`shadelab render --mode auto` as a user runs it: the image and its sidecar, the printout
(saving, both errors predicted and measured, where the decision came from), the cache,
one choice over repeated uncached runs, and one-line errors for bad budgets."""

import json
import subprocess
from pathlib import Path

import pytest

from tests.support import cli


def scene_file(tmp_path: Path) -> Path:
    path = tmp_path / "ball.toml"
    path.write_text('[camera]\neye = [0.0, 1.0, 4.0]\n[render]\nsize = [64, 48]\n'
                    '[[object]]\nmesh = "sphere"\nmaterial = { shininess = 64.0 }\n')
    return path


def shadelab(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """As a user runs it, with a cache folder of the test's own."""
    return cli.shadelab(*args, cwd=cwd, env=cli.cli_env(SHADELAB_CACHE=str(cwd / "cache")))


@pytest.mark.slow
def test_render_auto_writes_the_image_and_its_sidecar_and_says_what_it_saved(tmp_path):
    done = shadelab("render", "ball.toml", "--mode", "auto", "--budget", "0.08", "--verify",
                    "--out", "auto.png", cwd=scene_file(tmp_path).parent)
    assert done.returncode == 0, done.stderr
    side = json.loads((tmp_path / "auto.json").read_text())
    assert (tmp_path / "auto.png").is_file()
    assert side["budget"] == {"kind": "error", "flip": 0.08, "local": 0.1}
    obj = side["objects"][0]
    assert obj["mode"] in ("flat", "gouraud", "phong") and obj["within_budget"]
    assert obj["measured_error"] <= 0.08 and obj["measured_local"] <= 0.1
    assert abs(side["verify"]["objects"][0] - obj["measured_error"]) < 1e-3  # flip-evaluator agrees
    assert side["decision_cpu_s"] > 0 and side["measured_frame_ms"] > 0
    assert side["phong_full_frame_ms"] >= side["predicted_frame_ms"]
    said = [x for x in done.stdout.splitlines() if x.startswith("object[0] sphere: ")]
    assert len(said) == 1 and said[0].startswith(f"object[0] sphere: {obj['mode']}, {obj['lod']} ")
    assert (f"{obj['predicted_saving']:.1f}x faster than Phong at full detail" in said[0]
            or "Phong at full detail itself" in said[0])
    assert f"mean ꟻLIP {obj['predicted_error']:.4f} (measured {obj['measured_error']:.4f})" in said[0]
    assert f"worst tile {obj['predicted_local']:.3f} (measured {obj['measured_local']:.3f})" in said[0]
    assert any(x.startswith("frame: ") and "ms for Phong at full detail: " in x
               for x in done.stdout.splitlines())
    assert side["cache"]["hit"] is False and Path(side["cache"]["file"]).is_file()


@pytest.mark.slow
def test_a_second_run_reuses_the_decision_and_says_so_and_no_cache_decides_afresh(tmp_path):
    cwd = scene_file(tmp_path).parent
    first = shadelab("render", "ball.toml", "--mode", "auto", "--out", "a.png", cwd=cwd)
    second = shadelab("render", "ball.toml", "--mode", "auto", "--out", "b.png", cwd=cwd)
    fresh = shadelab("render", "ball.toml", "--mode", "auto", "--no-cache", "--out", "c.png", cwd=cwd)
    assert first.returncode == second.returncode == fresh.returncode == 0, second.stderr
    reused = [x for x in second.stdout.splitlines() if x.startswith("decision: reused from the cache")]
    assert len(reused) == 1 and "--no-cache" in reused[0]
    assert not any("reused" in x for x in first.stdout.splitlines() + fresh.stdout.splitlines())
    sides = [json.loads((tmp_path / f"{n}.json").read_text()) for n in "abc"]
    assert [s["cache"]["hit"] for s in sides] == [False, True, False]
    assert sides[0]["objects"] == sides[1]["objects"] == sides[2]["objects"]


@pytest.mark.slow
def test_repeated_uncached_runs_give_one_choice(tmp_path):
    """Three fresh decisions of one scene, each in its own process: the same choice and the
    same figures (the cost model is arithmetic; no frame is timed while deciding)."""
    cwd = scene_file(tmp_path).parent
    sides = []
    for n in range(3):
        done = shadelab("render", "ball.toml", "--mode", "auto", "--no-cache", "--budget", "0.03",
                        "--out", f"r{n}.png", cwd=cwd)
        assert done.returncode == 0, done.stderr
        sides.append(json.loads((tmp_path / f"r{n}.json").read_text()))
    keys = ("mode", "level", "predicted_error", "predicted_local", "predicted_ms", "probes")
    assert len({tuple(s["objects"][0][k] for k in keys) for s in sides}) == 1


@pytest.mark.parametrize("args, message", [
    (["--mode", "auto", "--budget", "nan"], "--budget nan"),
    (["--mode", "auto", "--budget", "-0.1"], "--budget -0.1"),
    (["--mode", "auto", "--budget", "1.5"], "--budget 1.5"),
    (["--mode", "auto", "--local-budget", "0"], "--local-budget 0: must be a finite"),
    (["--mode", "auto", "--local-budget", "inf"], "--local-budget inf"),
    (["--mode", "auto", "--frame-budget", "0"], "--frame-budget 0: must be finite"),
    (["--mode", "auto", "--frame-budget", "inf"], "--frame-budget inf: must be finite"),
    (["--mode", "auto", "--frame-budget", "1e-9"], "--frame-budget 1e-09: object[0] alone"),
    (["--mode", "phong", "--budget", "0.05"], "go with --mode auto (not --mode phong)"),
    (["--mode", "phong", "--no-cache"], "go with --mode auto (not --mode phong)"),
    (["--mode", "auto", "--budget", "0.05", "--frame-budget", "9"], "give one budget"),
    (["--mode", "auto", "--local-budget", "0.2", "--frame-budget", "9"], "give one budget"),
])
@pytest.mark.slow
def test_bad_budgets_are_one_line_and_exit_2(tmp_path, args, message):
    done = shadelab("render", "ball.toml", *args, "--out", "x.png", cwd=scene_file(tmp_path).parent)
    err = done.stderr.strip()
    assert done.returncode == 2 and message in err and "\n" not in err, err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.slow
def test_a_blank_auto_picture_is_warned_about_with_the_reason_like_render(tmp_path):
    """The camera looks away from the sphere: auto's choice costs nothing and errs nothing
    there, which the printout must not pass off as a saving without saying the image is
    blank and why (the same line plain render prints: app/scene/visibility.py)."""
    (tmp_path / "away.toml").write_text(
        '[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 10.0]\n[render]\nsize = [64, 48]\n'
        '[[object]]\nmesh = "sphere"\n')
    done = shadelab("render", "away.toml", "--mode", "auto", "--out", "a.png", cwd=tmp_path)
    plain = shadelab("render", "away.toml", "--out", "p.png", cwd=tmp_path)
    assert done.returncode == 0 and plain.returncode == 0, done.stderr + plain.stderr
    warned = [x for x in done.stderr.splitlines() if x.startswith("shadelab: warning: ")]
    assert warned == plain.stderr.strip().splitlines(), (done.stderr, plain.stderr)
    assert "object[0] (sphere) is behind the camera" in warned[0]
    assert json.loads((tmp_path / "a.json").read_text())["warnings"] == [
        warned[0].removeprefix("shadelab: warning: ")]
