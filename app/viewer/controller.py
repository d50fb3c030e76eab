"""The viewer: the window's callbacks, wired to the state, the actions and the frame.

A window (app/platforms/glfw_window.py, or headless_window.py in tests)
calls the `WindowCallbacks` — on_key, on_drag, on_scroll, on_resize,
on_scale, on_drop, tick, on_render. What each key does is app/viewer/actions.py;
what a frame is, app/viewer/compose.py; this module owns the scene's life
(load, reload, drop) and does what the actions ask of it (`Effects`).
"""

import copy
import json
import sys
from dataclasses import astuple, replace
from pathlib import Path

import moderngl
import numpy as np

from app.errors import ShadelabError, print_notes
from app.render.renderer import Renderer
from app.render.variants import scene_keys
from app.resources import shader_dir as default_shader_dir
from app.scene.contract import Light, Scene
from app.viewer import edits, keymap
from app.viewer.actions import Actions
from app.viewer.auto import STILL_AFTER, AutoQuality, view_key
from app.viewer.auto_text import auto_text
from app.viewer.camera import OrbitCamera
from app.viewer.commands import Command
from app.viewer.compose import FrameComposer
from app.viewer.glstate import GLRegistry
from app.viewer.held_view import HeldView, auto_view
from app.viewer.hooks import WindowHooks
from app.viewer.hot_reload import FileWatcher, recompile_shaders, shader_files
from app.viewer.hud import FrameTimer, Hud
from app.viewer.loading import PendingLoad, SceneLoads
from app.viewer.options import ViewerOptions
from app.viewer.overlays import OverlayPrograms
from app.viewer.scene_file import save_scene
from app.viewer.scene_source import SceneSource
from app.viewer.screenshots import PendingShot, screenshot_name
from app.viewer.state import ViewState, ViewStatus
from app.viewer.stats import debug_stats, window_title
from app.viewer.status import HudInput, help_rows, hud_layout, per_pixel, screen_modes, short_paths
from app.viewer.view_size import ViewFit, driver_max


class ViewerController(SceneLoads):
    """Everything the viewer does between input and pixels; never creates a context."""

    def __init__(self, ctx: moderngl.Context, source: SceneSource,
                 options: ViewerOptions | None = None, hooks: WindowHooks | None = None) -> None:
        self.ctx, self.source = ctx, source
        self.options = options or ViewerOptions()
        self.hooks = hooks or WindowHooks()
        self.shader_dir = Path(self.options.shader_dir or default_shader_dir())
        self.state = ViewState(hud=self.options.hud, vsync=self.options.vsync)
        self.drawn_samples = 0  # the multisampling the last frame's view was drawn with
        self._view_key: tuple | None = None  # the camera and size last drawn ...
        self._moved_at = float("-inf")        # ... and when they last changed
        self._message: tuple[str, float] = ("", 0.0)  # the HUD's message and since when
        self.status = ViewStatus()
        self.actions = Actions(self.state, self.status, self)
        self.size = (0, 0)         # what the view is drawn at: the window's, clamped (view_size)
        self.window_size = (0, 0)  # the window's framebuffer as last reported
        self.screen: tuple[int, int] | None = None  # every monitor's pixels (None: unknown)
        self.timer = FrameTimer()
        self.registry = GLRegistry()
        self.renderer = Renderer(ctx, self.shader_dir)
        self.fit = ViewFit(driver_max(ctx.info), self.options.memory_limit())
        self.loading: PendingLoad | None = None  # a dropped or changed file being parsed
        self.shot = PendingShot()
        self.auto = AutoQuality(ctx, self.shader_dir, self.options.budget, self.options.frame_budget)
        self.held, self.wait_s = HeldView(ctx, self.registry), 0.0  # a still view while auto decides
        self._title = ""
        try:
            self.composer = FrameComposer(ctx, self.renderer.programs, self.registry)
            self._load_initial()
        except BaseException:
            self.release()
            raise

    @property
    def hud(self) -> Hud:
        return self.composer.hud

    @property
    def overlay_programs(self) -> OverlayPrograms:
        return self.composer.programs

    # ------------------------------------------------------------ the scene

    def _load_initial(self) -> None:
        scene = self.source.load()
        self.state.mode = self.options.mode or scene.render.mode
        wanted = scene.render.samples if self.options.samples is None else self.options.samples
        self.state.samples = min(wanted, self.ctx.max_samples)  # the view's, not a picture's
        if self.state.samples < wanted:
            self.status.message = (f"anti-aliasing {self.state.samples}x: the driver's most "
                                   f"(the scene asks {wanted})")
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
        self.auto.release()  # the old scene's levels
        self.own_normals = own
        self._file_camera = copy.deepcopy(scene.camera)
        self.composer.outline(self.renderer)
        self.orbit = OrbitCamera(copy.deepcopy(self.renderer.scene_camera),
                                 self.composer.scene_points)
        if camera is not None:
            self.orbit.camera = camera
        self.state.light = min(self.state.light, max(len(scene.lights) - 1, 0))
        self.composer.warm_up(self.renderer)
        notes = self.renderer.notes  # what the load dropped or the picture will not show
        if notes:  # the first on the HUD (an STL's up axis comes first), all on stderr
            self.status.message = f"note: {short_paths(notes[0], scene)}"
        print_notes(self.renderer.notes, "shadelab view")

    # ------------------------------------------------------------ window callbacks

    def on_key(self, key: str, shift: bool = False, repeat: bool = False) -> None:
        """A key (GLFW token name, e.g. "M", "LEFT_BRACKET") was pressed or auto-repeated."""
        binding = keymap.lookup(key, shift)
        if binding is not None and (binding.repeat or not repeat):
            self.perform(binding.command)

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
        self.window_size = (max(int(width), 0), max(int(height), 0))
        self.screen = self.hooks.screen_size()  # asked here, not each frame
        self._fit()
        if not self.has_area:
            self.timer.pause()

    def _fit(self) -> None:
        """The drawn size: the window's within the driver, the screen and the memory limit at
        the chosen anti-aliasing (app/viewer/view_size.py), with a HUD note when smaller."""
        note = self.fit.update(self.window_size, self.screen, self.state.samples)
        self.size = self.fit.size
        if note:
            self.say(note)

    def on_scale(self, scale: float) -> None:
        """The window's content scale (HiDPI): the HUD's text follows it."""
        self.composer.hud.scale = max(float(scale), 0.5)

    def on_drop(self, paths: list[str]) -> None:
        """Files dropped on the window: the first, a mesh (or .toml scene), is loaded on a
        worker (app/viewer/loading.py) and drawn once `tick` finds it done."""
        if paths:
            self._start_load(SceneSource(Path(paths[0])), "drop")

    @property
    def has_area(self) -> bool:
        return self.size[0] > 0 and self.size[1] > 0

    def perform(self, command: Command) -> None:
        """Run a key map command (app/viewer/commands.py), e.g. SetMode("flat")."""
        self.actions.perform(command)

    # ------------------------------------------------------------ what the actions ask (Effects)

    @property
    def scene(self) -> Scene:
        return self.renderer.scene

    def light_pivot(self, light: Light) -> np.ndarray:
        """The centre of the scene's bounds, in the light's space (eye space for camera lights)."""
        lo, hi = self.renderer.world_bounds()
        pivot = (lo + hi) / 2
        if light.space == "camera":
            pivot = (self.renderer.frame(self.orbit.camera, 1.0).view @ np.append(pivot, 1.0))[:3]
        return pivot

    def rebuild_meshes(self) -> None:
        """Recompute normals with the crease options; the camera and edits stay."""
        scene = self.renderer.scene
        edits.apply_crease(scene, self.own_normals, self.state.crease, self.state.crease_angle)
        try:
            self.renderer.load(scene)
        except ShadelabError as exc:
            self._error(f"normals: {exc}")
        self.auto.release()  # levels carry the old normals

    def request_screenshot(self, what: str) -> None:
        if not self.has_area:
            self._error("screenshot: the window is minimised (nothing is drawn)")
            return
        self.shot.request(what)  # taken by the next on_render, at the right point

    def save_scene(self) -> None:
        """E: the scene as drawn now (with auto on, each object's choice), to a new TOML file
        next to the screenshots."""
        size = self.size if self.has_area else tuple(self.scene.render.size)
        scene, mode, notes = self.scene, self.state.mode, None
        if self.state.auto and self.state.view == "single":
            scene, mode, notes = self.auto.drawn_scene(scene) or (scene, mode, None)
        try:
            path = save_scene(self.options.screenshots(), self.source.path.stem, scene,
                              self.orbit.camera, mode, size, notes)
        except ShadelabError as exc:
            self._error(f"save scene: {exc}")
            return
        self.status.message = f"saved {path} (shadelab render {path.name})"
        self.hooks.announce(f"saved scene: {path}")

    def reset_camera(self) -> None:
        self.orbit.reset()

    def set_vsync(self, on: bool) -> None:
        self.hooks.set_vsync(on)

    def print_stats(self) -> None:
        """F12: one line of JSON on stdout, nothing else (scripts pipe it to a JSON reader)."""
        self.hooks.announce(json.dumps(self.debug_stats(), sort_keys=True))

    def quit(self) -> None:
        self.hooks.close()

    def help_pages(self) -> int:
        """Pages the key list takes at the window's size (as last placed; 1 before that)."""
        return max(self.hud.placement.help_pages, 1)

    def scene_samples(self) -> int:
        return int(self.scene.render.samples)

    # ------------------------------------------------------------ messages

    def say(self, text: str) -> None:
        """A message on the HUD and on stdout."""
        self.status.message = text
        self.hooks.announce(text)

    def _error(self, text: str) -> None:
        self.status.message = "error: " + text
        print(f"shadelab view: {text}", file=sys.stderr, flush=True)

    # ------------------------------------------------------------ hot reload

    def tick(self, now: float) -> None:
        """Poll the shader folder and the scene's files; reload what changed."""
        if self.shader_watcher.poll(now):
            self.reload_shaders()
        if self.scene_watcher.poll(now):
            self.reload_scene()
        if self.loading is not None:
            self.finish_load(now)

    def reload_shaders(self) -> None:
        """Recompile every program; on an error keep drawing with the last good ones."""
        errors = recompile_shaders(self.renderer)
        self.auto.release()  # auto's renderers and timings belong to the old programs
        self.status.shader_error = "; ".join(errors)
        if errors:
            self.hooks.announce(f"shader error: {self.status.shader_error}")
        else:
            count = self.renderer.programs.compile_count
            self.hooks.announce(f"shaders reloaded (compile count {count})")

    # ------------------------------------------------------------ drawing

    def on_render(self, screen: moderngl.Framebuffer, now: float) -> bool:
        """Draw one frame into `screen` at the last on_resize size; False if there is no area."""
        self._fit()
        if not self.has_area:
            return False
        self.timer.tick(now)
        self.status.panels = self._draw_view(screen, now)
        self._maybe_screenshot(screen, "view")
        if self.state.hud != "off":
            self.composer.draw_hud(self.renderer, self.state,
                                   hud_layout(self.hud_input(now), help_rows()), self.size,
                                   self.orbit.camera)
        self._maybe_screenshot(screen, "hud")
        self.status.frames += 1
        self._update_title()
        return True

    def _camera_moving(self, now: float) -> bool:
        """Whether the view (camera or size) changed within the last STILL_AFTER seconds."""
        key = view_key(self.orbit.camera, self.size)
        if self._view_key is not None and key != self._view_key:
            self._moved_at = now
        self._view_key = key
        return now - self._moved_at < STILL_AFTER

    def _draw_view(self, screen: moderngl.Framebuffer, now: float) -> list:
        """The 3D view; with auto on (single view), one unit of deciding work first, and the
        last complete choice drawn (the scene's own mode until there is one), single-sampled
        as auto measures it; otherwise with the state's multisampling once the camera is
        still (while it moves, single-sampled: on llvmpipe that halves the frame)."""
        auto = self.state.auto and self.state.view == "single"
        moving = self._camera_moving(now)
        self.drawn_samples = 0 if auto or moving or self.state.view == "difference" \
            else self.state.samples
        if not auto:
            self.wait_s = self.held.forget()
            if not self.state.auto:
                self.auto.release()
            return self.composer.draw_view(self.renderer, self.state, screen, self.size,
                                           self.orbit.camera, samples=self.drawn_samples)
        scene = self.renderer.scene  # auto's last complete choice, else the scene's own mode
        stats, self.wait_s = auto_view(
            self.auto, self.held, screen, scene, self.orbit.camera, self.size, now,
            (astuple(self.state), id(scene)), lambda r, modes: self.composer.draw_view(
                r or self.renderer, self.state, screen, self.size, self.orbit.camera, modes))
        return stats

    def hud_input(self, now: float) -> HudInput:
        """What the HUD shows this frame, frozen: copies of the state and status, and what
        the renderer, the timer and auto quality report now."""
        r, state, status = self.renderer, self.state, self.status
        ms, fps = self.timer.snapshot(now)
        panels = tuple(per_pixel(p, self.drawn_samples) for p in status.panels)
        keys = [k for m in screen_modes(state, panels)
                for k in scene_keys(r.scene, r.lights, m, r.options.shaders)]
        auto = auto_text(self.auto, state.view == "single") if state.auto else None
        if status.message != self._message[0]:
            self._message = (status.message, now)
        return HudInput(
            state=replace(state), message=status.message, shader_error=status.shader_error,
            scene_error=status.scene_error, panels=panels, scene=r.scene,
            source_name=self.source.path.name, size=self.size, frame_ms=ms, fps=fps,
            faces=sum(g.face_count for g in r.gpu_meshes),
            vertices=sum(g.vertex_count for g in r.gpu_meshes),
            own_normals=tuple(self.own_normals), program_keys=tuple(dict.fromkeys(keys)),
            shaders=r.options.shaders, programs_live=len(r.programs.programs),
            compiled=r.programs.compile_count, samples=self.drawn_samples, auto=auto,
            message_age=now - self._message[1])

    def _maybe_screenshot(self, screen: moderngl.Framebuffer, stage: str) -> None:
        if self.shot.stage != stage:
            return
        name = screenshot_name(self.source.path.stem, self.state, stage)
        try:
            path = self.shot.take(screen, self.size, stage, self.options.screenshots(), name)
        except ShadelabError as exc:
            self._error(f"screenshot: {exc}")
            return
        if path is not None:
            self.status.message = f"saved {path}"
            self.hooks.announce(f"screenshot: {path}")

    def title(self) -> str:
        return window_title(self.source.path, self.state)

    def _update_title(self) -> None:
        title = self.title()
        if title != self._title:
            self._title = title
            self.hooks.set_title(title)

    def debug_stats(self) -> dict:
        """Counters for soak tests: GL objects (driver and own), programs, memory."""
        return debug_stats(self.state, self.status, self.size, self.renderer, self.registry,
                           self.hooks.gl_loader)

    def release(self) -> None:
        """Release every GL object the controller and its renderer allocated."""
        if hasattr(self, "auto"):
            self.auto.release()
            self.held.release()
        if hasattr(self, "composer"):
            self.composer.release()
        self.registry.release_all()
        self.renderer.release()

