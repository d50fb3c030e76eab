"""Headless Chromium driven over the DevTools protocol, through a pipe (standard library only).

`--remote-debugging-pipe` makes Chromium read NUL-separated JSON commands from its fd 3
and write replies and events to its fd 4: no websocket, no port, no driver package.
WebGL2 comes from SwiftShader (`--use-angle=swiftshader`), so the lecture's live views
run on this machine without a GPU. A hang is told as tests/support/cli.py tells it: the
browser's process tree using no CPU for IDLE_S while a reply is awaited; no wall clock.
"""

from __future__ import annotations

import base64
import io
import json
import os
import select
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
from PIL import Image

from tests.support.cli import IDLE_S, Hung, kill_tree, tree_cpu_seconds

CHROMIUM = shutil.which("chromium")
FLAGS = ["--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--mute-audio", "--hide-scrollbars",
         "--force-device-scale-factor=1", "--remote-debugging-pipe"]


def _child_fds(to_browser: int, from_browser: int):
    """preexec: the command pipe as the child's fd 3, the reply pipe as its fd 4."""
    def setup() -> None:
        a, b = os.dup(to_browser), os.dup(from_browser)
        os.dup2(a, 3)
        os.dup2(b, 4)
    return setup


class Browser:
    """One Chromium with one page (`window` = (W, H) CSS pixels), closed by `close()`."""

    def __init__(self, profile: Path, window: tuple[int, int] = (1280, 900), flags: tuple[str, ...] = ()
                 ) -> None:
        if CHROMIUM is None:
            raise AssertionError("chromium not installed: apt-get install chromium (.ci/run does)")
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        self.proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, *flags, f"--user-data-dir={profile}", f"--window-size={window[0]},{window[1]}",
             "about:blank"], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL, start_new_session=True, pass_fds=(3, 4),
            preexec_fn=_child_fds(cmd_r, out_w))
        os.close(cmd_r)
        os.close(out_w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict] = []
        page = next(t for t in self.call("Target.getTargets")["targetInfos"] if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", targetId=page["targetId"],
                                 flatten=True)["sessionId"]
        self.call("Page.enable", session=True)
        self.call("Runtime.enable", session=True)

    # ------------------------------------------------------------ protocol

    def call(self, method: str, session: bool = False, **params) -> dict:
        """Send one command and wait for its reply (events meanwhile go to `events`)."""
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params}
        if session:
            message["sessionId"] = self.session
        os.write(self._cmd_w, json.dumps(message).encode() + b"\0")
        while True:
            reply = self._read()
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise AssertionError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def _read(self) -> dict:
        last_cpu, last_change = -1.0, time.monotonic()
        while b"\0" not in self._buffer:
            ready, _, _ = select.select([self._out_r], [], [], 0.25)
            if ready:
                chunk = os.read(self._out_r, 1 << 20)
                if not chunk:
                    raise AssertionError(f"chromium closed the pipe (exit {self.proc.poll()})")
                self._buffer += chunk
                last_change = time.monotonic()
                continue
            used = tree_cpu_seconds(self.proc.pid)
            if used != last_cpu:
                last_cpu, last_change = used, time.monotonic()
            elif time.monotonic() - last_change > IDLE_S:
                self.close()
                raise Hung(f"chromium: no reply and no CPU used for {IDLE_S:g} s")
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    # ------------------------------------------------------------ page

    def evaluate(self, expression: str):
        """The value of a JavaScript expression (a promise is awaited); a thrown error fails."""
        result = self.call("Runtime.evaluate", session=True, expression=expression,
                           awaitPromise=True, returnByValue=True)
        if "exceptionDetails" in result:
            raise AssertionError(f"{expression[:200]}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def open(self, url: str) -> None:
        """Navigate and wait until the page says its live views started (data-live-ready)."""
        self.call("Page.navigate", session=True, url=url)
        self.evaluate("new Promise(function (done) { (function wait() {"
                      " if (document.readyState === 'complete' && document.body"
                      " && document.body.getAttribute('data-live-ready') === '1') done(true);"
                      " else setTimeout(wait, 50); })(); })")

    def canvas(self, selector: str) -> np.ndarray:
        """The canvas's drawing buffer (H, W, 3) uint8, row 0 at the top."""
        uri = self.evaluate(f"document.querySelector({json.dumps(selector)}).toDataURL('image/png')")
        return decode(uri)

    def screenshot(self, selector: str | None = None) -> np.ndarray:
        """The page as shown (`selector`: that element's box only)."""
        params: dict = {"format": "png", "captureBeyondViewport": True}
        if selector is not None:
            box = self.evaluate(f"(function () {{ var r = document.querySelector({json.dumps(selector)})"
                                ".getBoundingClientRect(); return [r.left + scrollX, r.top + scrollY,"
                                " r.width, r.height]; })()")
            params["clip"] = {"x": box[0], "y": box[1], "width": box[2], "height": box[3], "scale": 1}
        return decode("data:image/png;base64," + self.call("Page.captureScreenshot", session=True,
                                                            **params)["data"])

    def drag(self, selector: str, dx: float, dy: float) -> None:
        """A left-button drag across the element, from its centre, as a mouse would."""
        self.evaluate(f"document.querySelector({json.dumps(selector)}).scrollIntoView()")
        x, y = self.evaluate(f"(function () {{ var r = document.querySelector({json.dumps(selector)})"
                             ".getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2];"
                             " })()")
        send = lambda kind, px, py, buttons: self.call(  # noqa: E731
            "Input.dispatchMouseEvent", session=True, type=kind, x=px, y=py, button="left",
            buttons=buttons, clickCount=1)
        send("mousePressed", x, y, 1)
        for k in range(1, 5):
            send("mouseMoved", x + dx * k / 4, y + dy * k / 4, 1)
        send("mouseReleased", x + dx, y + dy, 0)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.proc.poll() is None:
            kill_tree(self.proc)
            self.proc.wait()
        for fd in (self._cmd_w, self._out_r):
            try:
                os.close(fd)
            except OSError:
                pass
        self._cmd_w = self._out_r = -1


def decode(uri: str) -> np.ndarray:
    data = base64.b64decode(uri.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))
