"""The single-file steps an output group (app/outputs.py) is made of: the one rule for
replacing a file, numbered free names, the hard-linked backup of a replaced file, putting
a temporary in place and undoing it, and the tests' pause inside a write."""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import sys
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from app.errors import ShadelabError
from app.files import describe_os_error, file_kind

EXISTS = "already exists (use --force to overwrite)"
# Tests only (tests/hostile/): with this set to N, the N-th output file the process writes
# pauses once its content is in the temporary file (and says so on stderr), until a
# signal ends the process: a signal then lands at a known point, not in a race.
DEBUG_PAUSE_ENV = "SHADELAB_DEBUG_PAUSE_WRITING"
_writes = 0


@dataclass
class Target:
    path: Path
    placeholder: tuple[int, int] | None = None  # (dev, inode) of the empty file we created
    temp: str | None = None                     # the content, beside the target
    # an explicit name that was free: hard-linked into place at commit, so it is never
    # clobbered and never seen half made (a reader, the LOD cache, may be waiting for it)
    fresh: bool = False


def check_replaceable(paths: Iterable[str | Path], overwrite: bool, exists: str = EXISTS) -> None:
    """The one rule for a file an output would replace: refused unless `overwrite`, and
    refused even then unless it is a regular file (absent is fine)."""
    for path in paths:
        replaceable(Path(path), overwrite, exists)


def replaceable(path: Path, overwrite: bool, exists: str) -> os.stat_result | None:
    """`path`'s stat if it may be replaced (None: absent); a one-line error if not."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise ShadelabError(f"{path}: cannot write: {describe_os_error(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ShadelabError(f"{path}: exists and is not a regular file "
                            f"({file_kind(st.st_mode)}); refusing to replace it")
    if not overwrite:
        raise ShadelabError(f"{path}: {exists}")
    return st


def numbered(path: Path, n: int) -> Path:
    """`path` for n = 0, else `stem-N.suffix` beside it."""
    return path if n == 0 else path.with_name(f"{path.stem}-{n}{path.suffix}")


def backup_of(path: Path) -> str:
    """A hard link to the user's file, so a failed commit can put it back ('' if the
    filesystem has no hard links: then a failed commit cannot)."""
    tmp = tempfile.mktemp(prefix=".shadelab-", suffix=".bak", dir=path.parent)
    try:
        os.link(path, tmp)
    except OSError:
        return ""
    return tmp


def put_in_place(t: Target) -> None:
    """The temporary onto its target: renamed over our placeholder or (overwrite) the
    user's file; hard-linked to a fresh name, which fails if the name was taken meanwhile."""
    if not t.fresh:
        os.replace(t.temp, t.path)
        return
    try:
        os.link(t.temp, t.path)
    except OSError as exc:  # a file system without hard links: rename, if still free
        if isinstance(exc, FileExistsError) or os.path.lexists(t.path):
            raise FileExistsError(errno.EEXIST, "exists") from None
        os.replace(t.temp, t.path)
        return
    os.unlink(t.temp)


def undo_rename(t: Target, backup: str) -> None:
    """A renamed target of a failed commit: the user's file back from its hard-linked copy,
    or a new file removed (a replaced file without a copy keeps the new content: --force)."""
    if backup:
        os.replace(backup, t.path)
    elif t.placeholder is not None or t.fresh:
        Path(t.path).unlink(missing_ok=True)
    t.placeholder, t.temp, t.fresh = None, None, False


def remove_placeholder(path: Path, ident: tuple[int, int]) -> None:
    """Remove our empty placeholder, never a file someone put there since."""
    with contextlib.suppress(OSError):
        st = os.lstat(path)
        if (st.st_dev, st.st_ino) == ident and st.st_size == 0:
            os.unlink(path)


def umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def debug_pause(tmp: str) -> None:
    """With DEBUG_PAUSE_ENV=N (tests only), in the N-th write: say where, wait for a signal."""
    global _writes
    _writes += 1
    if os.environ.get(DEBUG_PAUSE_ENV) != str(_writes):
        return
    print(f"shadelab: debug: paused writing {tmp}", file=sys.stderr, flush=True)
    while True:  # short sleeps: a signal the kernel gave another thread (a driver's) runs
        time.sleep(0.05)  # its Python handler in this one only between them
