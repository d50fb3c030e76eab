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

It is read as every input file is (app/files.py: a regular file, at most 1 MiB, UTF-8)
and checked whole before the window opens: an unknown command or key, a bad count or
size is one line naming the file, the line and the value (exit 2). It stays a hidden
option: the Xvfb tests need the real window's key path in a subprocess, and a file is
how they hand it the input.
"""

import json
import math
import time
from collections import deque
from pathlib import Path

import glfw

from app.argparsing import MAX_SIZE
from app.errors import ShadelabError
from app.files import MIB, read_text_input
from app.platforms.glfw_window import KEY_CODES, Window
from app.viewer.controller import ViewerController

RESIZE_TIMEOUT = 3.0
SCRIPT_LIMIT = 1 * MIB    # a script is read as every input file is (app/files.py)
MAX_COMMANDS = 1_000_000  # after `repeat`: a soak test plays some thousands
MAX_FRAMES = 100_000      # one `frame N`
BUTTONS = ("left", "right", "middle")


def read_script(path: Path) -> list[list[str]]:
    """A script file's commands, checked: a regular file within SCRIPT_LIMIT, UTF-8, every
    command known with its arguments in range; else one ShadelabError line naming the file,
    the line and the value. Read before the window opens."""
    text = read_text_input(path, SCRIPT_LIMIT, "script")
    try:
        return parse_script(text)
    except ShadelabError as exc:
        raise ShadelabError(f"{path}: {exc}") from None


def parse_script(text: str) -> list[list[str]]:
    """Commands as word lists, `repeat` expanded, each checked (`check_command`)."""
    commands: list[list[str]] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        times = 1
        if line.split()[0] == "repeat":
            _, count, line = (line.split(None, 2) + ["", ""])[:3]
            times = _number(count, int, 1, MAX_COMMANDS, f"line {number}: repeat's count")
        body = [part.split() for part in line.split(";") if part.strip()]
        for command in body:
            _check_command(command, f"line {number}")
        if len(commands) + times * len(body) > MAX_COMMANDS:
            raise ShadelabError(f"line {number}: over {MAX_COMMANDS:,} commands in all")
        commands += [list(c) for _ in range(times) for c in body]
    return commands


def _check_command(words: list[str], where: str) -> None:
    """Refuse an unknown command, a wrong count of arguments or a value out of range."""
    name, *args = words
    arity = {"key": (1, 1), "frame": (0, 1), "resize": (1, 1), "restore": (0, 0),
             "drag": (3, 3), "scroll": (1, 1), "drop": (1, 1), "stats": (0, 1), "quit": (0, 0)}
    if name not in arity:
        raise ShadelabError(f"{where}: unknown command {name!r} (known: {', '.join(arity)})")
    low, high = arity[name]
    if not low <= len(args) <= high:
        raise ShadelabError(f"{where}: {name} takes {low if low == high else f'{low} to {high}'} "
                            f"argument{'s' if high != 1 else ''}, got {len(args)}")
    if name == "key" and args[0].removeprefix("shift+") not in KEY_CODES:
        raise ShadelabError(f"{where}: unknown key {args[0]!r} (GLFW's names: M, F12, LEFT_BRACKET)")
    if name == "frame" and args:
        _number(args[0], int, 1, MAX_FRAMES, f"{where}: frame's count")
    if name == "resize":
        _size(args[0], where)
    if name == "drag":
        if args[0] not in BUTTONS:
            raise ShadelabError(f"{where}: drag's button must be one of {', '.join(BUTTONS)}, "
                                f"got {args[0]!r}")
        for value in args[1:]:
            _number(value, float, -1e6, 1e6, f"{where}: drag's distance")
    if name == "scroll":
        _number(args[0], float, -1e6, 1e6, f"{where}: scroll's distance")


def _number(text: str, kind: type, low: float, high: float, what: str) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise ShadelabError(f"{what}: expected {'an integer' if kind is int else 'a number'}, "
                            f"got {text!r}") from None
    if not (math.isfinite(value) and low <= value <= high):
        bounds = f"{low:,}..{high:,}" if kind is int else f"{low:g}..{high:g}"
        raise ShadelabError(f"{what}: must be in {bounds}, got {text!r}")
    return value


def _size(text: str, where: str) -> tuple[int, int]:
    """WxH of `resize`: 0x0 (minimised) or each side in 1..MAX_SIZE."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ShadelabError(f"{where}: resize expects WxH such as 800x600, got {text!r}") from None
    if (w, h) != (0, 0) and not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise ShadelabError(f"{where}: resize's sides must be in 1..{MAX_SIZE} (or 0x0), "
                            f"got {text!r}")
    return w, h


class Script:
    """Plays commands from the render loop, one frame's worth at a time."""

    def __init__(self, commands: list[list[str]], window: Window,
                 controller: ViewerController) -> None:
        self.commands = deque(commands)  # read_script's, checked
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
            if getattr(self, f"_cmd_{command}")(*args):  # `frame`: this loop iteration draws the first one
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
        w, h = _size(size, "script")
        if w == 0 or h == 0:
            self.window.report_size(0, 0)
            return
        glfw.set_window_size(self.window.handle, w, h)
        largest = self.window.largest()  # a window past it is sized back to it
        w, h = min(w, largest[0]), min(h, largest[1])
        deadline = time.monotonic() + RESIZE_TIMEOUT
        while self.controller.window_size != self.window.framebuffer_size() or \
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

    def _cmd_drop(self, path: str) -> bool:
        """Drop, then wait for the worker's parse: this pass's tick installs it."""
        self.controller.on_drop([path])
        self.controller.loading.wait(self.controller.options.load_timeout)
        return True

    def _cmd_stats(self, label: str = "") -> None:
        stats = json.dumps(self.controller.debug_stats(), sort_keys=True)
        self.controller.hooks.announce(f"stats {label} {stats}".replace("  ", " "))

    def _cmd_quit(self) -> None:
        self.window.close()
