"""The exit signals: SIGTERM and SIGHUP end the process at once, after the registered
cleanups (app/outputs.py registers the removal of unfinished output groups); SIGINT stays
KeyboardInterrupt, except where it would be swallowed (below); `signals_held` defers all
three around steps that must not be cut in two.

The SIGTERM/SIGHUP handlers exit without raising: an exception raised by a signal handler
can land in any code, and third-party code that catches BaseException (trimesh's import
guards and some of its readers) would swallow it and carry on. SIGINT raises
KeyboardInterrupt (the benchmarks catch it to keep the cells done) only where that cannot
happen: landing inside an import or in trimesh's code, it exits as SIGTERM does, with 130.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from collections.abc import Callable, Iterator
from types import FrameType

_EXIT_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
_CLEANUPS: list[Callable[[], None]] = []  # run by the exiting handlers before the exit
INTERRUPTED = "shadelab: interrupted"  # Ctrl-C's one line, whichever way it ends the process


def on_exit_signal(cleanup: Callable[[], None]) -> None:
    """Run `cleanup` when SIGTERM or SIGHUP ends the process (`install_signal_exit`)."""
    _CLEANUPS.append(cleanup)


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
    KeyboardInterrupt (the benchmarks keep the cells done), groups clean up on it too, but
    inside an import or trimesh it exits at once with 130 and `INTERRUPTED`.
    All wait for an open `signals_held` block to end."""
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
    for cleanup in list(_CLEANUPS):
        cleanup()
    os._exit(128 + signum)


def _interrupt(signum: int, frame: FrameType | None) -> None:
    if _held_depth:
        _pending_signals.append(signum)
        return
    if not _may_swallow(frame or sys._getframe()):
        raise KeyboardInterrupt
    for cleanup in list(_CLEANUPS):
        cleanup()
    with contextlib.suppress(OSError):
        os.write(2, f"{INTERRUPTED}\n".encode())
    os._exit(128 + signum)


def _may_swallow(frame: FrameType | None) -> bool:
    """Whether the interrupted code is an import (trimesh's optional imports are guarded by
    `except BaseException`, and a module cut in two stays half made) or trimesh's own code
    (some of its readers catch BaseException too)."""
    while frame is not None:
        if (frame.f_code.co_filename.startswith("<frozen importlib")
                or str(frame.f_globals.get("__name__", "")).partition(".")[0] == "trimesh"):
            return True
        frame = frame.f_back
    return False


def _deliver(signum: int) -> None:
    _pending_signals.clear()
    (_interrupt if signum == signal.SIGINT else _terminate)(signum, None)
