"""Options of `shadelab view`, shared by the CLI's parser and `python -m app.viewer`.

Importing this module must stay cheap (no GLFW, no GL): app/cli.py builds its
parser from it on every run.
"""

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

from app.adaptive.choose import DEFAULT_BUDGET, check_budget, check_frame_budget
from app.argparsing import ArgumentParser, memory_arg, size_arg
from app.errors import ShadelabError
from app.scene.budget import default_limit
from app.scene.contract import MODES, UP_AXES

HUD_CHOICES = ("compact", "full", "off")  # app/viewer/state.py HUD_LEVELS, what U cycles

SCREENSHOT_DIR_ENV = "SHADELAB_SCREENSHOT_DIR"
LOAD_TIMEOUT = 60.0  # app/viewer/loading.py: a load not done by then is abandoned
DEFAULT_FRAME_BUDGET = 33.0  # ms: auto's budget while the camera moves (30 fps)


@dataclass
class ViewerOptions:
    size: tuple[int, int] | None = None   # window size in screen units (default: the scene's)
    mode: str | None = None               # starting mode (default: the scene's)
    screenshot_dir: Path | None = None    # default: $SHADELAB_SCREENSHOT_DIR, else the cwd
    vsync: bool = True
    hud: str = "compact"                  # one of HUD_CHOICES
    samples: int | None = None            # multisampling of the view (default: the scene's)
    shader_dir: Path | None = None        # default: the bundled shaders/
    script: Path | None = None            # debug: actions to play (see app/viewer/script.py)
    poll_interval: float = 0.25           # seconds between hot-reload checks
    up: str | None = None                 # a mesh file's up axis (default: its format's)
    budget: float = DEFAULT_BUDGET        # A, camera still: mean ꟻLIP per object
    frame_budget: float = DEFAULT_FRAME_BUDGET  # A, camera moving: milliseconds
    max_memory: int | None = None         # the view's targets (default: half what is available)
    load_timeout: float = LOAD_TIMEOUT    # seconds a dropped or changed file may take to load

    def check(self) -> None:
        """Refuse bad budgets or HUD levels (one-line ShadelabError) before any window opens."""
        check_budget(self.budget)
        check_frame_budget(self.frame_budget)
        if self.hud not in HUD_CHOICES:
            raise ShadelabError(f"--hud: expected one of {', '.join(HUD_CHOICES)}, got {self.hud!r}")

    def memory_limit(self) -> int | None:
        """The bytes the view's targets may take (app/viewer/view_size.py)."""
        return default_limit() if self.max_memory is None else self.max_memory

    def screenshots(self) -> Path:
        if self.screenshot_dir is not None:
            return self.screenshot_dir
        return Path(os.environ.get(SCREENSHOT_DIR_ENV) or ".")


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """The viewer's options (not the SCENE positional, which the caller adds)."""
    parser.add_argument("--size", type=size_arg, help="window size WxH (default: the scene's)")
    parser.add_argument("--mode", choices=MODES, help="starting shading mode (default: scene's)")
    parser.add_argument("--screenshot-dir", type=Path,
                        help=f"folder for S screenshots (default: ${SCREENSHOT_DIR_ENV} or .)")
    parser.add_argument("--no-vsync", dest="vsync", action="store_false",
                        help="start with vsync off (V toggles it)")
    parser.add_argument("--hud", nargs="?", choices=HUD_CHOICES, const="compact",
                        default="compact",
                        help="the HUD to start with: compact (one or two lines, the default), "
                             "full (the whole panel) or off; U cycles them")
    parser.add_argument("--no-hud", dest="hud", action="store_const", const="off",
                        help="start with the HUD off (the same as --hud off)")
    parser.add_argument("--samples", type=int, choices=(0, 2, 4), metavar="N",
                        help="multisampling of the view: 0 (off), 2 or 4 (default: the scene's "
                             "render.samples; X toggles it)")
    parser.add_argument("--shader-dir", type=Path,
                        help="GLSL folder to load and watch (default: the bundled shaders)")
    parser.add_argument("--up", choices=UP_AXES,
                        help="a mesh file's up axis, turned to point up (default: the format's "
                             "convention: z for STL, y for glTF and the others)")
    parser.add_argument("--budget", type=float, default=DEFAULT_BUDGET,
                        help=f"auto (A), camera still: mean ꟻLIP per object (default {DEFAULT_BUDGET:g})")
    parser.add_argument("--frame-budget", type=float, default=DEFAULT_FRAME_BUDGET, metavar="MS",
                        help="auto (A), camera moving: frame milliseconds "
                             f"(default {DEFAULT_FRAME_BUDGET:g})")
    parser.add_argument("--max-memory", type=memory_arg, metavar="SIZE",
                        help="memory the view's offscreen targets may take, e.g. 2G (default: "
                             "half the available memory); a larger window is drawn smaller")
    parser.add_argument("--script", type=Path, help=argparse.SUPPRESS)  # debug and soak tests
    parser.add_argument("--poll-interval", type=float, default=0.25, help=argparse.SUPPRESS)


def options_from_args(args: argparse.Namespace) -> ViewerOptions:
    return ViewerOptions(size=args.size, mode=args.mode, screenshot_dir=args.screenshot_dir,
                         vsync=args.vsync, hud=args.hud, samples=args.samples,
                         shader_dir=args.shader_dir,
                         script=args.script, poll_interval=args.poll_interval,
                         up=args.up, budget=args.budget, frame_budget=args.frame_budget,
                         max_memory=args.max_memory)


def build_parser() -> argparse.ArgumentParser:
    """`python -m app.viewer [SCENE] [options]`: the same as `shadelab view`."""
    parser = ArgumentParser(prog="shadelab view",
                                     description="Interactive flat / Gouraud / Phong viewer.")
    parser.add_argument("scene", nargs="?", help="scene TOML or mesh file (default: bundled scene)")
    add_view_arguments(parser)
    return parser
