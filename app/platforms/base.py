"""What every platform offers (after pyrender's platforms/base.py), and what a window calls.

A platform owns one GL context: the headless EGL and OSMesa backends and the
two windows (GLFW, and the headless window over EGL) are the only code that
creates one. A window knows nothing of the viewer: it translates its input
into the `WindowCallbacks` below (after moderngl-window's WindowConfig) and
draws by calling `on_render` with its framebuffer.
"""

from __future__ import annotations

from typing import Protocol

import moderngl


class Platform(Protocol):
    """A GL context's life: created current, bound and unbound on request, released once."""

    name: str
    ctx: moderngl.Context

    def make_current(self) -> None: ...
    def unbind(self) -> None: ...
    def release(self) -> None: ...


class WindowCallbacks(Protocol):
    """What a window calls; key names are GLFW's tokens without ``KEY_`` ("M", "LEFT_BRACKET")."""

    def on_key(self, key: str, shift: bool = False, repeat: bool = False) -> None: ...
    def on_drag(self, button: str, dx: float, dy: float, window_height: float) -> None: ...
    def on_scroll(self, dy: float) -> None: ...
    def on_resize(self, width: int, height: int) -> None: ...
    def on_scale(self, scale: float) -> None: ...
    def on_drop(self, paths: list[str]) -> None: ...
    def tick(self, now: float) -> None: ...
    def on_render(self, screen: moderngl.Framebuffer, now: float) -> bool: ...
