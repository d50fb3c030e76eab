"""Reading the user's input files: only regular files are read (a FIFO or a device
would block or never end), with a size limit, opened non-blocking so that a file swapped
for a FIFO after the check still cannot hang the reader.

Outputs are app/outputs.py (output groups, atomic writes) and app/output_steps.py (the
rule for replacing a file, and the single-file steps a commit is made of); the exit
signals are app/signals.py.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

from app.errors import ShadelabError

MIB = 1 << 20
# Scene files are small; mesh files can be large. Both limits are far above any real file.
SCENE_LIMIT = 16 * MIB
MESH_LIMIT = 2048 * MIB
SHADER_LIMIT = 1 * MIB


def describe_os_error(exc: OSError) -> str:
    """The OS's words for an error, without errno numbers or repeated paths."""
    if exc.errno == errno.ENAMETOOLONG:
        return "file name too long"
    return exc.strerror or str(exc)


def check_regular(path: Path, what: str = "file") -> os.stat_result:
    """stat() a path that must be an existing regular file, else a one-line ShadelabError."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ShadelabError(f"{path}: no such {what}") from None
    except OSError as exc:
        raise ShadelabError(f"{path}: cannot read: {describe_os_error(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ShadelabError(f"{path}: not a regular file ({file_kind(st.st_mode)})")
    return st


@contextlib.contextmanager
def open_input(path: str | Path, limit: int, what: str = "file") -> Iterator[tuple[BinaryIO, int]]:
    """A regular file of at most `limit` bytes open for reading, and its size; never blocks.

    Checked by stat before the open (a FIFO is never opened), opened O_NONBLOCK and
    checked again by fstat (a file swapped for a FIFO in between still cannot block).
    """
    path = Path(path)
    st = check_regular(path, what)
    if st.st_size > limit:
        raise ShadelabError(f"{path}: {st.st_size / MIB:.1f} MiB is over the "
                            f"{limit / MIB:.0f} MiB limit for a {what}")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise ShadelabError(f"{path}: cannot read: {describe_os_error(exc)}") from None
    with os.fdopen(fd, "rb") as f:
        now = os.fstat(fd)
        if not stat.S_ISREG(now.st_mode):  # swapped after the check
            raise ShadelabError(f"{path}: not a regular file")
        if now.st_size > limit:
            raise ShadelabError(f"{path}: larger than the {limit / MIB:.0f} MiB limit for a {what}")
        yield f, now.st_size


def read_input(path: str | Path, limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most `limit` bytes; never blocks or reads without end."""
    with open_input(path, limit, what) as (f, _):
        data = f.read(limit + 1)
    if len(data) > limit:
        raise ShadelabError(f"{path}: larger than the {limit / MIB:.0f} MiB limit for a {what}")
    return data


def read_head(path: str | Path, count: int, limit: int, what: str = "file") -> tuple[bytes, int]:
    """The first `count` bytes of a regular file of at most `limit` bytes, and its real size."""
    with open_input(path, limit, what) as (f, size):
        return f.read(count), size


def read_text_input(path: str | Path, limit: int, what: str = "file") -> str:
    """As read_input, decoded as UTF-8; other bytes are a one-line error naming the offset."""
    data = read_input(path, limit, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ShadelabError(f"{path}: not UTF-8 text (byte {exc.start})") from None


def file_kind(mode: int) -> str:
    """What a non-regular file is, in words (for errors)."""
    kinds = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
             (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"),
             (stat.S_ISLNK, "a symbolic link"))
    return next((name for test, name in kinds if test(mode)), "a special file")
