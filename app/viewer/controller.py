"""Viewer state and actions, independent of the window system.

The window layer (window.py, or a test with a headless context) calls the
backend-neutral callbacks — on_key, on_drag, on_scroll, on_resize, on_drop,
tick, on_render — like moderngl-window's WindowConfig. The controller never
creates a context; all shading is `Renderer.draw`, unchanged.
"""

import copy
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import moderngl
import numpy as np

from app.errors import ShadelabError
from app.images import unique_path, write_png
from app.render.renderer import DrawStats, Renderer
from app.render.shader_source import ShaderCompileError
from app.resources import default_scene_path
from app.resources import shader_dir as default_shader_dir
from app.scene.contract import MODES, Camera, Light, Scene
from app.scene.parse import load_scene_or_mesh
from app.viewer import edits, keymap
from app.viewer.camera import OrbitCamera
from app.viewer.glstate import GLRegistry, ProcLoader, probe_gl_objects, rss_bytes
from app.viewer.hot_reload import FileWatcher, shader_files
from app.viewer.hud import FrameTimer, Hud
from app.viewer.options import ViewerOptions
from app.viewer.overlays import (
    NORMAL_LENGTH,
    NORMALS_MODES,
    ColorTarget,
    DifferenceView,
    MeshOverlays,
    OverlayPrograms,
    Rect,
    ScreenQuad,
    split_rects,
)
from app.viewer.status import hud_layout

SEPARATOR_COLOR = (0.0, 0.0, 0.0)


def _stdout(line: str) -> None:
    print(line, flush=True)  # tests and scripts read these lines as they come


@dataclass
class WindowHooks:
    """What the controller asks of its window; the defaults do nothing (headless tests)."""

    set_vsync: Callable[[bool], None] = lambda on: None
    close: Callable[[], None] = lambda: None
    set_title: Callable[[str], None] = lambda title: None
    announce: Callable[[str], None] = _stdout
    gl_loader: ProcLoader | None = None  # for the GL object probe in debug stats


@dataclass
class ViewState:
    mode: str = "phong"
    view: str = "single"          # single | split | difference
    normals: str = "off"          # one of NORMALS_MODES
    wireframe: bool = False
    help: bool = False
    hud: bool = True
    crease: bool | None = None    # None: the scene's own normal options
    crease_angle: float = edits.DEFAULT_CREASE
    light: int = 0                # selected light
    vsync: bool = True
    message: str = ""             # last screenshot path or error
    shader_error: str = ""
    scene_error: str = ""
    frames: int = 0
    panels: list[DrawStats] = field(default_factory=list)  # the last frame's draws


class SceneSource:
    """Where the scene comes from: a TOML scene, or a mesh file shown on its own."""

    def __init__(self, path: Path | None) -> None:
        self.path = Path(path) if path is not None else default_scene_path()
        self.kind = "scene" if self.path.suffix.lower() == ".toml" else "mesh"

    def load(self) -> Scene:
        return load_scene_or_mesh(self.path)  # a mesh gets its default scene (scene/from_mesh.py)

    def files(self, scene: Scene | None) -> list[Path]:
        """The files whose change means a reload: the source and the meshes it loads."""
        meshes = [o.mesh_path() for o in scene.objects] if scene else []
        return [self.path, *[p.resolve() for p in meshes if p is not None and p != self.path]]


def _same_camera(a: Camera | None, b: Camera | None) -> bool:
    if a is None or b is None:
        return a is b
    return all(np.allclose(getattr(a, f), getattr(b, f))
               for f in ("eye", "target", "up", "fov_y", "near", "far"))


class ViewerController:
    """Everything the viewer does between input and pixels."""

    def __init__(self, ctx: moderngl.Context, source: SceneSource,
                 options: ViewerOptions | None = None, hooks: WindowHooks | None = None) -> None:
        self.ctx, self.source = ctx, source
        self.options = options or ViewerOptions()
        self.hooks = hooks or WindowHooks()
        self.shader_dir = Path(self.options.shader_dir or default_shader_dir())
        self.state = ViewState(hud=self.options.hud, vsync=self.options.vsync)
        self.size = (0, 0)
        self.timer = FrameTimer()
        self.registry = GLRegistry()
        self.renderer = Renderer(ctx, self.shader_dir)
        self._pending_shot: str | None = None
        self._title = ""
        try:
            self._build_gl()
            self._load_initial()
        except BaseException:
            self.release()
            raise

    # ------------------------------------------------------------ setup

    def _build_gl(self) -> None:
        self.overlay_programs = OverlayPrograms(self.renderer.programs)  # one cache for all
        self.quad = ScreenQuad(self.ctx, self.overlay_programs, self.registry)
        self.mesh_overlays = MeshOverlays(self.ctx, self.overlay_programs, self.registry)
        self.difference = DifferenceView(self.ctx, self.quad, self.registry)
        self.hud = Hud(self.ctx, self.quad, self.registry)

    def _load_initial(self) -> None:
        scene = self.source.load()
        self.state.mode = self.options.mode or scene.render.mode
        self.state.crease_angle = edits.initial_crease_angle(scene)
        self._install(scene, keep_camera=False)
        interval = self.options.poll_interval
        self.shader_watcher = FileWatcher(lambda: shader_files(self.shader_dir), interval)
        self.scene_watcher = FileWatcher(lambda: self.source.files(self.renderer.scene), interval)

    def _install(self, scene: Scene, keep_camera: bool) -> None:
        """Make `scene` the one drawn; on error (bad mesh) nothing changes."""
        own = edits.scene_normals(scene)
        edits.apply_crease(scene, own, self.state.crease, self.state.crease_angle)
        camera = self.orbit.camera if keep_camera else None
        self.renderer.load(scene)
        self.own_normals = own
        self._file_camera = copy.deepcopy(scene.camera)
        self.orbit = OrbitCamera(copy.deepcopy(self.renderer.camera))
        if camera is not None:
            self.orbit.camera = camera
        self.renderer.camera = self.orbit.camera
        lo, hi = self.renderer.world_bounds()
        self.normal_length = NORMAL_LENGTH * float(np.linalg.norm(hi - lo))
        self.state.light = min(self.state.light, max(len(scene.lights) - 1, 0))
        self._warm_up()

    def _warm_up(self) -> None:
        """Draw each mode once offscreen, so whatever programs the renderer picks for this
        scene are compiled now and switching modes later compiles nothing."""
        target = ColorTarget(self.ctx, (2, 2), self.registry)
        try:
            target.fbo.use()
            for mode in MODES:
                self.renderer.draw(mode, 2, 2)
        finally:
            target.release()

    # ------------------------------------------------------------ input callbacks

    def on_key(self, key: str, shift: bool = False, repeat: bool = False) -> None:
        """A key (GLFW token name, e.g. "M", "LEFT_BRACKET") was pressed or auto-repeated."""
        binding = keymap.lookup(key, shift)
        if binding is not None and (binding.repeat or not repeat):
            self.perform(binding.action)

    def on_drag(self, button: str, dx: float, dy: float, window_height: float) -> None:
        """Mouse moved (window units) with `button` ("left", "right", "middle") held."""
        if button == "left":
            self.orbit.orbit(dx, dy)
        else:
            self.orbit.pan(dx, dy, window_height)

    def on_scroll(self, dy: float) -> None:
        self.orbit.zoom(dy)

    def on_resize(self, width: int, height: int) -> None:
        """The framebuffer's new size in pixels; 0 x 0 (minimised) is allowed."""
        self.size = (max(int(width), 0), max(int(height), 0))
        if not self.has_area:
            self.timer.pause()

    def on_drop(self, paths: list[str]) -> None:
        """Files dropped on the window: load the first as a mesh (or .toml scene)."""
        if not paths:
            return
        source = SceneSource(Path(paths[0]))
        try:
            self._install(source.load(), keep_camera=False)
        except ShadelabError as exc:
            self._error(f"cannot load {source.path.name}: {exc}")
            return
        self.source = source
        self.scene_watcher.rescan()
        self.state.scene_error = ""
        self._say(f"loaded: {source.path}")

    @property
    def has_area(self) -> bool:
        return self.size[0] > 0 and self.size[1] > 0

    # ------------------------------------------------------------ actions

    def perform(self, action: str) -> None:
        """Run a key map action, e.g. "mode flat", "shininess -1", "split"."""
        name, *args = action.split()
        handler = getattr(self, f"_do_{name}", None)
        if handler is None:
            raise ValueError(f"unknown viewer action {action!r}")
        handler(*args)

    def _do_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown shading mode {mode!r}")
        self.state.mode = mode

    def _do_cycle_mode(self) -> None:
        self.state.mode = MODES[(MODES.index(self.state.mode) + 1) % len(MODES)]

    def _do_split(self) -> None:
        self.state.view = "single" if self.state.view == "split" else "split"

    def _do_difference(self) -> None:
        self.state.view = "single" if self.state.view == "difference" else "difference"

    def _do_normals(self) -> None:
        i = NORMALS_MODES.index(self.state.normals)
        self.state.normals = NORMALS_MODES[(i + 1) % len(NORMALS_MODES)]

    def _do_wireframe(self) -> None:
        self.state.wireframe = not self.state.wireframe

    def _do_crease(self) -> None:
        self.state.crease = not self.state.crease  # None (scene's own) counts as off
        self._rebuild_meshes()

    def _do_crease_angle(self, delta: str) -> None:
        self.state.crease_angle = min(max(self.state.crease_angle + float(delta), 0.0), 180.0)
        self.state.crease = True
        self._rebuild_meshes()

    def _rebuild_meshes(self) -> None:
        """Recompute normals with the crease options; the camera and edits stay."""
        scene, camera = self.renderer.scene, self.orbit.camera
        edits.apply_crease(scene, self.own_normals, self.state.crease, self.state.crease_angle)
        try:
            self.renderer.load(scene)
        except ShadelabError as exc:
            self._error(f"normals: {exc}")
        self.renderer.camera = camera

    def _do_shininess(self, steps: str) -> None:
        edits.change_shininess(self.renderer.scene, int(steps))

    def _selected_light(self) -> Light | None:
        lights = self.renderer.scene.lights
        if not lights:
            self.state.message = "this scene has no lights: the headlight follows the camera"
            return None
        return lights[self.state.light % len(lights)]

    def _do_next_light(self) -> None:
        if self._selected_light() is not None:
            self.state.light = (self.state.light + 1) % len(self.renderer.scene.lights)

    def _do_toggle_light(self) -> None:
        light = self._selected_light()
        if light is not None:
            light.enabled = not light.enabled

    def _do_move_light(self, axis: str, steps: str) -> None:
        light = self._selected_light()
        if light is None:
            return
        lo, hi = self.renderer.world_bounds()
        pivot = (lo + hi) / 2
        if light.space == "camera":  # its position is in eye space: pivot there too
            pivot = (self.renderer.frame(1.0).view @ np.append(pivot, 1.0))[:3]
        edits.move_light(light, pivot, axis, int(steps))

    def _do_screenshot(self, what: str = "view") -> None:
        if not self.has_area:
            self._error("screenshot: the window is minimised (nothing is drawn)")
            return
        self._pending_shot = what  # taken by the next on_render, at the right point

    def _do_reset_camera(self) -> None:
        self.renderer.camera = self.orbit.reset()

    def _do_vsync(self) -> None:
        self.state.vsync = not self.state.vsync
        self.hooks.set_vsync(self.state.vsync)

    def _do_help(self) -> None:
        self.state.help = not self.state.help

    def _do_hud(self) -> None:
        self.state.hud = not self.state.hud

    def _do_debug_stats(self) -> None:
        self.hooks.announce("stats " + json.dumps(self.debug_stats(), sort_keys=True))

    def _do_quit(self) -> None:
        self.hooks.close()

    # ------------------------------------------------------------ messages

    def _say(self, text: str) -> None:
        self.state.message = text
        self.hooks.announce(text)

    def _error(self, text: str) -> None:
        self.state.message = "error: " + text
        print(f"shadelab view: {text}", file=sys.stderr, flush=True)

    # ------------------------------------------------------------ hot reload

    def tick(self, now: float) -> None:
        """Poll the shader folder and the scene's files; reload what changed."""
        if self.shader_watcher.poll(now):
            self.reload_shaders()
        if self.scene_watcher.poll(now):
            self.reload_scene()

    def reload_shaders(self) -> None:
        """Recompile every program; on an error keep drawing with the last good ones."""
        renderer, errors = self.renderer, []
        for gpu in renderer.gpu_meshes:  # GpuMesh keys vertex arrays by GL program name:
            for program in renderer.programs.programs.values():  # drop them before it is reused
                gpu.forget(program)
        try:
            renderer.programs.reload()  # the shading and the overlay programs, all or none
        except ShaderCompileError as exc:
            errors.append(str(exc))
        self.state.shader_error = "; ".join(errors)
        if errors:
            self.hooks.announce(f"shader error: {self.state.shader_error}")
        else:
            self.hooks.announce(f"shaders reloaded (compile count {renderer.programs.compile_count})")

    def reload_scene(self) -> None:
        """Load the scene file again; on an error keep drawing the last good scene."""
        try:
            scene = self.source.load()
            self._install(scene, keep_camera=_same_camera(scene.camera, self._file_camera))
        except ShadelabError as exc:
            self.state.scene_error = str(exc)
            self.hooks.announce(f"scene error: {exc}")
        else:
            self.state.scene_error = ""
            self.hooks.announce(f"scene reloaded: {self.source.path}")
        self.scene_watcher.rescan()  # the set of mesh files may have changed

    # ------------------------------------------------------------ drawing

    def on_render(self, screen: moderngl.Framebuffer, now: float) -> bool:
        """Draw one frame into `screen` at the last on_resize size; False if there is no area."""
        if not self.has_area:
            return False
        self.timer.tick(now)
        w, h = self.size
        screen.viewport = (0, 0, w, h)
        screen.use()
        background = self.renderer.scene.render.background
        screen.clear(*[float(c) for c in background], 1.0, depth=1.0)
        self.state.panels = self._draw_view(screen, w, h)
        self._maybe_screenshot(screen, "view")
        if self.state.hud:
            self.hud.draw(hud_layout(self, now), self.size, self.difference.draw_legend)
        self._maybe_screenshot(screen, "hud")
        self.state.frames += 1
        self._update_title()
        return True

    def _draw_view(self, screen: moderngl.Framebuffer, w: int, h: int) -> list[DrawStats]:
        count = self.state.hud  # fragment counts need an occlusion query: only when shown
        if self.state.view == "split":
            return self._draw_split(screen, w, h, count)
        if self.state.view == "difference":
            background = self.renderer.scene.render.background
            return [self.difference.draw(self.renderer, self.state.mode, screen, (0, 0, w, h),
                                         background, count)]
        return [self._draw_panel(self.state.mode, (0, 0, w, h), count)]

    def _draw_split(self, screen: moderngl.Framebuffer, w: int, h: int,
                    count: bool) -> list[DrawStats]:
        background = [float(c) for c in self.renderer.scene.render.background]
        screen.clear(*SEPARATOR_COLOR, 1.0, depth=1.0)
        stats = []
        for mode, rect in zip(MODES, split_rects(w, h), strict=True):
            if rect[2] < 1:
                continue  # a window narrower than three pixels
            screen.clear(*background, 1.0, depth=1.0, viewport=rect)
            stats.append(self._draw_panel(mode, rect, count))
        return stats

    def _draw_panel(self, mode: str, rect: Rect, count: bool) -> DrawStats:
        x, y, w, h = rect
        stats = self.renderer.draw(mode, w, h, count_fragments=count, origin=(x, y))
        if self.state.wireframe or self.state.normals != "off":
            self.mesh_overlays.draw(self.renderer, self.renderer.frame(w / h),
                                    self.state.wireframe, self.state.normals, self.normal_length)
        return stats

    # ------------------------------------------------------------ screenshots

    def screenshot_name(self, what: str) -> str:
        view = {"split": "split", "difference": f"diff-{self.state.mode}"}.get(
            self.state.view, self.state.mode)
        suffix = "-hud" if what == "hud" else ""
        return f"shadelab-{self.source.path.stem}-{view}{suffix}.png"

    def _maybe_screenshot(self, screen: moderngl.Framebuffer, stage: str) -> None:
        if self._pending_shot != stage:
            return
        self._pending_shot = None
        w, h = self.size
        data = screen.read(viewport=(0, 0, w, h), components=3, alignment=1)
        image = np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]  # GL's row 0 is the bottom
        try:
            path = write_png(image, unique_path(self.options.screenshots() /
                                                self.screenshot_name(stage)))
        except ShadelabError as exc:
            self._error(f"screenshot: {exc}")
            return
        self.state.message = f"saved {path}"
        self.hooks.announce(f"screenshot: {path}")

    # ------------------------------------------------------------ misc

    def title(self) -> str:
        view = {"split": " (split)", "difference": " (difference)"}.get(self.state.view, "")
        return f"shadelab - {self.source.path.name} - {self.state.mode}{view}"

    def _update_title(self) -> None:
        title = self.title()
        if title != self._title:
            self._title = title
            self.hooks.set_title(title)

    def debug_stats(self) -> dict:
        """Counters for soak tests: GL objects (driver and own), programs, memory."""
        gl = probe_gl_objects(self.hooks.gl_loader)
        return {
            "frames": self.state.frames, "mode": self.state.mode, "view": self.state.view,
            "size": list(self.size), "compile_count": self.renderer.programs.compile_count,
            "programs": len(self.renderer.programs.programs),
            "registry": len(self.registry), "registry_kinds": self.registry.counts(),
            "gl": gl, "gl_total": sum(gl.values()), "rss_bytes": rss_bytes(),
        }

    def release(self) -> None:
        """Release every GL object the controller and its renderer allocated."""
        for part in ("hud", "difference", "mesh_overlays", "quad", "overlay_programs"):
            if hasattr(self, part):
                getattr(self, part).release()
        self.registry.release_all()
        self.renderer.release()
