"""Loading a dropped or changed scene without stopping the window.

The files are refused before they are opened when they could block (app/files.py: regular
files only, opened non-blocking; what a mesh names through mesh_io.ReferenceResolver), so
no read can wait for ever. What remains is a load that is slow (a 2 GiB mesh, a stalled
network folder): the parse runs on a worker thread while the window keeps drawing the last
good scene, and a load not done within its bound is abandoned with a message (its thread
is left to finish on its own; its result is dropped). Building the GPU meshes stays on the
window's thread, which owns the GL context.
"""

from __future__ import annotations

import threading

from app.errors import ShadelabError, one_line
from app.geometry.mesh_io import load_mesh_file
from app.scene.budget import check_budget, estimate
from app.scene.contract import Scene
from app.viewer.options import LOAD_TIMEOUT
from app.viewer.scene_source import SceneSource, same_camera


class PendingLoad:
    """One scene or mesh file parsed on a worker thread: `poll(now)` says how it stands."""

    def __init__(self, source: SceneSource, reason: str, memory_limit: int | None,
                 timeout: float = LOAD_TIMEOUT) -> None:
        self.source, self.reason, self.timeout = source, reason, timeout  # reason: drop, reload
        self.scene: Scene | None = None
        self.message = f"loading {source.path.name} ..."  # the HUD's while it lasts
        self.error = ""
        self._limit = memory_limit
        self._started: float | None = None  # the window's clock at the first poll
        self._done = threading.Event()
        threading.Thread(target=self._run, name=f"load {source.path.name}", daemon=True).start()

    def _run(self) -> None:
        try:
            scene = self.source.load()
            check_budget(estimate(scene), self._limit, scene.source)  # before reading meshes
            for path in dict.fromkeys(o.mesh_path() for o in scene.objects):
                if path is not None:
                    load_mesh_file(path)  # parsed here, so the window's build finds it cached
            self.scene = scene
        except ShadelabError as exc:
            self.error = str(exc)
        except Exception as exc:  # a reader's own failure: one line, never a traceback
            self.error = one_line(f"{self.source.path}: cannot load: {type(exc).__name__}: {exc}")
        finally:
            self._done.set()

    def outcome(self, now: float) -> str | None:
        """None while loading within the bound, else the error ('' once `scene` is loaded);
        past the bound, the load is abandoned (`now`: the window's clock)."""
        if self._done.is_set():
            return self.error
        if self._started is None:
            self._started = now
        if now - self._started > self.timeout:
            return f"{self.source.path}: not loaded within {self.timeout:g} s: abandoned"
        return None

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the load is done (tests and scripts); whether it is."""
        return self._done.wait(timeout)


class SceneLoads:
    """The viewer controller's loads (app/viewer/controller.py): a dropped file or a changed
    scene starts one, `finish_load` (called by the controller's tick) installs it."""

    loading: PendingLoad | None  # and what the controller has: its source, status, hooks,
    # options, renderer, scene watcher, say(), _error(), _install() and _file_camera

    def reload_scene(self) -> None:
        """Load the scene file again (on a worker); an error keeps the last good scene."""
        self._start_load(self.source, "reload")

    def _start_load(self, source: SceneSource, reason: str) -> None:
        """A new load replaces a pending one (whose result is then dropped)."""
        self.loading = PendingLoad(source, reason, self.renderer.max_memory,
                                   self.options.load_timeout)
        self.status.message = self.loading.message

    def finish_load(self, now: float) -> None:
        """Install a load that is done, or abandon one past its bound; the last good scene
        is drawn meanwhile and kept on any error."""
        load, outcome = self.loading, self.loading.outcome(now)
        if outcome is None:  # still loading
            return
        self.loading = None
        if self.status.message == load.message:
            self.status.message = ""
        error = outcome or self._install_loaded(load)
        if load.reason == "reload":
            self.status.scene_error = error
            self.hooks.announce(f"scene error: {error}" if error else
                                f"scene reloaded: {self.source.path}")
        elif error:
            self._error(f"cannot load {load.source.path.name}: {error}")
            self.hooks.announce(f"load error: {error}")
        else:
            self.source, self.status.scene_error = load.source, ""
            self.say(f"loaded: {load.source.path}")
        self.scene_watcher.rescan()  # the set of mesh files may have changed

    def _install_loaded(self, load: PendingLoad) -> str:
        """Install a loaded scene; the error ('' if none)."""
        keep = load.reason == "reload" and same_camera(load.scene.camera, self._file_camera)
        try:
            self._install(load.scene, keep_camera=keep)
        except ShadelabError as exc:
            return str(exc)
        return ""
