"""The GLFW window and its moderngl context: the interactive viewer's platform.

It knows only the `WindowCallbacks` protocol (app/platforms/base.py): GLFW's
key codes become key names here, mouse motion becomes drags. The render loop,
sizes and the idle rule (a minimised or 0 x 0 window is never drawn into: the
loop waits for events instead of spinning) are `WindowBase`'s, shared with the
headless window.
"""

from __future__ import annotations

import glfw
import moderngl

from app.errors import BackendError
from app.platforms.base import WindowBase, WindowCallbacks
from app.platforms.info import GL_REQUIRE, ProcLoader, version_text

_BUTTONS = {glfw.MOUSE_BUTTON_LEFT: "left", glfw.MOUSE_BUTTON_RIGHT: "right",
            glfw.MOUSE_BUTTON_MIDDLE: "middle"}
# GLFW key code -> its token name without KEY_ ("M", "LEFT_BRACKET"); KEY_LAST is an alias.
KEY_NAMES: dict[int, str] = {getattr(glfw, n): n.removeprefix("KEY_") for n in dir(glfw)
                             if n.startswith("KEY_") and n not in ("KEY_LAST", "KEY_UNKNOWN")}
KEY_CODES: dict[str, int] = {name: code for code, name in KEY_NAMES.items()}


class Window(WindowBase):
    """A resizable core-profile GL 3.3+ window; `ctx` draws into it."""

    name = "glfw"

    def __init__(self, title: str, size: tuple[int, int], vsync: bool = True,
                 visible: bool = True, fit_screen: bool = False) -> None:
        """With `fit_screen`, a size larger than the screen opens a window of the screen's
        size (`notes` says so): a larger one cannot be seen, and drawing it costs seconds a
        frame. The driver's largest framebuffer bounds the window either way (where a
        window manager honours the limit)."""
        super().__init__()
        self._errors: list[str] = []
        self.notes: list[str] = []
        glfw.set_error_callback(lambda code, text: self._errors.append(_text(text)))
        if not glfw.init():
            raise BackendError(f"cannot open a window: {self._last_error()} (is DISPLAY set to "
                               "a running X server? use `shadelab render` without one)")
        try:
            self.handle = self._create(title, self._fit(size) if fit_screen else size, visible)
        except BaseException:
            glfw.terminate()
            raise
        self.make_current()
        self.ctx = moderngl.create_context(require=GL_REQUIRE)
        self.side = min(int(self.ctx.info["GL_MAX_RENDERBUFFER_SIZE"]),
                        *(int(v) for v in self.ctx.info["GL_MAX_VIEWPORT_DIMS"]))
        glfw.set_window_size_limits(self.handle, 1, 1, self.side, self.side)
        self.set_vsync(vsync)
        self._buttons: set[str] = set()
        self._cursor: tuple[float, float] | None = None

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

    def _fit(self, size: tuple[int, int]) -> tuple[int, int]:
        screen = self._screen_units()
        if screen is None or (size[0] <= screen[0] and size[1] <= screen[1]):
            return size
        fitted = min(size[0], screen[0]), min(size[1], screen[1])
        self.notes.append(f"note: {size[0]}x{size[1]} is larger than the screen "
                          f"({screen[0]}x{screen[1]}): the window is {fitted[0]}x{fitted[1]}")
        return fitted

    def _scale(self) -> float:
        """Framebuffer pixels per window unit (2 on a Retina screen, 1 on X)."""
        (fw, fh), (w, h) = self.framebuffer_size(), self.window_size()
        return max(fw / max(w, 1), fh / max(h, 1), 1e-3) if fw and w else 1.0

    def largest(self) -> tuple[int, int]:
        """The largest window worth having, in window units: the driver's framebuffer,
        within the screen."""
        scale = self._scale()
        screen = self._screen_units() or (self.side, self.side)
        return min(int(self.side / scale), screen[0]), min(int(self.side / scale), screen[1])

    def _on_framebuffer_size(self, width: int, height: int) -> None:
        """Report the size; a window grown past `largest` (no window manager enforces the
        limits: `xdotool windowsize`) is sized back, as every frame of it would cost seconds."""
        self.report_size(width, height)
        (w, h), (lw, lh) = self.window_size(), self.largest()
        if width and (w > lw or h > lh):
            glfw.set_window_size(self.handle, max(1, min(w, lw)), max(1, min(h, lh)))

    def screen_size(self) -> tuple[int, int] | None:
        """The screen in framebuffer pixels (what the viewer's view is fitted to)."""
        screen, scale = self._screen_units(), self._scale()
        return None if screen is None else (int(screen[0] * scale), int(screen[1] * scale))

    def _screen_units(self) -> tuple[int, int] | None:
        """Every monitor together (their bounding box), in window units; None if unknown."""
        boxes = []
        for monitor in glfw.get_monitors() or ():
            mode, (x, y) = glfw.get_video_mode(monitor), glfw.get_monitor_pos(monitor)
            if mode is not None:
                boxes.append((x, y, x + mode.size.width, y + mode.size.height))
        if not boxes:
            return None
        return (max(b[2] for b in boxes) - min(b[0] for b in boxes),
                max(b[3] for b in boxes) - min(b[1] for b in boxes))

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

    # ------------------------------------------------------------ the loop's platform side

    def framebuffer(self) -> moderngl.Framebuffer:
        return self.ctx.screen

    def content_scale(self) -> float:
        return glfw.get_window_content_scale(self.handle)[0]

    def present(self) -> None:
        glfw.swap_buffers(self.handle)

    def should_close(self) -> bool:
        return bool(glfw.window_should_close(self.handle))

    def wait_events(self, timeout: float) -> None:
        if timeout > 0:
            glfw.wait_events_timeout(timeout)
        else:
            glfw.poll_events()

    def clock(self) -> float:
        return glfw.get_time()

    # ------------------------------------------------------------ callbacks

    def _listen(self, callbacks: WindowCallbacks) -> None:
        """Route GLFW's callbacks to `callbacks`."""
        h = self.handle
        glfw.set_key_callback(h, self._on_key)
        glfw.set_mouse_button_callback(h, self._on_button)
        glfw.set_cursor_pos_callback(h, self._on_cursor)
        glfw.set_scroll_callback(h, lambda _w, _dx, dy: callbacks.on_scroll(dy))
        glfw.set_framebuffer_size_callback(h, lambda _w, w, fh: self._on_framebuffer_size(w, fh))
        glfw.set_window_iconify_callback(h, lambda _w, iconified: self.set_iconified(iconified))
        glfw.set_window_content_scale_callback(h, lambda _w, sx, _sy: callbacks.on_scale(sx))
        glfw.set_drop_callback(h, lambda _w, paths: callbacks.on_drop(list(paths)))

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


def _text(value: object) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)
