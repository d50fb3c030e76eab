"""Scripted input for soak tests and debugging: `shadelab view --script FILE`.

One command per line; `#` starts a comment; `repeat N A; B; ...` plays the
commands after it N times. Keys go through the window's own GLFW key path
and resizes are real window resizes, so a script exercises what a user
does, only faster than xdotool can:

    key M                 press a key (key map token name; `key shift+S`)
    frame [N]             let N frames (default 1) pass before the next command
    resize WxH            resize the window and wait for the framebuffer to follow
    resize 0x0            minimise as GLFW reports it (framebuffer-size callback
                          with 0 x 0: X cannot make a 0 x 0 window); `restore` undoes it
    restore               report the real framebuffer size again
    drag BUTTON DX DY     a mouse drag (left / right / middle), window units
    scroll DY             scroll wheel
    drop PATH             a file dropped on the window
    stats [LABEL]         print `stats LABEL {json}` (GL objects, memory, compiles)
    quit                  close the window
"""

import json
import time
from collections import deque
from pathlib import Path

import glfw

from app.errors import ShadelabError
from app.platforms.glfw_window import KEY_CODES, Window
from app.viewer.controller import ViewerController

RESIZE_TIMEOUT = 3.0


def parse_script(text: str) -> list[list[str]]:
    """Commands as word lists, `repeat` expanded."""
    commands: list[list[str]] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        times = 1
        if line.startswith("repeat "):
            _, count, line = line.split(None, 2)
            if not count.isdigit():
                raise ShadelabError(f"script line {number}: repeat needs a count, got {count!r}")
            times = int(count)
        body = [part.split() for part in line.split(";") if part.strip()]
        commands += [list(c) for _ in range(times) for c in body]
    return commands


class Script:
    """Plays commands from the render loop, one frame's worth at a time."""

    def __init__(self, path: Path, window: Window, controller: ViewerController) -> None:
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise ShadelabError(f"{path}: cannot read script: {exc.strerror}") from None
        self.commands = deque(parse_script(text))
        self.window, self.controller = window, controller
        self._wait = 0

    def install(self) -> None:
        self.window.on_frame = self.step

    def step(self) -> None:
        """Run commands until one asks for frames to pass (or the script ends)."""
        if self._wait > 0:
            self._wait -= 1
            return
        while self.commands:
            command, *args = self.commands.popleft()
            handler = getattr(self, f"_cmd_{command}", None)
            if handler is None:
                raise ShadelabError(f"script: unknown command {command!r}")
            if handler(*args):  # `frame`: this loop iteration draws the first one
                return
        self.window.on_frame = None  # done: back to an interactive window

    def _cmd_key(self, name: str) -> None:
        shift = name.startswith("shift+")
        code = KEY_CODES[name.removeprefix("shift+")]
        mods = glfw.MOD_SHIFT if shift else 0
        self.window.on_key_code(code, glfw.PRESS, mods)
        self.window.on_key_code(code, glfw.RELEASE, mods)

    def _cmd_frame(self, count: str = "1") -> bool:
        self._wait = max(int(count), 1) - 1
        return True

    def _cmd_resize(self, size: str) -> None:
        w, h = (int(v) for v in size.lower().split("x"))
        if w == 0 or h == 0:
            self.window.report_size(0, 0)
            return
        glfw.set_window_size(self.window.handle, w, h)
        deadline = time.monotonic() + RESIZE_TIMEOUT
        while self.controller.size != self.window.framebuffer_size() or \
                self.window.window_size() != (w, h):
            if time.monotonic() > deadline:
                raise ShadelabError(f"script: the window did not reach {w}x{h}")
            glfw.poll_events()
            time.sleep(0.001)

    def _cmd_restore(self) -> None:
        self.window.report_size(*self.window.framebuffer_size())

    def _cmd_drag(self, button: str, dx: str, dy: str) -> None:
        height = self.window.window_size()[1]
        self.controller.on_drag(button, float(dx), float(dy), height)

    def _cmd_scroll(self, dy: str) -> None:
        self.controller.on_scroll(float(dy))

    def _cmd_drop(self, path: str) -> None:
        self.controller.on_drop([path])

    def _cmd_stats(self, label: str = "") -> None:
        stats = json.dumps(self.controller.debug_stats(), sort_keys=True)
        self.controller.hooks.announce(f"stats {label} {stats}".replace("  ", " "))

    def _cmd_quit(self) -> None:
        self.window.close()
