"""Count the two walks docs/architecture.md describes, from a checkout:

    .venv/bin/python docs/trace_walk.py            # both walks, at this checkout

- render: `shadelab render assets/meshes/bunny.ply --mode phong --out PNG`, from
  `app.cli.main` to the PNG on disk;
- key: the mode key `M` in a (headless) viewer window, from the key callback to the end
  of the next frame.

Printed per walk: the distinct functions of the package that ran (`calls`; module
top levels, comprehensions, lambdas and generated dataclass methods left out), the
modules they live in, and `hops`, the deepest nesting of package calls (the length of
the longest chain of package functions each calling the next).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
APP = str(REPO / "app")
sys.path.insert(0, str(REPO))


def _crossings(stack: list[tuple[str, str]]) -> list[str]:
    """The modules a chain of (module, function) calls passes through, a module repeated
    only when left and re-entered."""
    out: list[str] = []
    for module, _ in stack:
        if not out or out[-1] != module:
            out.append(module)
    return out


class Walk:
    """A profile hook that records the package's functions while it is installed."""

    def __init__(self) -> None:
        self.functions: set[str] = set()
        self.modules: set[str] = set()
        self.stack: list[tuple[str, str]] = []
        self.chain: list[str] = []  # the deepest chain seen
        self.module_chain: list[str] = []  # the chain that crosses modules most often

    def _hook(self, frame, event: str, _arg) -> None:
        code = frame.f_code
        if not code.co_filename.startswith(APP) or code.co_name.startswith("<"):
            return
        if event == "call":
            module = code.co_filename[len(str(REPO)) + 1:-3].replace("/", ".")
            self.functions.add(f"{module}.{code.co_qualname}")
            self.modules.add(module)
            self.stack.append((module, f"{module}.{code.co_qualname}"))
            if len(self.stack) > len(self.chain):
                self.chain = [f for _, f in self.stack]
            crossings = _crossings(self.stack)
            if len(crossings) > len(self.module_chain):
                self.module_chain = crossings
        elif event == "return" and self.stack:
            self.stack.pop()

    def __enter__(self) -> Walk:
        sys.setprofile(self._hook)
        return self

    def __exit__(self, *_exc) -> None:
        sys.setprofile(None)

    def line(self, name: str) -> str:
        return (f"{name}: {len(self.functions)} calls through {len(self.modules)} modules; "
                f"{len(self.chain)} hops, {len(self.module_chain) - 1} of them between modules")


def render_walk() -> Walk:
    from app.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bunny.png"
        args = ["render", str(REPO / "assets/meshes/bunny.ply"), "--mode", "phong",
                "--out", str(out)]
        main(args)  # once untraced: imports and the driver's first compile are not the walk
        out.unlink()
        with Walk() as walk:
            code = main(args)
        assert code == 0 and out.exists(), code
    return walk


def key_walk() -> Walk:
    from app.platforms.headless import create_context
    from app.viewer.options import ViewerOptions
    from tests.support.viewer import HeadlessViewer

    gl = create_context("auto")
    with tempfile.TemporaryDirectory() as tmp:
        v = HeadlessViewer(gl, None, (640, 480), ViewerOptions(screenshot_dir=Path(tmp)))
        try:
            for _ in range(4):  # every mode drawn once: programs compiled before the walk
                v.key("M")
                v.frame()
            with Walk() as walk:
                v.window.key("M")
                v.frame()
        finally:
            v.close()
    gl.release()
    return walk


if __name__ == "__main__":
    for name, walk in (("render bunny.ply --mode phong", render_walk),
                       ("mode key to the next frame", key_walk)):
        w = walk()
        print(w.line(name))
        if "--chain" in sys.argv:
            print("  the deepest chain:", " > ".join(w.chain))
            print("  the most modules:", " > ".join(w.module_chain))
