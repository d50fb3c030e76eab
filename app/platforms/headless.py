"""Headless OpenGL contexts (EGL or OSMesa) for rendering without a display.

This module and the GLFW viewer are the only places that create GL contexts.

    with create_context("auto") as hc:      # EGL if it works, else OSMesa
        fbo = hc.ctx.framebuffer(...)       # render into FBOs; there is no screen

Each backend is a small class with ``create`` / ``make_current`` / ``unbind`` /
``release`` (after pyrender's platforms); `HeadlessContext` wraps one and owns
the rules below.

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

Contexts are current per thread: use one on the thread that created it.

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

import ctypes
import threading
from typing import Protocol

import moderngl

from app.errors import BackendError
from app.platforms.osmesa import OSMesaLoader

BACKENDS = ("auto", "egl", "osmesa")

# glcontext's EGL backend also dlopens libGL.so.1 (libgl1) for GL function pointers.
_EGL_PACKAGES = "apt-get install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri"
_OSMESA_PACKAGES = "apt-get install libosmesa6"
_INSTALL_HINT = f"install Mesa's EGL ({_EGL_PACKAGES}) or OSMesa ({_OSMESA_PACKAGES})"

_GL_SHADING_LANGUAGE_VERSION = 0x8B8C


class _Backend(Protocol):
    """What HeadlessContext needs from a backend."""

    name: str
    ctx: moderngl.Context

    def make_current(self) -> None: ...
    def unbind(self) -> None: ...
    def release(self) -> None: ...


class EGLBackend:
    """A surfaceless EGL context, created by moderngl's glcontext."""

    name = "egl"
    label = "EGL"
    packages = _EGL_PACKAGES

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx

    @classmethod
    def create(cls, require: int) -> EGLBackend:
        """Create a core context of at least `require` (glcontext makes it current)."""
        return cls(moderngl.create_standalone_context(require=require, backend="egl"))

    def make_current(self) -> None:
        """Bind; unbind first so glvnd cannot skip the bind (see module docstring)."""
        self.ctx.__exit__(None, None, None)
        self.ctx.__enter__()

    def unbind(self) -> None:
        """eglMakeCurrent(EGL_NO_CONTEXT), via glcontext."""
        self.ctx.__exit__(None, None, None)

    def release(self) -> None:
        """Destroy the context (moderngl calls glcontext's eglDestroyContext)."""
        self.ctx.release()


class OSMesaBackend:
    """An OSMesa context handed to moderngl as a custom loader (app/platforms/osmesa.py)."""

    name = "osmesa"
    label = "OSMesa"
    packages = _OSMESA_PACKAGES

    def __init__(self, ctx: moderngl.Context, loader: OSMesaLoader) -> None:
        self.ctx, self._loader = ctx, loader

    @classmethod
    def create(cls, require: int) -> OSMesaBackend:
        """Create a core context of at least `require`, current on return."""
        loader = OSMesaLoader.create(require)
        try:
            ctx = moderngl.create_context(require=require, standalone=True, context=loader)
        except Exception:
            loader.release()  # moderngl does not release what it rejected
            raise
        return cls(ctx, loader)

    def make_current(self) -> None:
        """OSMesaMakeCurrent with the loader's backing buffer."""
        self._loader.make_current()

    def unbind(self) -> None:
        """OSMesaMakeCurrent(NULL, ...)."""
        self._loader.unbind()

    def release(self) -> None:
        """Destroy the context (moderngl calls the loader's release)."""
        self.ctx.release()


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

    def __init__(self, impl: _Backend) -> None:
        self._impl = impl
        self.ctx: moderngl.Context = impl.ctx
        self.backend: str = impl.name
        self.ctx.gc_mode = "context_gc"
        self._released = False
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
            _state.live.remove(self)
            _restore(previous)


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


def _version_text(require: int) -> str:
    """330 -> '3.3'."""
    return f"{require // 100}.{require // 10 % 10}"


def create_context(backend: str = "auto", require: int = 330) -> HeadlessContext:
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
    """One line: what failed and what to install."""
    version = _version_text(require)
    if len(names) == 1:
        kind = _BACKEND_TYPES[names[0]]
        reason = failures[0].removeprefix(f"{kind.label}: ")
        return (
            f"{kind.label} backend: no OpenGL {version}+ core context ({reason}); "
            f"it needs a driver with OpenGL {version}+ ({kind.packages})"
        )
    return f"no headless OpenGL {version}+ ({'; '.join(failures)}): {_INSTALL_HINT}"


def gl_info(ctx: moderngl.Context | HeadlessContext) -> dict[str, str]:
    """Driver facts for logs and reports, the same keys whatever the backend.

    The context must be current. Keys: GL_VENDOR, GL_RENDERER, GL_VERSION,
    GL_SHADING_LANGUAGE_VERSION, GL_MAX_TEXTURE_SIZE, GL_MAX_RENDERBUFFER_SIZE,
    GL_MAX_SAMPLES.
    """
    if isinstance(ctx, HeadlessContext):
        ctx = ctx.ctx
    info = ctx.info
    return {
        "GL_VENDOR": str(info["GL_VENDOR"]),
        "GL_RENDERER": str(info["GL_RENDERER"]),
        "GL_VERSION": str(info["GL_VERSION"]),
        "GL_SHADING_LANGUAGE_VERSION": _glsl_version(ctx),
        "GL_MAX_TEXTURE_SIZE": str(info["GL_MAX_TEXTURE_SIZE"]),
        "GL_MAX_RENDERBUFFER_SIZE": str(info["GL_MAX_RENDERBUFFER_SIZE"]),
        "GL_MAX_SAMPLES": str(info["GL_MAX_SAMPLES"]),
    }


def _glsl_version(ctx: moderngl.Context) -> str:
    """glGetString(GL_SHADING_LANGUAGE_VERSION), which moderngl's `info` lacks.

    The function pointer comes from the context's own loader (glcontext's or
    ours), reached through moderngl's private ``mglo._context``; should that go
    away, fall back to the rule that from GL 3.3 on GLSL's version is GL's.
    """
    loader = getattr(ctx.mglo, "_context", None)
    address = loader.load_opengl_function("glGetString") if loader is not None else 0
    if address:
        get_string = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_uint)(address)
        value = get_string(_GL_SHADING_LANGUAGE_VERSION)
        if value:
            return value.decode("ascii", "replace")
    code = ctx.version_code
    return f"{code // 100}.{code % 100:02d}"
