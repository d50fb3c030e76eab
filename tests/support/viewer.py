"""Viewer test helpers: the viewer in a headless window, or for real in Xvfb with xdotool.

`HeadlessViewer` runs the controller in app/platforms/headless_window.py on
the suite's EGL context: input by calls, frames on demand, no X server. What
only a real window shows uses `XServer` + `Viewer` below.

Input is real X input: `xdotool key` / `mousedown` go through the XTEST
extension, exactly like a keyboard and mouse; `windowsize` is a real window
resize. The viewer reports on stdout ("ready ...", "screenshot: PATH",
"stats LABEL {json}" from a script, F12's bare JSON line), which these helpers wait for.
"""

from __future__ import annotations

import json
import os
import queue
import shutil
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
from PIL import Image

from app.platforms.headless import HeadlessContext
from app.platforms.headless_window import HeadlessWindow
from app.viewer.controller import ViewerController
from app.viewer.hooks import WindowHooks
from app.viewer.options import ViewerOptions
from app.viewer.scene_source import SceneSource
from tests.support.cli import IDLE_S, cli_env, finish, start, tree_cpu_seconds

TIMEOUT = 30.0  # seconds an X tool (Xvfb's server, xdotool) may take for one request


def require_tools() -> None:
    """Fail (not skip) with the packages to install: CI installs them (.ci/run)."""
    missing = [t for t in ("Xvfb", "xdotool") if shutil.which(t) is None]
    if missing:
        raise RuntimeError(f"viewer tests need {', '.join(missing)}: "
                           "apt-get install xvfb xdotool")


class HeadlessViewer:
    """The viewer in a HeadlessWindow; announced lines are collected in `lines`."""

    def __init__(self, context: HeadlessContext, scene: Path | None, size: tuple[int, int],
                 options: ViewerOptions) -> None:
        self.window = HeadlessWindow(size, context=context)
        self.lines: list[str] = []
        hooks = WindowHooks.of(self.window, announce=self.lines.append)
        try:
            self.controller = ViewerController(self.window.ctx, SceneSource(scene), options, hooks)
        except BaseException:
            self.window.release()
            raise
        self.window.attach(self.controller)
        self.now = 0.0

    def frame(self, count: int = 1, dt: float = 1 / 60) -> bool:
        """Let `count` frames pass (`dt` seconds each); whether the last one drew."""
        drawn = False
        for _ in range(count):
            self.now += dt
            drawn = self.window.frame(self.now)
        return drawn

    def key(self, *names: str) -> None:
        """Key presses by GLFW token name ("M", "shift+S", "LEFT_BRACKET"), a frame after each."""
        for name in names:
            self.window.key(name)
            self.frame()

    def wait_line(self, prefix: str, frames: int = 60) -> str:
        """The first line starting with `prefix` announced within `frames` frames (dt 1/20 s)."""
        seen = len(self.lines)
        for _ in range(frames):
            self.frame(dt=0.05)
            found = [line for line in self.lines[seen:] if line.startswith(prefix)]
            if found:
                return found[0]
        raise AssertionError(f"no {prefix!r} line in {self.lines[seen:]}")

    def settle(self) -> None:
        """Let frames pass until a dropped or changed file is loaded (or refused): the
        worker's parse is waited for with a generous bound, the window's tick installs it."""
        while (load := self.controller.loading) is not None:
            assert load.wait(120), f"{load.source.path} not loaded within 120 s"
            self.frame()

    def screenshot(self, hud: bool = False) -> tuple[Path, np.ndarray]:
        """Press S (or Shift+S) and load the PNG the viewer says it wrote."""
        self.window.key("shift+S" if hud else "S")
        line = self.wait_line("screenshot: ", frames=1)
        path = Path(line.removeprefix("screenshot: "))
        return path, np.asarray(Image.open(path).convert("RGB"))

    def stats(self) -> dict:
        return self.controller.debug_stats()

    def close(self) -> None:
        self.controller.release()
        self.window.release()


class XServer:
    """An Xvfb on a free display number (Xvfb picks it: -displayfd)."""

    def __init__(self, screen: str = "1280x1024x24") -> None:
        require_tools()
        read_fd, write_fd = os.pipe()
        self.proc = subprocess.Popen(
            ["Xvfb", "-displayfd", str(write_fd), "-screen", "0", screen, "-nolisten", "tcp",
             "-noreset"], pass_fds=(write_fd,), stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        os.close(write_fd)
        with os.fdopen(read_fd) as f:
            number = f.readline().strip()
        if not number.isdigit():
            self.stop()
            raise RuntimeError("Xvfb did not start (no display number reported)")
        self.display = f":{number}"

    def env(self, **extra: str) -> dict[str, str]:
        """The command's environment (tests/support/cli.py) with DISPLAY pointing here."""
        return cli_env(display=self.display, **extra)

    def xdotool(self, *args: str, timeout: float = TIMEOUT) -> str:
        done = subprocess.run(["xdotool", *args], env=self.env(), capture_output=True,
                              text=True, timeout=timeout)
        if done.returncode != 0:
            raise RuntimeError(f"xdotool {' '.join(args)} failed: {done.stderr.strip()}")
        return done.stdout

    def stop(self) -> None:
        terminate(self.proc)


class Viewer:
    """`python -m app ARGS` (the `shadelab` command) in an X server, stdout lines collected."""

    def __init__(self, x: XServer, args: list[str], cwd: Path, env: dict[str, str] | None = None):
        self.x = x
        self.proc = start(*args, cwd=cwd, env=x.env(**(env or {})), bufsize=1)
        self.lines: queue.Queue[str] = queue.Queue()
        self.stdout: list[str] = []
        self.stderr: list[str] = []
        threading.Thread(target=self._pump, args=(self.proc.stdout, self.stdout, True),
                         daemon=True).start()
        threading.Thread(target=self._pump, args=(self.proc.stderr, self.stderr, False),
                         daemon=True).start()
        self.ready = self.wait_line("ready ")
        self.window = self._find_window()

    def _pump(self, stream, sink: list[str], to_queue: bool) -> None:
        for line in stream:
            sink.append(line.rstrip("\n"))
            if to_queue:
                self.lines.put(line.rstrip("\n"))

    def _find_window(self) -> str:
        out = self.x.xdotool("search", "--sync", "--onlyvisible", "--pid", str(self.proc.pid),
                             "--name", "^shadelab")
        return out.split()[0]

    def wait_line(self, prefix: str, idle_s: float = IDLE_S) -> str:
        """The next stdout line starting with `prefix` (lines before it are skipped), waited
        for while the viewer makes progress: it fails once the viewer has used no CPU for
        `idle_s` seconds (or exited), never after a wall-clock limit a busy CPU exceeds."""
        last_cpu, last_change = -1.0, time.monotonic()
        while True:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                used, now = tree_cpu_seconds(self.proc.pid), time.monotonic()
                if used != last_cpu:
                    last_cpu, last_change = used, now
                if now - last_change > idle_s or (self.proc.poll() is not None
                                                  and self.lines.empty()):
                    raise AssertionError(f"viewer printed no {prefix!r} line; stdout "
                                         f"{self.stdout}, stderr {self.stderr[-5:]}, "
                                         f"rc {self.proc.poll()}") from None
                continue
            if line.startswith(prefix):
                return line

    # ---------------------------------------------------------------- input

    def key(self, *names: str) -> None:
        """Real key presses (X keysym names: "1", "b", "shift+s", "Escape", "bracketleft").

        XTEST keys go to the focused window; focus is set first because
        unmapping a window (or another client) can take it away.
        """
        self.x.xdotool("windowfocus", "--sync", self.window, "key", "--delay", "20", *names)

    def drag(self, button: int, start: tuple[int, int], delta: tuple[int, int],
             steps: int = 8) -> None:
        """Press `button` at `start` (window coordinates), move by `delta` in steps, release."""
        x0, y0 = start
        self.x.xdotool("mousemove", "--window", self.window, str(x0), str(y0))
        self.x.xdotool("mousedown", str(button))
        for i in range(1, steps + 1):
            self.x.xdotool("mousemove", "--window", self.window,
                           str(x0 + delta[0] * i // steps), str(y0 + delta[1] * i // steps))
        self.x.xdotool("mouseup", str(button))

    def resize(self, width: int, height: int) -> None:
        self.x.xdotool("windowsize", "--sync", self.window, str(width), str(height))

    # ---------------------------------------------------------------- output

    def screenshot(self, hud: bool = False) -> tuple[Path, np.ndarray]:
        """Press S (or Shift+S) and load the PNG the viewer says it wrote."""
        self.key("shift+s" if hud else "s")
        path = Path(self.wait_line("screenshot: ").removeprefix("screenshot: "))
        return path, np.asarray(Image.open(path).convert("RGB"))

    def stats(self) -> dict:
        """Press F12 and parse the debug counters it prints (a line of pure JSON)."""
        self.key("F12")
        return json.loads(self.wait_line("{"))

    def wait_exit(self) -> int:
        """The viewer's exit code, waited for while it makes progress (cli.finish)."""
        finish(self.proc)
        return self.proc.returncode

    def close(self) -> None:
        terminate(self.proc)



def terminate(proc: subprocess.Popen) -> None:
    """Stop a child: SIGTERM, then SIGKILL if it is still there after 5 s."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


LOW_POLY_SCENE = """\
# A low-poly lit sphere: flat shows its facets, Gouraud smears the highlight.
[camera]
eye = [0.0, 0.3, 3.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 45.0
near = 0.5
far = 10.0

[render]
background = [0.1, 0.1, 0.15]
samples = 0

[[light]]
type = "point"
position = [1.5, 2.0, 3.0]
ambient = [0.1, 0.1, 0.1]
diffuse = [0.9, 0.9, 0.9]
specular = [1.0, 1.0, 1.0]

[[object]]
mesh = "sphere"
segments = 10
rings = 6
[object.material]
ambient = [0.3, 0.2, 0.2]
diffuse = [0.8, 0.3, 0.25]
specular = [1.0, 1.0, 1.0]
shininess = {shininess}
"""


def write_scene(folder: Path, shininess: float = 60.0, name: str = "sphere.toml") -> Path:
    path = folder / name
    path.write_text(LOW_POLY_SCENE.format(shininess=shininess))
    return path
