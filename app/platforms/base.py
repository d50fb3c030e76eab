"""What every platform offers (after pyrender's platforms/base.py), and what a window calls.

A platform owns one GL context: the headless EGL and OSMesa backends and the
two windows (GLFW, and the headless window over EGL) are the only code that
creates one. A window knows nothing of the viewer: it translates its input
into the `WindowCallbacks` below (after moderngl-window's WindowConfig) and
draws by calling `on_render` with its framebuffer. `WindowBase` is what both
windows share: the size they last reported, the callbacks, minimised and idle
state, and `step(now)`, one pass of the render loop, so the headless window runs
the same loop logic as the GLFW one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import moderngl

IDLE_WAIT = 0.1  # seconds a loop waits for events while there is nothing to draw


class Platform(Protocol):
    """A GL context's life: created current, bound and unbound on request, released once."""

    name: str
    ctx: moderngl.Context

    def make_current(self) -> None: ...
    def unbind(self) -> None: ...
    def release(self) -> None: ...


class WindowCallbacks(Protocol):
    """What a window calls; key names are GLFW's tokens without ``KEY_`` ("M", "LEFT_BRACKET").
    `wait_s`: how long the loop may wait for input before its next pass (0: at once)."""

    wait_s: float

    def on_key(self, key: str, shift: bool = False, repeat: bool = False) -> None: ...
    def on_drag(self, button: str, dx: float, dy: float, window_height: float) -> None: ...
    def on_scroll(self, dy: float) -> None: ...
    def on_resize(self, width: int, height: int) -> None: ...
    def on_scale(self, scale: float) -> None: ...
    def on_drop(self, paths: list[str]) -> None: ...
    def tick(self, now: float) -> None: ...
    def on_render(self, screen: moderngl.Framebuffer, now: float) -> bool: ...


class WindowBase:
    """The size, callbacks and render loop both windows share; a platform supplies the rest.

    A subclass provides `ctx`, `framebuffer()`, `framebuffer_size()`, `content_scale()`,
    `present()`, `should_close()`, `wait_events(timeout)`, `clock()` and `_listen(callbacks)`
    (route its own events to the callbacks), and reports sizes with `report_size` and
    minimising with `set_iconified`.
    """

    name = "window"
    ctx: moderngl.Context

    def __init__(self) -> None:
        self.callbacks: WindowCallbacks | None = None
        self.size = (0, 0)       # the framebuffer size last reported to the callbacks
        self.iconified = False
        self.frames = 0          # frames drawn and presented
        self.on_frame: Callable[[], None] | None = None  # scripts hook in here, once a pass
        self.announce: Callable[[str], None] | None = None  # "ready WxH RENDERER", once

    # ------------------------------------------------------------ what a platform provides

    def framebuffer(self) -> moderngl.Framebuffer:
        raise NotImplementedError

    def framebuffer_size(self) -> tuple[int, int]:
        raise NotImplementedError

    def content_scale(self) -> float:
        return 1.0

    def present(self) -> None:
        """Show the frame just drawn (swap buffers); nothing by default."""

    def should_close(self) -> bool:
        raise NotImplementedError

    def wait_events(self, timeout: float) -> None:
        """Deliver pending input; with `timeout` > 0, wait up to that long for some first."""

    def clock(self) -> float:
        raise NotImplementedError

    def _listen(self, callbacks: WindowCallbacks) -> None:
        """Route the platform's own events to `callbacks`."""

    # ------------------------------------------------------------ shared

    def attach(self, callbacks: WindowCallbacks) -> None:
        """Send events to `callbacks`, starting with the content scale and the size."""
        self.callbacks = callbacks
        self._listen(callbacks)
        callbacks.on_scale(self.content_scale())
        self.report_size(*self.framebuffer_size())

    def report_size(self, width: int, height: int) -> None:
        """A framebuffer size in pixels (0 x 0 when minimised), passed on to the callbacks."""
        self.size = (max(int(width), 0), max(int(height), 0))
        self.callbacks.on_resize(*self.size)

    def set_iconified(self, iconified: bool) -> None:
        """Minimised or restored; a restore reports the size again (some platforms do not)."""
        self.iconified = bool(iconified)
        if not self.iconified:
            self.report_size(*self.framebuffer_size())

    @property
    def has_area(self) -> bool:
        return self.size[0] > 0 and self.size[1] > 0

    @property
    def idle(self) -> bool:
        """Nothing to draw: minimised, or a framebuffer without pixels."""
        return self.iconified or not self.has_area

    def wait_time(self) -> float:
        """How long the loop waits for events before its next pass: IDLE_WAIT while idle
        (sleep, do not spin), else what the callbacks allow (a held view's frame time:
        app/viewer/held_view.py; 0: poll and draw); a script never waits."""
        if self.on_frame is not None:
            return 0.0
        return IDLE_WAIT if self.idle else getattr(self.callbacks, "wait_s", 0.0)

    def step(self, now: float) -> bool:
        """One pass of the render loop after the events: the script's hook, the callbacks'
        tick (hot reload), then a frame unless idle, presented; whether one was drawn."""
        if self.on_frame is not None:
            self.on_frame()
        self.callbacks.tick(now)
        if self.idle or not self.callbacks.on_render(self.framebuffer(), now):
            return False
        self.present()
        self.frames += 1
        if self.frames == 1 and self.announce is not None:
            w, h = self.size
            self.announce(f"ready {w}x{h} {self.ctx.info['GL_RENDERER']}")
        return True

    def run(self, announce: Callable[[str], None]) -> int:
        """Wait for events and step until the window should close; returns 0."""
        self.announce = announce
        while not self.should_close():
            self.wait_events(self.wait_time())
            self.step(self.clock())
        return 0
