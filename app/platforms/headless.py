"""Headless OpenGL contexts (EGL or OSMesa) for rendering without a display.

With the windows (app/platforms/glfw_window.py, headless_window.py), the only code that
creates GL contexts.

    with create_context("auto") as hc:      # EGL if it works, else OSMesa
        fbo = hc.ctx.framebuffer(...)       # render into FBOs; there is no screen

Each backend (app/platforms/egl.py, app/platforms/osmesa.py) implements the
`Platform` protocol of app/platforms/base.py (after pyrender's platforms);
`HeadlessContext` wraps one and owns the rules below. Driver facts (`gl_info`)
are in app/platforms/info.py.

Which context is current, and why it matters
--------------------------------------------
moderngl sends every GL call to whatever context is current on the thread.
Mesa's EGL driver and libOSMesa are two copies of Mesa that share one
dispatch table (libglapi), so an OSMesa bind silently redirects the calls of
an EGL context too, and glvnd's libEGL then skips re-binding the EGL context
because it still believes it is current. Hence:

* every context is unbound through its own library before another is bound,
  and EGL's make_current unbinds before it binds;
* creating a context makes it current; releasing the current context makes
  the previously current (or else the newest live) context current again, so
  a long-lived context (the test suite's ``gl_ctx``) survives short-lived ones;
* use ``make_current()`` to switch, not moderngl's ``with ctx:``: that only
  calls the library's bind (for EGL possibly skipped, see above) and its exit
  leaves no context current. A bind done that way behind this module's back is
  survived (EGL's unbind-then-bind), but the module no longer knows what is
  current until the next ``make_current()``.

Contexts are current per thread. A context may move to another thread once it is
unbound (``unbind()``) on the thread that had it: the API's pool lends its contexts
to whichever thread calls.

Garbage collection
------------------
Contexts use moderngl's ``gc_mode = "context_gc"``: a dropped moderngl object
is queued on its own context and deleted by `HeadlessContext.gc()` (called by
`release()`, by the test fixtures after each test, and by long-running callers
when they like, e.g. once per frame). moderngl's docs suggest ``"auto"`` for
standalone contexts, but with several contexts alive ``"auto"`` deletes GL
names in whichever context happens to be current, i.e. possibly someone
else's texture or buffer.
"""

from __future__ import annotations

import os
import threading

import moderngl

from app.errors import BackendError
from app.platforms import egl, osmesa
from app.platforms.base import Platform
from app.platforms.egl import EGLBackend
from app.platforms.info import GL_REQUIRE, version_text
from app.platforms.osmesa import OSMesaBackend

#: The one list of headless backend choices (the CLI's --backend, the API, the benches).
BACKENDS = ("auto", "egl", "osmesa")

_INSTALL_HINT = f"install Mesa's EGL ({egl.PACKAGES}) or OSMesa ({osmesa.PACKAGES})"


_BACKEND_TYPES: dict[str, type[EGLBackend] | type[OSMesaBackend]] = {
    "egl": EGLBackend,
    "osmesa": OSMesaBackend,
}


class _ThreadState(threading.local):
    """Per-thread bookkeeping: GL contexts are current per thread."""

    def __init__(self) -> None:
        self.current: HeadlessContext | None = None
        self.live: list[HeadlessContext] = []  # in creation order


_state = _ThreadState()


class HeadlessContext:
    """A current-able headless GL context; a context manager that releases on exit.

    Attributes:
        ctx: the moderngl context (``gc_mode == "context_gc"``).
        backend: ``"egl"`` or ``"osmesa"``, the backend actually used.
    """

    def __init__(self, impl: Platform) -> None:
        self._impl = impl
        self.ctx: moderngl.Context = impl.ctx
        self.backend: str = impl.name
        self.ctx.gc_mode = "context_gc"
        self._released = False
        self._live = _state.live  # the creating thread's list (release may run elsewhere)
        _state.live.append(self)
        _state.current = self  # backends create their context current

    def __repr__(self) -> str:
        state = "released" if self._released else f"GL {self.ctx.version_code}"
        return f"<HeadlessContext {self.backend} {state}>"

    def __enter__(self) -> HeadlessContext:
        self.make_current()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()

    @property
    def released(self) -> bool:
        """True once `release()` has run."""
        return self._released

    def make_current(self) -> None:
        """Make this the calling thread's current context."""
        if self._released:
            raise BackendError(f"the {self.backend} OpenGL context was already released")
        _unbind_other(self)
        self._impl.make_current()
        _state.current = self
        if self not in _state.live:  # lent to this thread (unbind): it returns to it
            self._live = _state.live
            _state.live.append(self)

    def unbind(self) -> None:
        """Leave this context current on no thread (if the calling thread has it), so that
        another thread may make it current."""
        if _state.current is self:
            self._impl.unbind()
            _state.current = None
        if self in self._live:  # no thread's to go back to until made current again
            self._live.remove(self)

    def gc(self) -> int:
        """Delete the GL objects of moderngl objects dropped since the last call; how many.

        Makes this context current first: the names belong to it. Use this, not
        ``ctx.gc()``, which raises on an object released by hand and then dropped
        (its queue entry is then an InvalidObject; moderngl issue #695).
        """
        self.make_current()
        count = 0
        while self.ctx.objects:
            obj = self.ctx.objects.popleft()
            if not isinstance(obj, moderngl.InvalidObject):
                obj.release()
                count += 1
        return count

    def release(self) -> None:
        """Delete dead objects, destroy the context, restore the previous one. Idempotent."""
        if self._released:
            return
        previous = _state.current
        try:
            self.gc()
        finally:  # destroy the context even if deleting an object failed
            self._impl.unbind()
            _state.current = None
            self._impl.release()
            self._released = True
            if self in self._live:
                self._live.remove(self)
            _restore(previous)


def current_context() -> HeadlessContext | None:
    """The calling thread's current context (made current through this module), if any."""
    return _state.current


def _unbind_other(context: HeadlessContext) -> None:
    """Unbind the current context if it is another one, through its own library."""
    current = _state.current
    if current is not None and current is not context:
        current._impl.unbind()
        _state.current = None


def _restore(previous: HeadlessContext | None) -> None:
    """Make `previous` current again, else the newest live context, if any."""
    if previous is None or previous.released:
        previous = _state.live[-1] if _state.live else None
    if previous is not None:
        previous.make_current()


def _one_line(exc: BaseException) -> str:
    """An exception as one short line (the CLI prints errors as one line)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def create_context(backend: str = "auto", require: int = GL_REQUIRE) -> HeadlessContext:
    """Create a headless core-profile context of OpenGL `require` or newer, made current.

    `backend` is one of `BACKENDS`; ``"auto"`` tries EGL, then OSMesa.
    Raises BackendError (one line, saying what to install) when none works.
    """
    if backend not in BACKENDS:
        choices = ", ".join(BACKENDS)
        raise BackendError(f"unknown OpenGL backend {backend!r} (choose one of {choices})")
    names = ("egl", "osmesa") if backend == "auto" else (backend,)
    previous = _state.current
    if previous is not None:
        # The new context's first bind must not find another Mesa copy's context current.
        previous._impl.unbind()
        _state.current = None
    failures: list[str] = []
    for name in names:
        kind = _BACKEND_TYPES[name]
        try:
            return HeadlessContext(kind.create(require))
        except Exception as exc:  # glcontext raises bare Exception, moderngl ValueError/Error
            failures.append(f"{kind.label}: {_one_line(exc)}")
    _restore(previous)
    raise BackendError(_failure_message(names, failures, require))


def _failure_message(names: tuple[str, ...], failures: list[str], require: int) -> str:
    """One line: what failed and what to install (or to unset: a GALLIUM_DRIVER that names
    no driver fails every backend)."""
    version = version_text(require)
    driver = os.environ.get("GALLIUM_DRIVER")
    unset = "" if driver is None or any("GALLIUM_DRIVER" in f for f in failures) else \
        f"; GALLIUM_DRIVER={driver!r} is set: unset it to use llvmpipe"
    if len(names) == 1:
        kind = _BACKEND_TYPES[names[0]]
        reason = failures[0].removeprefix(f"{kind.label}: ")
        return (
            f"{kind.label} backend: no OpenGL {version}+ core context ({reason}{unset}); "
            f"it needs a driver with OpenGL {version}+ ({kind.packages})"
        )
    return f"no headless OpenGL {version}+ ({'; '.join(failures)}{unset}): {_INSTALL_HINT}"
