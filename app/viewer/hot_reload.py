"""Change detection by polling mtimes (no inotify dependency; works on every OS).

Polled a few times per second from the render loop, not every frame: a stat
per shader file per frame would show up in the frame time of small scenes.
"""

import os
from collections.abc import Callable, Iterable
from pathlib import Path

from app.render.renderer import Renderer
from app.render.shader_source import ShaderCompileError

SHADER_SUFFIXES = (".vert", ".frag", ".geom", ".glsl")

Stamp = tuple[int, int] | None  # (mtime_ns, size); None while the file is missing


def _stamp(path: Path) -> Stamp:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


class FileWatcher:
    """Reports, on poll(), which of a set of files changed since the last poll.

    `paths` is called on every poll so the watched set can follow the scene
    (a scene reload may reference other mesh files) or a folder's contents.
    """

    def __init__(self, paths: Callable[[], Iterable[Path]], interval: float = 0.25) -> None:
        self._paths = paths
        self.interval = interval
        self._stamps: dict[Path, Stamp] = {}
        self._next = 0.0
        self.rescan()

    def rescan(self) -> None:
        """Take the current state as the new baseline (after loading what changed)."""
        self._stamps = {p: _stamp(p) for p in self._paths()}

    def poll(self, now: float) -> list[Path]:
        """The files whose mtime or size changed (or that appeared or vanished)."""
        if now < self._next:
            return []
        self._next = now + self.interval
        current = {p: _stamp(p) for p in self._paths()}
        changed = [p for p, s in current.items() if p not in self._stamps or self._stamps[p] != s]
        changed += [p for p in self._stamps if p not in current]
        self._stamps = current
        return changed


def shader_files(folder: Path) -> list[Path]:
    """The GLSL sources in a folder (the renderer's and the overlays')."""
    try:
        return sorted(p for p in folder.iterdir() if p.suffix in SHADER_SUFFIXES)
    except OSError:
        return []


def recompile_shaders(renderer: Renderer) -> list[str]:
    """Recompile every program (shading and overlays share one cache), all or none; the errors."""
    for gpu in renderer.gpu_meshes:  # GpuMesh keys vertex arrays by GL program name:
        for program in renderer.programs.programs.values():  # drop them before it is reused
            gpu.forget(program)
    try:
        renderer.programs.reload()
    except ShaderCompileError as exc:
        return [str(exc)]
    return []
