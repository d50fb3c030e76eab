"""An OSMesa OpenGL context for moderngl, through ctypes on libOSMesa.

glcontext (moderngl's context library) has no OSMesa backend, but moderngl
accepts any object that can hand out GL function pointers; `OSMesaLoader` is
that object:

    loader = OSMesaLoader.create(require=330)
    ctx = moderngl.create_context(require=330, standalone=True, context=loader)

moderngl calls ``loader.load_opengl_function(name)`` for every GL entry point
it uses, ``__enter__``/``__exit__`` from ``Context.__enter__``/``__exit__`` and
``release()`` from ``Context.release()``.

`OSMesaBackend` wraps the loader and moderngl's context in the platforms'
protocol (app/platforms/base.py). Only this module touches libOSMesa;
app/platforms/headless.py decides when to use it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os

import moderngl

# From Mesa's GL/osmesa.h (not installed without libosmesa6-dev).
OSMESA_RGBA = 0x1908  # == GL_RGBA
OSMESA_FORMAT = 0x22
OSMESA_DEPTH_BITS = 0x30
OSMESA_STENCIL_BITS = 0x31
OSMESA_PROFILE = 0x33
OSMESA_CORE_PROFILE = 0x34
OSMESA_CONTEXT_MAJOR_VERSION = 0x36
OSMESA_CONTEXT_MINOR_VERSION = 0x37
GL_UNSIGNED_BYTE = 0x1401

PACKAGES = "apt-get install libosmesa6"

#: Environment variable naming the library to load instead (a soname or a path).
LIBRARY_ENV = "SHADELAB_OSMESA_LIBRARY"
DEFAULT_LIBRARY = "libOSMesa.so.8"

# Rendering goes to moderngl framebuffers, never to OSMesa's own colour
# buffer, so the buffer bound with OSMesaMakeCurrent only has to exist.
_BUFFER_SIZE = 16

# Versions tried when the caller needs no more than they offer: the newest
# one Mesa's llvmpipe has, then the oldest one moderngl works with.
_PREFERRED_VERSIONS = ((4, 5), (3, 3))


class OSMesaError(RuntimeError):
    """libOSMesa is missing or refused to create / bind a context (one line)."""


def library_name() -> str:
    """The library to load: $SHADELAB_OSMESA_LIBRARY, else libOSMesa.so.8."""
    return os.environ.get(LIBRARY_ENV) or DEFAULT_LIBRARY


@functools.cache
def _load(name: str) -> ctypes.CDLL:
    """Open libOSMesa and declare the prototypes used here (once per name)."""
    try:
        lib = ctypes.CDLL(name)
    except OSError as exc:
        found = ctypes.util.find_library("OSMesa") if name == DEFAULT_LIBRARY else None
        if not found:
            raise OSMesaError(str(exc)) from exc
        lib = ctypes.CDLL(found)
    c_void_p, c_int, c_uint = ctypes.c_void_p, ctypes.c_int, ctypes.c_uint
    lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(c_int), c_void_p]
    lib.OSMesaCreateContextAttribs.restype = c_void_p
    lib.OSMesaMakeCurrent.argtypes = [c_void_p, c_void_p, c_uint, c_int, c_int]
    lib.OSMesaMakeCurrent.restype = ctypes.c_ubyte
    lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
    lib.OSMesaGetProcAddress.restype = c_void_p
    lib.OSMesaDestroyContext.argtypes = [c_void_p]
    lib.OSMesaDestroyContext.restype = None
    return lib


def candidate_versions(require: int) -> list[tuple[int, int]]:
    """Core-profile versions to ask for, newest first, none below `require`.

    `require` is moderngl's version code (330 = 3.3). It is asked for itself
    too, so a caller needing 4.6 gets a clear refusal instead of 4.5.
    """
    wanted = {(require // 100, require // 10 % 10), *_PREFERRED_VERSIONS}
    return sorted((v for v in wanted if v[0] * 100 + v[1] * 10 >= require), reverse=True)


def _attribs(major: int, minor: int) -> ctypes.Array[ctypes.c_int]:
    """Attribute list: RGBA core profile, no depth/stencil (FBOs bring their own)."""
    values = [
        OSMESA_FORMAT, OSMESA_RGBA,
        OSMESA_DEPTH_BITS, 0,
        OSMESA_STENCIL_BITS, 0,
        OSMESA_PROFILE, OSMESA_CORE_PROFILE,
        OSMESA_CONTEXT_MAJOR_VERSION, major,
        OSMESA_CONTEXT_MINOR_VERSION, minor,
        0,
    ]  # fmt: skip
    return (ctypes.c_int * len(values))(*values)


# OSMesa is software only: with GALLIUM_DRIVER naming anything else (a typo, a GPU
# driver, zink without Vulkan) libOSMesa segfaults in OSMesaCreateContextAttribs.
SOFTWARE_DRIVERS = ("llvmpipe", "softpipe")


def check_gallium_driver() -> None:
    """OSMesaError, before libOSMesa is touched, when GALLIUM_DRIVER names no software driver."""
    driver = os.environ.get("GALLIUM_DRIVER")
    if driver is not None and driver not in SOFTWARE_DRIVERS:
        raise OSMesaError(f"GALLIUM_DRIVER={driver!r} is not one of the software drivers OSMesa "
                          f"renders with ({', '.join(SOFTWARE_DRIVERS)}); unset it or name one")


class OSMesaLoader:
    """One OSMesa context plus its backing buffer, in moderngl's loader protocol.

    The buffer is kept here because OSMesa renders into caller-owned memory:
    freeing it while the context lives would leave OSMesa a dangling pointer.
    """

    def __init__(self, lib: ctypes.CDLL, handle: int, version: tuple[int, int]) -> None:
        self._lib = lib
        self._handle: int | None = handle
        self.version = version  # the (major, minor) OSMesa accepted
        self._buffer = (ctypes.c_ubyte * (_BUFFER_SIZE * _BUFFER_SIZE * 4))()

    @classmethod
    def create(cls, require: int = 330) -> OSMesaLoader:
        """Create a core-profile context of at least `require` and make it current."""
        check_gallium_driver()
        lib = _load(library_name())
        for major, minor in candidate_versions(require):
            handle = lib.OSMesaCreateContextAttribs(_attribs(major, minor), None)
            if handle:
                loader = cls(lib, handle, (major, minor))
                try:
                    loader.make_current()
                except OSMesaError:
                    loader.release()
                    raise
                return loader
        wanted = f"{require // 100}.{require // 10 % 10}"
        raise OSMesaError(f"OSMesaCreateContextAttribs refused every core profile >= {wanted}")

    @property
    def released(self) -> bool:
        """True once the OSMesa context has been destroyed."""
        return self._handle is None

    def make_current(self) -> None:
        """Bind this context (and its buffer) to the calling thread."""
        if self._handle is None:
            raise OSMesaError("the OSMesa context was released")
        size = _BUFFER_SIZE
        if not self._lib.OSMesaMakeCurrent(
            self._handle, self._buffer, GL_UNSIGNED_BYTE, size, size
        ):
            raise OSMesaError("OSMesaMakeCurrent failed")

    def unbind(self) -> None:
        """Leave no OSMesa context current (Mesa accepts a NULL context and buffer)."""
        self._lib.OSMesaMakeCurrent(None, None, GL_UNSIGNED_BYTE, 0, 0)

    # --- moderngl's loader protocol -------------------------------------
    def load_opengl_function(self, name: str) -> int:
        """Address of GL function `name` (0 when Mesa does not know it)."""
        return self._lib.OSMesaGetProcAddress(name.encode("ascii")) or 0

    load = load_opengl_function  # glcontext's backends offer both names

    def __enter__(self) -> None:
        self.make_current()

    def __exit__(self, *exc_info: object) -> None:
        self.unbind()

    def release(self) -> None:
        """Destroy the context; safe to call again.

        Mesa unbinds a context that is destroyed while current, so this works
        either way; HeadlessContext unbinds first to keep the order explicit.
        """
        if self._handle is None:
            return
        self._lib.OSMesaDestroyContext(self._handle)
        self._handle = None


class OSMesaBackend:
    """The `Platform` protocol over an OSMesa context handed to moderngl as its loader."""

    name = "osmesa"
    label = "OSMesa"
    packages = PACKAGES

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
