"""Driver facts and the GL version every platform asks for, in one place."""

from __future__ import annotations

import ctypes
import platform
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import moderngl

GL_REQUIRE = 330  # OpenGL 3.3 core: what every context is created with, at least
_GL_SHADING_LANGUAGE_VERSION = 0x8B8C

ProcLoader = Callable[[str], int]


def version_text(require: int = GL_REQUIRE) -> str:
    """moderngl's version code as people write it: 330 -> '3.3'."""
    return f"{require // 100}.{require // 10 % 10}"


def context_loader(ctx: moderngl.Context) -> ProcLoader | None:
    """A GL function loader for `ctx`, through moderngl's (private) context loader.

    glcontext's (EGL) and ours (OSMesa) both offer ``load_opengl_function``;
    None when moderngl no longer exposes it (the GLFW window has glfw's own).
    """
    loader = getattr(ctx.mglo, "_context", None)
    return getattr(loader, "load_opengl_function", None)


class HasContext(Protocol):
    """Anything holding a moderngl context as `.ctx` (a HeadlessContext, a window)."""

    ctx: moderngl.Context


def gl_info(ctx: moderngl.Context | HasContext) -> dict[str, str]:
    """Driver facts for logs and reports, the same keys whatever the backend.

    The context must be current. Keys: GL_VENDOR, GL_RENDERER, GL_VERSION,
    GL_SHADING_LANGUAGE_VERSION, GL_MAX_TEXTURE_SIZE, GL_MAX_RENDERBUFFER_SIZE,
    GL_MAX_SAMPLES.
    """
    ctx = getattr(ctx, "ctx", ctx)
    info = ctx.info
    return {
        "GL_VENDOR": str(info["GL_VENDOR"]),
        "GL_RENDERER": str(info["GL_RENDERER"]),
        "GL_VERSION": str(info["GL_VERSION"]),
        "GL_SHADING_LANGUAGE_VERSION": glsl_version(ctx),
        "GL_MAX_TEXTURE_SIZE": str(info["GL_MAX_TEXTURE_SIZE"]),
        "GL_MAX_RENDERBUFFER_SIZE": str(info["GL_MAX_RENDERBUFFER_SIZE"]),
        "GL_MAX_SAMPLES": str(info["GL_MAX_SAMPLES"]),
    }


def glsl_version(ctx: moderngl.Context) -> str:
    """glGetString(GL_SHADING_LANGUAGE_VERSION), which moderngl's `info` lacks.

    Should moderngl's loader go away, fall back to the rule that from GL 3.3
    on GLSL's version is GL's.
    """
    load = context_loader(ctx)
    address = load("glGetString") if load is not None else 0
    if address:
        get_string = ctypes.CFUNCTYPE(ctypes.c_char_p, ctypes.c_uint)(address)
        value = get_string(_GL_SHADING_LANGUAGE_VERSION)
        if value:
            return value.decode("ascii", "replace")
    code = ctx.version_code
    return f"{code // 100}.{code % 100:02d}"


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else platform's best guess."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
