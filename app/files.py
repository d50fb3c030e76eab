"""Reading the user's input files and writing outputs without ever losing what is there.

Inputs: only regular files are read (a FIFO or a device would block or never
end), with a size limit, opened non-blocking so that a file swapped for a FIFO
after the check still cannot hang the reader.

Outputs: every file is written to a temporary file beside the target and then
renamed or hard-linked into place, so a target is either untouched or complete.
The temporary file is removed on every exit path (errors, Ctrl-C, SIGTERM via
`install_signal_exit`); an existing target is replaced only with `overwrite`,
and only if it is a regular file (never `/dev/null` or a FIFO).
"""

from __future__ import annotations

import contextlib
import errno
import os
import signal
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

from app.errors import ShadelabError

MIB = 1 << 20
# Scene files are small; mesh files can be large. Both limits are far above any real file.
SCENE_LIMIT = 16 * MIB
MESH_LIMIT = 2048 * MIB
SHADER_LIMIT = 1 * MIB
_MAX_FREE_NAME_TRIES = 10_000
_EXIT_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}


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
        raise ShadelabError(f"{path}: not a regular file ({_kind(st.st_mode)})")
    return st


def read_input(path: str | Path, limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most `limit` bytes; never blocks or reads without end."""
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
        if not stat.S_ISREG(os.fstat(fd).st_mode):  # swapped after the check
            raise ShadelabError(f"{path}: not a regular file")
        data = f.read(limit + 1)
    if len(data) > limit:
        raise ShadelabError(f"{path}: larger than the {limit / MIB:.0f} MiB limit for a {what}")
    return data


def read_text_input(path: str | Path, limit: int, what: str = "file") -> str:
    """As read_input, decoded as UTF-8; other bytes are a one-line error naming the offset."""
    data = read_input(path, limit, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ShadelabError(f"{path}: not UTF-8 text (byte {exc.start})") from None


def _kind(mode: int) -> str:
    kinds = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
             (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))
    return next((name for test, name in kinds if test(mode)), "a special file")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _check_target(path: Path, overwrite: bool) -> None:
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise ShadelabError(f"{path}: cannot write: {describe_os_error(exc)}") from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise ShadelabError(f"{path}: exists and is not a regular file "
                                f"({_kind(st.st_mode)}); refusing to replace it")
        if not overwrite:
            raise ShadelabError(f"{path}: already exists (use --force to overwrite)")
    if not path.parent.is_dir():
        raise ShadelabError(f"{path}: folder {path.parent} does not exist")


@contextlib.contextmanager
def _temporary_beside(path: Path) -> Iterator[tuple[BinaryIO, str]]:
    """A temporary file in the target's folder, removed unless the caller renamed it away.

    Signals are held while the file is created: a SIGTERM between mkstemp making the
    file and the `try` below would otherwise leave it behind. A pending one is
    delivered as the mask is restored, inside the `try`, so `finally` removes the file.
    """
    held = signal.pthread_sigmask(signal.SIG_BLOCK, _EXIT_SIGNALS)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".shadelab-", suffix=path.suffix, dir=path.parent)
    except OSError as exc:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
        raise ShadelabError(f"{path}: cannot write: {describe_os_error(exc)}") from None
    try:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
        with os.fdopen(fd, "wb") as f:
            yield f, tmp
    finally:
        Path(tmp).unlink(missing_ok=True)


def write_atomic(path: str | Path, write: Callable[[BinaryIO], None],
                 overwrite: bool = False) -> Path:
    """Write a file through `write(f)`, atomically; refuse to replace one unless `overwrite`."""
    path = Path(path)
    _check_target(path, overwrite)
    try:
        with _temporary_beside(path) as (f, tmp):
            write(f)
            f.flush()
            os.fsync(f.fileno())  # a full disk fails here, before the target is touched
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
            _check_target(path, overwrite)
            if overwrite:
                os.replace(tmp, path)
            else:  # link fails if the name was taken meanwhile: never clobbers
                os.link(tmp, path)
    except FileExistsError:
        raise ShadelabError(f"{path}: already exists (use --force to overwrite)") from None
    except OSError as exc:
        raise ShadelabError(f"{path}: cannot write: {describe_os_error(exc)}") from None
    return path


def write_text_atomic(path: str | Path, text: str, overwrite: bool = False) -> Path:
    """write_atomic for UTF-8 text."""
    data = text.encode("utf-8")
    return write_atomic(path, lambda f: f.write(data), overwrite)


def write_new(path: str | Path, write: Callable[[BinaryIO], None]) -> Path:
    """Write to `path`, or to the first free `stem-N.suffix` beside it if it is taken.

    The name is claimed atomically (hard link), so concurrent writers with the
    same default name each get their own file.
    """
    path = Path(path)
    for n in range(_MAX_FREE_NAME_TRIES):
        candidate = path if n == 0 else path.with_name(f"{path.stem}-{n}{path.suffix}")
        if os.path.lexists(candidate):
            continue
        try:
            return write_atomic(candidate, write)
        except ShadelabError:
            if os.path.lexists(candidate):  # taken between the check and the link
                continue
            raise
    raise ShadelabError(f"{path}: no free name after {_MAX_FREE_NAME_TRIES} tries")


def install_signal_exit() -> None:
    """Turn SIGTERM (and SIGHUP) into SystemExit, so `finally` blocks remove temporary files."""
    def _exit(signum: int, _frame: object) -> None:
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        with contextlib.suppress(ValueError, OSError):  # not the main thread
            signal.signal(sig, _exit)
