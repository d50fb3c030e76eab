"""What the hostile suites (tests/hostile/) share: the three promises of a refusal, and the
faults they set up in the command's process before it runs."""

from __future__ import annotations

import ctypes
import os
import resource
import signal
import subprocess
from collections.abc import Callable
from pathlib import Path

SMALL = ["--size", "32x24"]
PR_CAPBSET_DROP, CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH = 24, 1, 2


def assert_one_line_error(r: subprocess.CompletedProcess, *words: str) -> None:
    """Exit code 2 and one `shadelab: error: ...` line on stderr holding every word."""
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shadelab: error: "), r.stderr
    assert "Traceback" not in r.stderr
    for word in words:
        assert word in lines[0], lines[0]


def assert_usage_error(r: subprocess.CompletedProcess, *words: str) -> None:
    """An option error: argparse's one line (`shadelab CMD: error: ...`), exit code 2."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and ": error: " in lines[0], r.stderr
    assert all(w in lines[0] for w in words), lines[0]


def leftovers(folder: Path) -> list[str]:
    """Temporary files the command left in `folder` (files.py names them .shadelab-*)."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".shadelab-"))


def without_dac_override() -> None:
    """As root (CI), drop the capabilities that ignore file modes, so 0555 means read-only
    (a preexec_fn)."""
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        for cap in (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH):
            if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
                raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def no_core_and_small_files(limit: int) -> Callable[[], None]:
    """A preexec_fn under which no file can grow past `limit` bytes: a full disk. Its
    `child_env` (merged by tests/support/cli.py `start`) stops the child writing bytecode:
    Python ignores a short write of a .pyc, so a module compiled under the limit was cached
    cut at `limit` bytes, and every later run failed importing it (EOFError)."""
    def setup() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() then fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    setup.child_env = {"PYTHONDONTWRITEBYTECODE": "1"}  # type: ignore[attr-defined]
    return setup
