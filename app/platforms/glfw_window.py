"""The GLFW window and its moderngl context: the interactive viewer's platform.

It knows only the `WindowCallbacks` protocol (app/platforms/base.py): GLFW's
key codes become key names here, mouse motion becomes drags, and the render
loop calls `on_render` with the window's framebuffer. A 0 x 0 framebuffer
(minimised) is never drawn into: the loop waits for events instead of spinning.
"""

from __future__ import annotations

from collections.abc import Callable

import glfw
import moderngl

from app.errors import BackendError
from app.platforms.base import WindowCallbacks
from app.platforms.info import GL_REQUIRE, ProcLoader, version_text

IDLE_WAIT = 0.1  # seconds between event waits while there is nothing to draw

_BUTTONS = {glfw.MOUSE_BUTTON_LEFT: "left", glfw.MOUSE_BUTTON_RIGHT: "right",
            glfw.MOUSE_BUTTON_MIDDLE: "middle"}
# GLFW key code -> its token name without KEY_ ("M", "LEFT_BRACKET"); KEY_LAST is an alias.
KEY_NAMES: dict[int, str] = {getattr(glfw, n): n.removeprefix("KEY_") for n in dir(glfw)
                             if n.startswith("KEY_") and n not in ("KEY_LAST", "KEY_UNKNOWN")}
KEY_CODES: dict[str, int] = {name: code for code, name in KEY_NAMES.items()}


class Window:
    """A resizable core-profile GL 3.3+ window; `ctx` draws into it."""

    name = "glfw"

    def __init__(self, title: str, size: tuple[int, int], vsync: bool = True,
                 visible: bool = True) -> None:
        self._errors: list[str] = []
        glfw.set_error_callback(lambda code, text: self._errors.append(_text(text)))
        if not glfw.init():
            raise BackendError(f"cannot open a window: {self._last_error()} (is DISPLAY set to "
                               "a running X server? use `shadelab render` without one)")
        try:
            self.handle = self._create(title, size, visible)
        except BaseException:
            glfw.terminate()
            raise
        self.make_current()
        self.ctx = moderngl.create_context(require=GL_REQUIRE)
        self.set_vsync(vsync)
        self.callbacks: WindowCallbacks | None = None
        self.size = (0, 0)  # the framebuffer size last reported to the callbacks
        self._buttons: set[str] = set()
        self._cursor: tuple[float, float] | None = None
        self.iconified = False
        self.on_frame: Callable[[], None] | None = None  # scripts hook in here

    def _create(self, title: str, size: tuple[int, int], visible: bool):
        hints = {glfw.CONTEXT_VERSION_MAJOR: GL_REQUIRE // 100,
                 glfw.CONTEXT_VERSION_MINOR: GL_REQUIRE // 10 % 10,
                 glfw.OPENGL_PROFILE: glfw.OPENGL_CORE_PROFILE, glfw.OPENGL_FORWARD_COMPAT: True,
                 glfw.RESIZABLE: True, glfw.VISIBLE: visible, glfw.DOUBLEBUFFER: True,
                 glfw.DEPTH_BITS: 24, glfw.SCALE_TO_MONITOR: True}
        for hint, value in hints.items():
            glfw.window_hint(hint, value)
        handle = glfw.create_window(size[0], size[1], title, None, None)
        if not handle:
            raise BackendError(f"cannot create an OpenGL {version_text()} core window: "
                               f"{self._last_error()}")
        return handle

    def _last_error(self) -> str:
        return self._errors[-1] if self._errors else "GLFW failed without a message"

    # ------------------------------------------------------------ the platform protocol

    def make_current(self) -> None:
        glfw.make_context_current(self.handle)

    def unbind(self) -> None:
        glfw.make_context_current(None)

    def release(self) -> None:
        """Destroy the context's window and terminate GLFW (objects released by their owners)."""
        self.ctx.release()
        glfw.destroy_window(self.handle)
        glfw.terminate()

    # ------------------------------------------------------------ what the viewer may ask

    def set_vsync(self, on: bool) -> None:
        glfw.swap_interval(1 if on else 0)

    def close(self) -> None:
        glfw.set_window_should_close(self.handle, True)

    def set_title(self, title: str) -> None:
        glfw.set_window_title(self.handle, title)

    @property
    def gl_loader(self) -> ProcLoader:
        return glfw.get_proc_address

    def framebuffer_size(self) -> tuple[int, int]:
        return glfw.get_framebuffer_size(self.handle)

    def window_size(self) -> tuple[int, int]:
        return glfw.get_window_size(self.handle)

    # ------------------------------------------------------------ callbacks

    def attach(self, callbacks: WindowCallbacks) -> None:
        """Route GLFW's callbacks to `callbacks` and give them the current scale and size."""
        self.callbacks = callbacks
        h = self.handle
        glfw.set_key_callback(h, self._on_key)
        glfw.set_mouse_button_callback(h, self._on_button)
        glfw.set_cursor_pos_callback(h, self._on_cursor)
        glfw.set_scroll_callback(h, lambda _w, _dx, dy: callbacks.on_scroll(dy))
        glfw.set_framebuffer_size_callback(h, self.on_framebuffer_size)
        glfw.set_window_iconify_callback(h, self._on_iconify)
        glfw.set_window_content_scale_callback(h, lambda _w, sx, _sy: callbacks.on_scale(sx))
        glfw.set_drop_callback(h, lambda _w, paths: callbacks.on_drop(list(paths)))
        callbacks.on_scale(glfw.get_window_content_scale(h)[0])
        self.on_framebuffer_size(h, *self.framebuffer_size())

    def on_key_code(self, key: int, action: int, mods: int) -> None:
        """A GLFW key event (also used by scripts, which play keys through this path)."""
        name = KEY_NAMES.get(key)
        if name is None or action == glfw.RELEASE:
            return
        self.callbacks.on_key(name, shift=bool(mods & glfw.MOD_SHIFT),
                              repeat=action == glfw.REPEAT)

    def _on_key(self, _window, key: int, _scancode: int, action: int, mods: int) -> None:
        self.on_key_code(key, action, mods)

    def _on_button(self, _window, button: int, action: int, _mods: int) -> None:
        name = _BUTTONS.get(button)
        if name is None:
            return
        if action == glfw.PRESS:
            # where the last motion event left the cursor, not where it is now: a busy
            # viewer handles a queued press after the moves that followed it, and polling
            # the cursor then made the drag's deltas sum to nothing
            self._buttons.add(name)
            if self._cursor is None:
                self._cursor = glfw.get_cursor_pos(self.handle)
        else:
            self._buttons.discard(name)

    def _on_cursor(self, _window, x: float, y: float) -> None:
        last, self._cursor = self._cursor, (x, y)
        if last is None or not self._buttons:
            return
        button = "left" if "left" in self._buttons else next(iter(self._buttons))
        self.callbacks.on_drag(button, x - last[0], y - last[1], self.window_size()[1])

    def on_framebuffer_size(self, _window, width: int, height: int) -> None:
        """GLFW's framebuffer-size callback (HiDPI pixels; 0 x 0 when minimised)."""
        self.size = (max(int(width), 0), max(int(height), 0))
        self.callbacks.on_resize(width, height)

    @property
    def has_area(self) -> bool:
        return self.size[0] > 0 and self.size[1] > 0

    def _on_iconify(self, _window, iconified: int) -> None:
        self.iconified = bool(iconified)
        if not self.iconified:  # some platforms report no size change on restore
            self.on_framebuffer_size(self.handle, *self.framebuffer_size())

    # ------------------------------------------------------------ loop

    def run(self, announce: Callable[[str], None]) -> int:
        """Render until closed (Esc / Q or the window's close button); returns 0."""
        ready = False
        while not glfw.window_should_close(self.handle):
            idle = self.iconified or not self.has_area
            if idle and self.on_frame is None:  # nothing to draw: sleep until an event
                glfw.wait_events_timeout(IDLE_WAIT)
            else:
                glfw.poll_events()
            if self.on_frame is not None:
                self.on_frame()
            now = glfw.get_time()
            self.callbacks.tick(now)
            if self.iconified or not self.callbacks.on_render(self.ctx.screen, now):
                continue
            glfw.swap_buffers(self.handle)
            if not ready:
                ready = True
                w, h = self.size
                announce(f"ready {w}x{h} {self.ctx.info['GL_RENDERER']}")
        return 0


def _text(value: object) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)
