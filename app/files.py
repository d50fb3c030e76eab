"""Reading the user's input files and writing outputs without ever losing what is there.

Inputs: only regular files are read (a FIFO or a device would block or never
end), with a size limit, opened non-blocking so that a file swapped for a FIFO
after the check still cannot hang the reader.

Outputs: every command's files are one group (`claim_outputs`): an image and its
sidecar, a strip's per-mode files, a folder of gallery files. Every target is
checked before any work, and default names are claimed then too (an empty
placeholder created O_EXCL, so two processes never pick the same `-N`); content
goes to temporary files beside the targets, and `commit` puts them all in place
with the exit signals held (a free explicit name is hard-linked, so it is never
clobbered nor seen half made). Any failure, Ctrl-C, SIGTERM or SIGHUP before that leaves nothing
new: temporaries, placeholders and folders the group made are removed. A file the
user had is replaced only with `overwrite`, and never when it is not a regular
file (a folder, a FIFO, `/dev/null`).

SIGTERM and SIGHUP (`install_signal_exit`) remove what the live groups made and
exit with 128 + the signal at once, without raising: an exception raised by a
signal handler can land in any code, and third-party code that catches
BaseException (trimesh's import guards) would swallow it and carry on.
"""

from __future__ import annotations

import atexit
import contextlib
import errno
import os
import signal
import stat
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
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
EXISTS = "already exists (use --force to overwrite)"
# Tests only (tests/hostile/): with this set to N, the N-th output file the process writes
# pauses once its content is in the temporary file (and says so on stderr), until a
# signal ends the process: a signal then lands at a known point, not in a race.
DEBUG_PAUSE_ENV = "SHADELAB_DEBUG_PAUSE_WRITING"
_writes = 0


def describe_os_error(exc: OSError) -> str:
    """The OS's words for an error, without errno numbers or repeated paths."""
    if exc.errno == errno.ENAMETOOLONG:
        return "file name too long"
    return exc.strerror or str(exc)


# ------------------------------------------------------------------ inputs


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


def _kind(mode: int) -> str:
    kinds = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
             (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"),
             (stat.S_ISLNK, "a symbolic link"))
    return next((name for test, name in kinds if test(mode)), "a special file")


# ------------------------------------------------------------------ signals


_held_depth = 0              # open signals_held blocks (any thread)
_pending_signals: list[int] = []  # what arrived meanwhile, delivered when the last ends


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP until the block ends; one that arrived meanwhile is
    delivered then. Around steps that must not be cut in two (create and record a file,
    rename a group into place).

    Masking the thread alone is not enough: a signal delivered to another thread (a
    driver's or BLAS's, which do not block it) still runs its Python handler in the main
    thread at the next bytecode. So the handlers (`install_signal_exit`) also defer while
    a block is open."""
    global _held_depth
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, _EXIT_SIGNALS)
    _held_depth += 1
    try:
        yield
    finally:
        _held_depth -= 1
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        if _held_depth == 0 and _pending_signals:
            _deliver(_pending_signals[0])


def install_signal_exit() -> None:
    """On SIGTERM or SIGHUP, remove what unfinished output groups made and exit at once
    with 128 + the signal (no exception: see the module's docstring). Ctrl-C stays
    KeyboardInterrupt (the benchmarks keep the cells done); groups clean up on it too.
    Both wait for an open `signals_held` block to end."""
    handlers = {signal.SIGTERM: _terminate, signal.SIGHUP: _terminate, signal.SIGINT: _interrupt}
    for sig, handler in handlers.items():
        if sig == signal.SIGINT and signal.getsignal(sig) is not signal.default_int_handler:
            continue  # SIGINT ignored (a background job) or handled by the caller: leave it
        with contextlib.suppress(ValueError, OSError):  # not the main thread
            signal.signal(sig, handler)


def _terminate(signum: int, _frame: object) -> None:
    if _held_depth:
        _pending_signals.append(signum)
        return
    _discard_live_groups()
    os._exit(128 + signum)


def _interrupt(signum: int, _frame: object) -> None:
    if _held_depth:
        _pending_signals.append(signum)
        return
    raise KeyboardInterrupt


def _deliver(signum: int) -> None:
    _pending_signals.clear()
    (_interrupt if signum == signal.SIGINT else _terminate)(signum, None)


# ------------------------------------------------------------------ output groups


@dataclass
class _Target:
    path: Path
    placeholder: tuple[int, int] | None = None  # (dev, inode) of the empty file we created
    temp: str | None = None                     # the content, beside the target
    # an explicit name that was free: hard-linked into place at commit, so it is never
    # clobbered and never seen half made (a reader, the LOD cache, may be waiting for it)
    fresh: bool = False


_LIVE: list[OutputGroup] = []  # unfinished groups, for the signal handler and atexit


def _discard_live_groups() -> None:
    for group in list(_LIVE):
        group.discard()


atexit.register(_discard_live_groups)  # a group left open by a bug still leaves nothing


class OutputGroup:
    """Outputs claimed together and written all or nothing (see `claim_outputs`).

    `paths` are the claimed targets in order (with a free `-N` where asked). `write`
    puts a target's content in a temporary file beside it; `commit` renames every
    target into place together; `discard` removes everything the group made. As a
    context manager it commits on success and discards on any exception.
    """

    def __init__(self, overwrite: bool, exists: str) -> None:
        self.overwrite, self.exists = overwrite, exists
        self._targets: dict[Path, _Target] = {}
        self._folders: list[Path] = []  # created by this group, outermost first
        self._probed: set[Path] = set()
        self.finished = False
        _LIVE.append(self)

    @property
    def paths(self) -> list[Path]:
        return list(self._targets)

    def __enter__(self) -> OutputGroup:
        return self

    def __exit__(self, exc_type: object, *_: object) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()

    # ------------------------------------------------------------ claiming

    def add(self, path: str | Path) -> Path:
        """Claim one more explicitly named target (checked as `claim_outputs` checks them)."""
        path = Path(path)
        if path in self._targets:
            return path
        st = _replaceable(path, self.overwrite, self.exists)
        self._check_folder(path.parent, path)
        self._probe(path.parent, path)  # the folder must take the new file: fail now
        self._targets[path] = _Target(path, fresh=st is None)
        return path

    def folder(self, folder: str | Path) -> Path:
        """Make `folder` (and missing parents) for targets inside it; removed again, if
        still empty, when the group is discarded."""
        folder = Path(folder)
        if os.path.lexists(folder) and not folder.is_dir():
            raise ShadelabError(f"{folder}: exists and is not a folder")
        missing = []
        for parent in [folder, *folder.parents]:
            if os.path.lexists(parent):
                break
            missing.append(parent)
        for new in reversed(missing):
            with signals_held():
                try:
                    new.mkdir()
                except FileExistsError:
                    continue
                except OSError as exc:
                    raise ShadelabError(f"{new}: cannot create the folder: "
                                        f"{describe_os_error(exc)}") from None
                self._folders.append(new)
        return folder

    def _check_folder(self, folder: Path, path: Path) -> None:
        if not folder.is_dir():
            raise ShadelabError(f"{path}: folder {folder} does not exist")

    def _probe(self, folder: Path, path: Path) -> None:
        """Fail now, not after the work, where the folder takes no new file (read-only)."""
        if folder in self._probed:
            return
        try:
            with tempfile.TemporaryFile(dir=folder):
                pass
        except OSError as exc:
            raise ShadelabError(f"{path}: cannot write: {describe_os_error(exc)}") from None
        self._probed.add(folder)

    def _placeholder(self, path: Path) -> None:
        """Claim `path` by creating it empty, O_EXCL: the name is ours or the call fails."""
        with signals_held():
            try:
                fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            except FileExistsError:
                raise ShadelabError(f"{path}: {self.exists}") from None
            except OSError as exc:
                raise ShadelabError(f"{path}: cannot write: {describe_os_error(exc)}") from None
            st = os.fstat(fd)
            os.close(fd)
            self._targets[path] = _Target(path, placeholder=(st.st_dev, st.st_ino))

    def claim_free(self, names: list[Path]) -> list[Path]:
        """Claim `names`, or the first `-N` suffix free for all of them at once (default
        names: `x.png` and `x.json`, then `x-1.png` and `x-1.json`, ...)."""
        for n in range(_MAX_FREE_NAME_TRIES):
            candidates = [numbered(p, n) for p in names]
            if any(os.path.lexists(c) for c in candidates):
                continue  # taken: no need to try
            claimed: list[Path] = []
            try:
                for c in candidates:
                    self._check_folder(c.parent, c)
                    self._placeholder(c)
                    claimed.append(c)
                return claimed
            except ShadelabError:
                self._release(claimed)
                if not any(os.path.lexists(c) for c in candidates[len(claimed):]):
                    raise  # not a name taken meanwhile: a folder that takes no file
        raise ShadelabError(f"{names[0]}: no free name after {_MAX_FREE_NAME_TRIES} tries")

    def _release(self, paths: list[Path]) -> None:
        """Give back placeholders claimed for names that did not all come free together."""
        with signals_held():
            for path in paths:
                target = self._targets.pop(path)
                _remove_placeholder(path, target.placeholder)

    # ------------------------------------------------------------ content

    def write(self, path: str | Path, write: Callable[[BinaryIO], None]) -> Path:
        """Put a claimed target's content, through `write(f)`, in a temporary file beside it
        (fsynced: a full disk fails here, before any target is touched)."""
        target = self._targets[Path(path)]
        with signals_held():  # created and recorded together: a signal cannot split them
            try:
                fd, tmp = tempfile.mkstemp(prefix=".shadelab-", suffix=target.path.suffix,
                                           dir=target.path.parent)
            except OSError as exc:
                raise ShadelabError(f"{target.path}: cannot write: {describe_os_error(exc)}") from None
            old, target.temp = target.temp, tmp
        if old is not None:
            Path(old).unlink(missing_ok=True)
        try:
            with os.fdopen(fd, "wb") as f:
                write(f)
                f.flush()
                _debug_pause(tmp)
                os.fsync(f.fileno())
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        except OSError as exc:
            raise ShadelabError(f"{target.path}: cannot write: {describe_os_error(exc)}") from None
        return target.path

    def write_bytes(self, path: str | Path, data: bytes) -> Path:
        return self.write(path, lambda f: f.write(data))

    # ------------------------------------------------------------ the end

    def commit(self) -> list[Path]:
        """Rename every target's content into place, all with the exit signals held; on a
        failure, those already renamed are undone (the user's files with `overwrite` come
        back from a hard-linked copy) and nothing new is left."""
        if self.finished:
            return self.paths
        missing = [str(t.path) for t in self._targets.values() if t.temp is None]
        if missing:
            self.discard()
            raise RuntimeError(f"output group committed without content for {missing[0]}")
        with signals_held():
            try:
                self._check_unchanged()
                self._rename_all()
            except BaseException:
                self._discard_held()
                raise
            self._finish()
        return self.paths

    def _check_unchanged(self) -> None:
        """Each target is still our placeholder, or (overwrite) absent or a regular file."""
        for t in self._targets.values():
            try:
                st = os.lstat(t.path)
            except FileNotFoundError:
                st = None
            except OSError as exc:
                raise ShadelabError(f"{t.path}: cannot write: {describe_os_error(exc)}") from None
            if t.placeholder is not None:
                if st is None or (st.st_dev, st.st_ino) != t.placeholder:
                    raise ShadelabError(f"{t.path}: taken by another program meanwhile; "
                                        "nothing written")
            elif t.fresh and st is not None:  # created by someone else while we worked
                raise ShadelabError(f"{t.path}: {self.exists}")
            elif st is not None and not stat.S_ISREG(st.st_mode):
                raise ShadelabError(f"{t.path}: exists and is not a regular file "
                                    f"({_kind(st.st_mode)}); refusing to replace it")

    def _rename_all(self) -> None:
        """os.replace each temporary onto its target; on an error, undo those done."""
        backups = {t.path: _backup(t.path) for t in self._targets.values()
                   if t.placeholder is None and not t.fresh and os.path.lexists(t.path)}
        done: list[_Target] = []
        try:
            for t in self._targets.values():
                _put_in_place(t)
                done.append(t)
        except OSError as exc:
            failed = next(t for t in self._targets.values() if t not in done)
            for t in reversed(done):
                _undo_rename(t, backups.pop(t.path, ""))
            if isinstance(exc, FileExistsError):
                raise ShadelabError(f"{failed.path}: {self.exists}") from None
            raise ShadelabError(f"{failed.path}: cannot write: {describe_os_error(exc)}") from None
        finally:
            for backup in backups.values():
                if backup:
                    Path(backup).unlink(missing_ok=True)
        for t in done:
            t.placeholder, t.temp, t.fresh = None, None, False

    def discard(self) -> None:
        """Remove every temporary, placeholder and new folder of the group; idempotent."""
        with signals_held():
            self._discard_held()

    def _discard_held(self) -> None:
        for t in self._targets.values():
            if t.temp is not None:
                Path(t.temp).unlink(missing_ok=True)
                t.temp = None
            if t.placeholder is not None:
                _remove_placeholder(t.path, t.placeholder)
                t.placeholder = None
        for folder in reversed(self._folders):
            with contextlib.suppress(OSError):  # not empty: something else is in it now
                folder.rmdir()
        self._folders.clear()
        self._finish()

    def _finish(self) -> None:
        self.finished = True
        if self in _LIVE:
            _LIVE.remove(self)


def claim_outputs(paths: Iterable[str | Path] = (), *, overwrite: bool = False,
                  free_name: bool = False, exists: str = EXISTS,
                  folders: Iterable[str | Path] = ()) -> OutputGroup:
    """Claim a group of outputs before any work; write them with the group, commit at the end.

    - `paths`: the targets. With `free_name` they are default names: the first `-N`
      suffix free for all of them is claimed (atomically, safe against concurrent
      processes); otherwise each must be free, or with `overwrite` a regular file.
    - `exists`: what follows the path when a target is taken (`init` says it never
      replaces a file instead of suggesting --force).
    - `folders`: folders to create for targets added later (`OutputGroup.add`).
    A target that is a folder or a special file is refused even with `overwrite`.
    Every failure is a one-line ShadelabError, and leaves nothing of the group behind.
    """
    group = OutputGroup(overwrite, exists)
    try:
        for folder in folders:
            group.folder(folder)
        paths = [Path(p) for p in paths]
        if free_name and paths:
            group.claim_free(paths)
        else:
            for path in paths:
                group.add(path)
    except BaseException:
        group.discard()
        raise
    return group


def check_replaceable(paths: Iterable[str | Path], overwrite: bool, exists: str = EXISTS) -> None:
    """The one rule for a file an output would replace: refused unless `overwrite`, and
    refused even then unless it is a regular file (absent is fine)."""
    for path in paths:
        _replaceable(Path(path), overwrite, exists)


def _replaceable(path: Path, overwrite: bool, exists: str) -> os.stat_result | None:
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise ShadelabError(f"{path}: cannot write: {describe_os_error(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ShadelabError(f"{path}: exists and is not a regular file "
                            f"({_kind(st.st_mode)}); refusing to replace it")
    if not overwrite:
        raise ShadelabError(f"{path}: {exists}")
    return st


def numbered(path: Path, n: int) -> Path:
    """`path` for n = 0, else `stem-N.suffix` beside it."""
    return path if n == 0 else path.with_name(f"{path.stem}-{n}{path.suffix}")


def _backup(path: Path) -> str:
    """A hard link to the user's file, so a failed commit can put it back ('' if the
    filesystem has no hard links: then a failed commit cannot)."""
    tmp = tempfile.mktemp(prefix=".shadelab-", suffix=".bak", dir=path.parent)
    try:
        os.link(path, tmp)
    except OSError:
        return ""
    return tmp


def _put_in_place(t: _Target) -> None:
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


def _undo_rename(t: _Target, backup: str) -> None:
    """A renamed target of a failed commit: the user's file back from its hard-linked copy,
    or a new file removed (a replaced file without a copy keeps the new content: --force)."""
    if backup:
        os.replace(backup, t.path)
    elif t.placeholder is not None or t.fresh:
        Path(t.path).unlink(missing_ok=True)
    t.placeholder, t.temp, t.fresh = None, None, False


def _remove_placeholder(path: Path, ident: tuple[int, int]) -> None:
    """Remove our empty placeholder, never a file someone put there since."""
    with contextlib.suppress(OSError):
        st = os.lstat(path)
        if (st.st_dev, st.st_ino) == ident and st.st_size == 0:
            os.unlink(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _debug_pause(tmp: str) -> None:
    """With DEBUG_PAUSE_ENV=N (tests only), in the N-th write: say where, wait for a signal."""
    global _writes
    _writes += 1
    if os.environ.get(DEBUG_PAUSE_ENV) != str(_writes):
        return
    print(f"shadelab: debug: paused writing {tmp}", file=sys.stderr, flush=True)
    while True:
        time.sleep(3600)


# ------------------------------------------------------------------ one file


def write_atomic(path: str | Path, write: Callable[[BinaryIO], None],
                 overwrite: bool = False) -> Path:
    """Write one file through `write(f)`, atomically; refuse to replace one unless `overwrite`."""
    with claim_outputs([path], overwrite=overwrite) as group:
        group.write(path, write)
    return Path(path)


def write_text_atomic(path: str | Path, text: str, overwrite: bool = False) -> Path:
    """write_atomic for UTF-8 text."""
    data = text.encode("utf-8")
    return write_atomic(path, lambda f: f.write(data), overwrite)


def write_new(path: str | Path, write: Callable[[BinaryIO], None]) -> Path:
    """Write to `path`, or to the first free `stem-N.suffix` beside it if it is taken
    (claimed atomically: concurrent writers with the same default name each get their own)."""
    with claim_outputs([path], free_name=True) as group:
        group.write(group.paths[0], write)
    return group.paths[0]
