"""The standard streams: a written file's name said byte for byte, one line on stderr that
never fails, and fds 0-2 kept from being reused when the caller closed them."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path


def say_path(path: Path | str) -> None:
    """A written file's name on its own line of stdout, byte for byte as the file system
    has it (a name that is not UTF-8 is printed as its bytes, as `ls` does)."""
    sys.stdout.flush()
    buffer = getattr(sys.stdout, "buffer", None)
    if buffer is None:  # a text-only stream (tests): the name with undecodable bytes escaped
        print(str(path).encode("utf-8", "backslashreplace").decode("utf-8"))
        return
    buffer.write(os.fsencode(path) + b"\n")
    buffer.flush()


def say_to_stderr(line: str) -> None:
    """One line on stderr; if stderr itself is full or closed, nothing (the exit code still
    says it), and the interpreter's final flush must not fail either."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError, AttributeError):
        quiet(2)


def reserve_standard_fds() -> set[int]:
    """Open /dev/null on any of fds 0-2 that is closed, so that no file this process opens
    gets their numbers (a child's output would land in it); which were closed."""
    closed = set()
    for fd in (0, 1, 2):
        try:
            os.fstat(fd)
        except OSError:
            closed.add(fd)
            quiet(fd)
    if sys.stderr is None:  # Python found fd 2 closed: print(file=None) would go to stdout
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115  (for the process's lifetime)
    return closed


def quiet(fd: int) -> None:
    """Point fd (1 or 2) at /dev/null so the interpreter's final flush does not fail again."""
    with contextlib.suppress(OSError):
        null = os.open(os.devnull, os.O_RDWR)
        if null != fd:
            os.dup2(null, fd)
            os.close(null)
