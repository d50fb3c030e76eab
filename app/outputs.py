"""Writing outputs without ever losing what is there.

Every command's files are one group (`claim_outputs`): an image and its sidecar, a
strip's per-mode files, a folder of gallery files. Every target is checked before any
work, and default names are claimed then too (an empty placeholder created O_EXCL, so
two processes never pick the same `-N`); content goes to temporary files beside the
targets, and `commit` puts them all in place with the exit signals held (a free explicit
name is hard-linked, so it is never clobbered nor seen half made). Any failure, Ctrl-C,
SIGTERM or SIGHUP before that leaves nothing new: temporaries, placeholders and folders
the group made are removed (app/signals.py runs the removal before the exit). A file
the user had is replaced only with `overwrite`, and never when it is not a regular file
(a folder, a FIFO, `/dev/null`): app/output_steps.py holds that rule and the steps.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import stat
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import BinaryIO

from app.errors import ShadelabError
from app.files import describe_os_error, file_kind
from app.output_steps import (
    EXISTS,
    Target,
    backup_of,
    debug_pause,
    numbered,
    put_in_place,
    remove_placeholder,
    replaceable,
    umask,
    undo_rename,
)
from app.signals import on_exit_signal, signals_held

_MAX_FREE_NAME_TRIES = 10_000


_LIVE: list[OutputGroup] = []  # unfinished groups, for the signal handler and atexit


def _discard_live_groups() -> None:
    for group in list(_LIVE):
        group.discard()


atexit.register(_discard_live_groups)  # a group left open by a bug still leaves nothing
on_exit_signal(_discard_live_groups)


class OutputGroup:
    """Outputs claimed together and written all or nothing (see `claim_outputs`).

    `paths` are the claimed targets in order (with a free `-N` where asked). `write`
    puts a target's content in a temporary file beside it; `commit` renames every
    target into place together; `discard` removes everything the group made. As a
    context manager it commits on success and discards on any exception.
    """

    def __init__(self, overwrite: bool, exists: str) -> None:
        self.overwrite, self.exists = overwrite, exists
        self._targets: dict[Path, Target] = {}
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
        st = replaceable(path, self.overwrite, self.exists)
        self._check_folder(path.parent, path)
        self._probe(path.parent, path)  # the folder must take the new file: fail now
        # free now: never clobbered later, unless replacing is allowed (then a file that
        # another writer puts there meanwhile is replaced like one that was there)
        self._targets[path] = Target(path, fresh=st is None and not self.overwrite)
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
            self._targets[path] = Target(path, placeholder=(st.st_dev, st.st_ino))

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
                remove_placeholder(path, target.placeholder)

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
                debug_pause(tmp)
                os.fsync(f.fileno())
            os.chmod(tmp, 0o666 & ~umask())  # mkstemp makes 0600; give the usual mode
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
                                    f"({file_kind(st.st_mode)}); refusing to replace it")

    def _rename_all(self) -> None:
        """os.replace each temporary onto its target; on an error, undo those done."""
        backups = {t.path: backup_of(t.path) for t in self._targets.values()
                   if t.placeholder is None and not t.fresh and os.path.lexists(t.path)}
        done: list[Target] = []
        try:
            for t in self._targets.values():
                put_in_place(t)
                done.append(t)
        except OSError as exc:
            failed = next(t for t in self._targets.values() if t not in done)
            for t in reversed(done):
                undo_rename(t, backups.pop(t.path, ""))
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
                remove_placeholder(t.path, t.placeholder)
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
