"""The Python API for tests and notebooks: load a scene, render it, get pixels.

    >>> from app.api import load_scene, render
    >>> image = render("assets/scenes/default.toml", mode="gouraud")   # (H, W, 3) uint8
"""

import atexit
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.platforms.headless import HeadlessContext, create_context
from app.render.renderer import Renderer
from app.render.request import DrawRequest, RenderOptions
from app.resources import default_scene_path
from app.scene.contract import MODES, Scene
from app.scene.parse import load_scene, load_scene_or_mesh

__all__ = ["load_scene", "load_scene_or_mesh", "render", "render_modes", "default_scene_path"]


class _Contexts(threading.local):
    """One headless context per backend and thread, kept for the process's lifetime.

    Creating and destroying a context per call leaked about 40 KB a call inside
    Mesa (EGL and OSMesa alike); reusing one costs nothing and leaks nothing.
    """

    def __init__(self) -> None:
        self.by_backend: dict[str, HeadlessContext] = {}


_contexts = _Contexts()


def shared_context(backend: str = "auto") -> HeadlessContext:
    """This thread's context for `backend`, created on first use, made current."""
    headless = _contexts.by_backend.get(backend)
    if headless is None or headless.released:
        headless = _contexts.by_backend[backend] = create_context(backend)
    headless.make_current()
    return headless


@atexit.register
def _release_contexts() -> None:
    for headless in _contexts.by_backend.values():
        headless.release()
    _contexts.by_backend.clear()


def _as_scene(scene: Scene | str | Path | None) -> Scene:
    if scene is None:
        return load_scene(default_scene_path())
    return scene if isinstance(scene, Scene) else load_scene_or_mesh(scene)


def render_modes(scene: Scene | str | Path | None = None, modes: tuple[str, ...] = MODES,
                 size: tuple[int, int] | None = None,
                 backend: str = "auto", shaders: str = "specialised",
                 after: Callable[[Renderer], None] | None = None,
                 max_memory: int | None = None,
                 notes: Callable[[list[str]], None] | None = None) -> dict[str, np.ndarray]:
    """Render a scene (a Scene, a TOML file or a mesh file; default: the bundled scene)
    headless in each mode.

    `shaders`: "specialised" (programs generated from the scene) or "uber".
    `after(renderer)` runs once the modes are rendered, before the context goes
    (the CLI dumps the programs' GLSL there). `max_memory`: the memory budget in
    bytes (app/scene/budget.py; default half the available memory). `notes(lines)`
    gets the load's notes (faces dropped, a texture ignored) once the scene is loaded.
    """
    scene = _as_scene(scene)
    headless = shared_context(backend)
    renderer = Renderer(headless.ctx, options=RenderOptions(shaders, max_memory=max_memory))
    try:
        renderer.load(scene)
        if notes is not None:
            notes(renderer.notes)
        images = {mode: renderer.render(DrawRequest(mode, size)).color for mode in modes}
        if after is not None:
            after(renderer)
        return images
    finally:
        renderer.release()
        headless.gc()


def render(scene: Scene | str | Path | None = None, mode: str | None = None,
           size: tuple[int, int] | None = None, backend: str = "auto") -> np.ndarray:
    """Render one mode (default: the scene's) and return an (H, W, 3) uint8 image."""
    scene = _as_scene(scene)
    mode = mode or scene.render.mode
    return render_modes(scene, (mode,), size, backend)[mode]
