"""Accounting of GL objects: a registry of what the viewer allocates, and a driver probe.

The registry is the viewer's own bookkeeping (whoever allocates releases).
The probe asks the driver itself (glIsBuffer, glIsTexture, ...) which names
are alive, so a leak anywhere in the process — viewer, renderer or moderngl —
shows up in the soak test, not only leaks the registry knows about.
"""

import ctypes
import os
from collections import Counter

from app.platforms.info import ProcLoader

# glIs* per object kind. Programs and shaders share one name space.
_PROBES = ("Buffer", "Texture", "Framebuffer", "Renderbuffer", "VertexArray", "Program",
           "Shader", "Query", "Sampler")
PROBE_NAMES = 8192  # names 1..N are probed; the viewer's whole working set is far below


class GLRegistry:
    """Live moderngl objects allocated by the viewer, by kind; release() forgets them."""

    def __init__(self) -> None:
        self._live: dict[int, object] = {}

    def track(self, obj: object) -> object:
        """Remember `obj` (returned, for `x = reg.track(ctx.texture(...))`)."""
        self._live[id(obj)] = obj
        return obj

    def release(self, obj: object | None) -> None:
        """Release a tracked object; None is ignored so callers need no checks."""
        if obj is None:
            return
        self._live.pop(id(obj), None)
        obj.release()

    def release_all(self) -> None:
        for obj in list(self._live.values()):
            self.release(obj)

    def counts(self) -> dict[str, int]:
        return dict(Counter(type(obj).__name__ for obj in self._live.values()))

    def __len__(self) -> int:
        return len(self._live)


def probe_gl_objects(loader: ProcLoader | None, limit: int = PROBE_NAMES) -> dict[str, int]:
    """How many names of each kind the driver reports alive in the current context."""
    if loader is None:
        return {}
    counts: dict[str, int] = {}
    for kind in _PROBES:
        address = loader(f"glIs{kind}")
        if not address:
            continue
        is_alive = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(address)
        counts[kind.lower()] = sum(1 for name in range(1, limit + 1) if is_alive(name))
    return counts


def rss_bytes() -> int:
    """Resident set size of this process (Linux /proc/self/statm), 0 elsewhere."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0
