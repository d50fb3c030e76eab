"""The Python API for tests and notebooks: load a scene, render it, get pixels.

    >>> from app.api import load_scene, render
    >>> image = render("assets/scenes/default.toml", mode="gouraud")   # (H, W, 3) uint8
"""

from __future__ import annotations

import atexit
import contextlib
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.platforms.headless import HeadlessContext, create_context, current_context
from app.render.programs import ProgramCache
from app.render.renderer import Renderer
from app.render.request import DrawRequest, RenderOptions
from app.resources import default_scene_path
from app.scene.contract import MODES, Scene
from app.scene.parse import load_scene, load_scene_or_mesh
from app.scene.visibility import blank_warning

__all__ = ["load_scene", "load_scene_or_mesh", "render", "render_modes", "default_scene_path"]


@dataclass
class _Pooled:
    """A headless context and its program cache, held between calls so that a render
    compiles only the programs it has not seen (each compile left ~1-5 KB behind in the
    driver and moderngl: the single-thread growth per call)."""

    headless: HeadlessContext
    programs: ProgramCache


class _Pool:
    """Headless contexts per backend, lent to one call at a time, whatever its thread.

    Creating and destroying a context per call leaked about 40 KB a call inside Mesa;
    one context per thread (the earlier design) was never released when its thread
    ended, about 5 MB per thread. The pool holds as many contexts as calls ran at once,
    each unbound between calls so that another thread can make it current.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._idle: dict[str, list[_Pooled]] = {}
        self._all: list[_Pooled] = []

    def take(self, backend: str) -> _Pooled:
        with self._lock:
            idle = self._idle.setdefault(backend, [])
            while idle:
                pooled = idle.pop()
                if not pooled.headless.released:
                    return pooled
        headless = create_context(backend)  # outside the lock: it takes a while
        pooled = _Pooled(headless, ProgramCache.shared(headless.ctx))
        with self._lock:
            self._all.append(pooled)
        return pooled

    def give(self, backend: str, pooled: _Pooled) -> None:
        with self._lock:
            self._idle.setdefault(backend, []).append(pooled)

    def release(self) -> None:
        with self._lock:
            held, self._all, self._idle = self._all, [], {}
        for pooled in held:
            if not pooled.headless.released:
                pooled.headless.make_current()
                pooled.programs.let_go()
                pooled.headless.release()


_pool = _Pool()
atexit.register(_pool.release)


@contextlib.contextmanager
def headless_context(backend: str = "auto") -> Iterator[HeadlessContext]:
    """A pooled headless context for `backend`, current on this thread for the block; then
    unbound (and whatever was current before made current again) and back in the pool."""
    pooled = _pool.take(backend)
    previous = current_context()
    try:
        pooled.headless.make_current()
        yield pooled.headless
    finally:
        try:
            pooled.headless.gc()
            pooled.headless.unbind()
            if previous is not None and previous is not pooled.headless and not previous.released:
                previous.make_current()
        finally:
            _pool.give(backend, pooled)


def _as_scene(scene: Scene | str | Path | None) -> Scene:
    if scene is None:
        return load_scene(default_scene_path())
    return scene if isinstance(scene, Scene) else load_scene_or_mesh(scene)


def render_modes(scene: Scene | str | Path | None = None, modes: tuple[str, ...] = MODES,
                 size: tuple[int, int] | None = None,
                 backend: str = "auto", shaders: str = "specialised",
                 after: Callable[[Renderer], None] | None = None,
                 max_memory: int | None = None,
                 notes: Callable[[list[str]], None] | None = None,
                 warnings: Callable[[list[str]], None] | None = None) -> dict[str, np.ndarray]:
    """Render a scene (a Scene, a TOML file or a mesh file; default: the bundled scene)
    headless in each mode.

    `shaders`: "specialised" (programs generated from the scene) or "uber".
    `after(renderer)` runs once the modes are rendered, before the context goes
    (the CLI dumps the programs' GLSL there). `max_memory`: the memory budget in
    bytes (app/scene/budget.py; default half the available memory). `notes(lines)`
    gets the load's notes (faces dropped, a texture ignored) once the scene is loaded;
    `warnings(lines)` gets one line when every image shows only the background, saying
    why (app/scene/visibility.py).
    """
    scene = _as_scene(scene)
    with headless_context(backend) as headless:
        renderer = Renderer(headless.ctx, options=RenderOptions(shaders, max_memory=max_memory))
        try:
            renderer.load(scene)
            if notes is not None:
                notes(renderer.notes)
            images = {mode: renderer.render(DrawRequest(mode, size)).color for mode in modes}
            if warnings is not None:
                warnings(blank_warning(renderer.scene, renderer.meshes, renderer.scene_camera,
                                       list(images.values()), size or scene.render.size))
            if after is not None:
                after(renderer)
            return images
        finally:
            renderer.release()


def render(scene: Scene | str | Path | None = None, mode: str | None = None,
           size: tuple[int, int] | None = None, backend: str = "auto") -> np.ndarray:
    """Render one mode (default: the scene's) and return an (H, W, 3) uint8 image."""
    scene = _as_scene(scene)
    mode = mode or scene.render.mode
    return render_modes(scene, (mode,), size, backend)[mode]
