"""The interactive viewer: `shadelab view [SCENE]`.

A GLFW window over the same Renderer the headless path uses: the viewer
creates the context, translates input and draws the overlays and HUD.
See the README (Viewer) for the keys. Importing this package does not import GLFW.
"""

import sys
from pathlib import Path

from app.errors import ShadelabError
from app.viewer.options import ViewerOptions, build_parser, options_from_args

__all__ = ["run_viewer", "main", "ViewerOptions"]


def run_viewer(scene: str | None = None, options: ViewerOptions | None = None) -> int:
    """Open the viewer on `scene` (a TOML scene or a mesh file; None: the bundled scene).

    Returns 0 when the window is closed; raises ShadelabError (the CLI prints
    it as one line, exit 2) for a bad scene, a shader error or no display.
    """
    from app.viewer.controller import SceneSource, ViewerController
    from app.viewer.window import Window

    options = options or ViewerOptions()
    source = SceneSource(Path(scene) if scene else None)
    size = options.size or tuple(source.load().render.size)  # parse errors before a window
    window = Window("shadelab", size, vsync=options.vsync)
    try:
        controller = ViewerController(window.ctx, source, options, window.hooks())
        try:
            window.attach(controller)
            if options.script is not None:
                from app.viewer.script import Script

                Script(options.script, window, controller).install()
            return window.run(controller.hooks.announce)
        finally:
            controller.release()
    finally:
        window.release()


def main(argv: list[str] | None = None) -> int:
    """`python -m app.viewer [SCENE] [options]`, the same as `shadelab view`."""
    args = build_parser().parse_args(argv)
    try:
        return run_viewer(args.scene, options_from_args(args))
    except ShadelabError as exc:
        print(f"shadelab view: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
