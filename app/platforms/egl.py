"""A surfaceless EGL context, created by moderngl's glcontext (the default headless platform)."""

from __future__ import annotations

import os

import moderngl

# glcontext's EGL backend also dlopens libGL.so.1 (libgl1) for GL function pointers.
PACKAGES = "apt-get install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri"


class EGLBackend:
    """The `Platform` protocol over glcontext's EGL context."""

    name = "egl"
    label = "EGL"
    packages = PACKAGES

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx

    @classmethod
    def create(cls, require: int) -> EGLBackend:
        """Create a core context of at least `require` (glcontext makes it current).

        Mesa's libEGL prints its warnings (`failed to create dri2 screen`, for a bad
        GALLIUM_DRIVER) straight to stderr, lines beside our one-line error: unless the
        user chose a level, it is asked for fatal errors only (read when libEGL loads).
        """
        os.environ.setdefault("EGL_LOG_LEVEL", "fatal")
        return cls(moderngl.create_standalone_context(require=require, backend="egl"))

    def make_current(self) -> None:
        """Bind; unbind first so glvnd cannot skip the bind (see app/platforms/headless.py)."""
        self.ctx.__exit__(None, None, None)
        self.ctx.__enter__()

    def unbind(self) -> None:
        """eglMakeCurrent(EGL_NO_CONTEXT), via glcontext."""
        self.ctx.__exit__(None, None, None)

    def release(self) -> None:
        """Destroy the context (moderngl calls glcontext's eglDestroyContext)."""
        self.ctx.release()
