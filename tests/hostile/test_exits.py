"""Hostile standard streams: a full, closed or broken stdout or stderr still ends in exit code
2 and (where stderr takes it) one line, never 0 with nothing said, 1, or a traceback."""

import os

import pytest

from tests.support.cli import cli_env, shadelab
from tests.support.hostile import SMALL, assert_one_line_error

# Every test here runs the real command in a subprocess (about a second each): out of
# the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow


@pytest.mark.parametrize("args", [("--help",), ("--version",), ("render", "--help"),
                                  ("bench", "--help")])
def test_help_and_version_into_a_full_stdout_exit_2_with_one_line(tmp_path, args):
    with open("/dev/full", "w") as full:
        r = shadelab(*args, cwd=tmp_path, stdout=full)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot write to standard output" in lines[0], r.stderr


def test_an_error_with_stderr_full_still_exits_2(tmp_path):
    with open("/dev/full", "w") as full:
        r = shadelab("render", *SMALL, "--out", "missing/x.png", cwd=tmp_path, stderr=full)
    assert r.returncode == 2


def test_a_closed_stdout_is_one_line_and_writes_nothing(tmp_path):
    r = shadelab("render", *SMALL, cwd=tmp_path, preexec_fn=lambda: os.close(1))
    assert_one_line_error(r, "standard output is closed")
    assert list(tmp_path.iterdir()) == []


def test_a_closed_stderr_still_exits_with_the_code(tmp_path):
    r = shadelab("render", *SMALL, "--out", "missing/x.png", cwd=tmp_path,
                 preexec_fn=lambda: os.close(2))
    assert r.returncode == 2 and r.stdout == ""


@pytest.mark.parametrize("backend", ["auto", "osmesa", "egl"])
def test_a_gallium_driver_that_names_no_driver_is_one_line_not_a_crash(tmp_path, backend):
    """libOSMesa segfaulted on GALLIUM_DRIVER=bogus, and libEGL printed its own warnings."""
    r = shadelab("render", *SMALL, "--backend", backend, cwd=tmp_path,
                 env=cli_env(GALLIUM_DRIVER="bogus"))
    assert_one_line_error(r, "GALLIUM_DRIVER='bogus'")
    assert list(tmp_path.iterdir()) == []
