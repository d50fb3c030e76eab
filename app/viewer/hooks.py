"""What the viewer asks of its window (vsync, close, title, a GL loader) and where it prints."""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from app.platforms.info import ProcLoader


def stdout_line(line: str) -> None:
    print(line, flush=True)  # tests and scripts read these lines as they come


class WindowControls(Protocol):
    """What both windows (GLFW, headless) offer the viewer."""

    def set_vsync(self, on: bool) -> None: ...
    def close(self) -> None: ...
    def set_title(self, title: str) -> None: ...
    @property
    def gl_loader(self) -> ProcLoader | None: ...


@dataclass
class WindowHooks:
    """The defaults do nothing (a viewer drawing into a bare framebuffer)."""

    set_vsync: Callable[[bool], None] = lambda on: None
    close: Callable[[], None] = lambda: None
    set_title: Callable[[str], None] = lambda title: None
    announce: Callable[[str], None] = stdout_line
    gl_loader: ProcLoader | None = None  # for the GL object probe in debug stats
    screen_size: Callable[[], tuple[int, int] | None] = lambda: None  # None: unknown

    @classmethod
    def of(cls, window: WindowControls, announce: Callable[[str], None] = stdout_line) -> "WindowHooks":
        """The hooks of a window (GLFW or headless): both offer the same four, and the
        GLFW window the screen's size."""
        return cls(set_vsync=window.set_vsync, close=window.close, set_title=window.set_title,
                   announce=announce, gl_loader=window.gl_loader,
                   screen_size=getattr(window, "screen_size", lambda: None))
