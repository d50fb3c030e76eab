"""A window without a display: a framebuffer in a headless (EGL) context, driven by calls.

It offers what the GLFW window offers the viewer (the `WindowCallbacks` it
calls, set_vsync / close / set_title / gl_loader) and takes its input as
method calls instead of X events, so the viewer's behaviour can be tested
and timed without Xvfb. Its `frame()` is `WindowBase.step`, the GLFW window's
own loop pass, so minimised and idle windows behave here as they do there:

    window = HeadlessWindow((320, 240))
    window.attach(viewer)          # anything implementing WindowCallbacks
    window.key("M"); window.drag("left", 40, 10); window.frame()
    image = window.read()          # (240, 320, 3) uint8, top row first
"""

from __future__ import annotations

import time

import moderngl
import numpy as np

from app.platforms.base import WindowBase
from app.platforms.headless import HeadlessContext, create_context
from app.platforms.info import ProcLoader, context_loader


class HeadlessWindow(WindowBase):
    """An offscreen RGBA8 + depth framebuffer standing in for a window's, resized like one.

    With `context` given the window draws in it and leaves it alive on release
    (the test suite's shared context); otherwise it creates and owns one.
    """

    name = "headless"

    def __init__(self, size: tuple[int, int], context: HeadlessContext | None = None,
                 backend: str = "egl") -> None:
        super().__init__()
        self._owns = context is None
        self.context = context or create_context(backend)
        self.context.make_current()
        self.ctx: moderngl.Context = self.context.ctx
        self.vsync: bool | None = None
        self.title = ""
        self.closed = False
        self.waits: list[float] = []  # the loop's event waits (seconds), for tests
        self._parts: list[moderngl.Renderbuffer] = []
        self.fbo: moderngl.Framebuffer | None = None
        self._start = time.monotonic()
        self._fb_size = (max(int(size[0]), 0), max(int(size[1]), 0))
        self._allocate()

    def _allocate(self) -> None:
        """A framebuffer of the requested size (at least 1 x 1: GL has no empty one)."""
        self._free()
        size = (max(self._fb_size[0], 1), max(self._fb_size[1], 1))
        self._parts = [self.ctx.renderbuffer(size, 4), self.ctx.depth_renderbuffer(size)]
        self.fbo = self.ctx.framebuffer([self._parts[0]], self._parts[1])

    def _free(self) -> None:
        for obj in (self.fbo, *self._parts):
            if obj is not None:
                obj.release()
        self.fbo, self._parts = None, []

    # ------------------------------------------------------------ the platform protocol

    def make_current(self) -> None:
        self.context.make_current()

    def release(self) -> None:
        """Free the framebuffer, and the context if this window created it."""
        self.make_current()
        self._free()
        if self._owns:
            self.context.release()
        else:
            self.context.gc()

    # ------------------------------------------------------------ what the viewer may ask

    def set_vsync(self, on: bool) -> None:
        self.vsync = on  # nothing is presented: only remembered, for tests

    def close(self) -> None:
        self.closed = True

    def set_title(self, title: str) -> None:
        self.title = title

    @property
    def gl_loader(self) -> ProcLoader | None:
        return context_loader(self.ctx)

    # ------------------------------------------------------------ the loop's platform side

    def framebuffer(self) -> moderngl.Framebuffer:
        return self.fbo

    def framebuffer_size(self) -> tuple[int, int]:
        return self._fb_size

    def should_close(self) -> bool:
        return self.closed

    def wait_events(self, timeout: float) -> None:
        self.waits.append(timeout)  # the events are the method calls below, already delivered

    def clock(self) -> float:
        return time.monotonic() - self._start

    # ------------------------------------------------------------ injected events

    def key(self, name: str, repeat: bool = False) -> None:
        """A key press by GLFW token name; ``"shift+S"`` holds Shift."""
        shift = name.startswith("shift+")
        self.callbacks.on_key(name.removeprefix("shift+"), shift=shift, repeat=repeat)

    def keys(self, *names: str) -> None:
        for name in names:
            self.key(name)

    def drag(self, button: str, dx: float, dy: float) -> None:
        """A drag with `button` held, in window units (= pixels: the scale is 1)."""
        self.callbacks.on_drag(button, float(dx), float(dy), float(self.size[1]))

    def scroll(self, dy: float) -> None:
        self.callbacks.on_scroll(float(dy))

    def drop(self, *paths: str) -> None:
        self.callbacks.on_drop([str(p) for p in paths])

    def resize(self, width: int, height: int) -> None:
        """A new framebuffer size; 0 x 0 is what some platforms report when minimised."""
        self._fb_size = (max(int(width), 0), max(int(height), 0))
        self._allocate()
        self.report_size(*self._fb_size)

    def iconify(self, iconified: bool = True) -> None:
        """Minimise (or restore) the window, as GLFW's iconify callback reports it."""
        self.set_iconified(iconified)

    # ------------------------------------------------------------ drawing

    def frame(self, now: float | None = None) -> bool:
        """One pass of the render loop (WindowBase.step) at `now` (default: the clock),
        after the loop's event wait; whether anything was drawn."""
        self.make_current()
        self.wait_events(self.wait_time())
        return self.step(self.clock() if now is None else now)

    def read(self) -> np.ndarray:
        """The framebuffer as (height, width, 3) uint8, top row first (like a PNG)."""
        w, h = max(self._fb_size[0], 1), max(self._fb_size[1], 1)
        data = self.fbo.read(viewport=(0, 0, w, h), components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1].copy()
