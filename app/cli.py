"""The `shadelab` command: render, info, view, bench.

User errors (bad scene, bad mesh, missing backend) print one line and exit 2.
"""

import argparse
import contextlib
import logging
import os
import sys
from pathlib import Path

from app.argparsing import ArgumentParser, memory_arg, size_arg
from app.errors import SceneError, ShadelabError, one_line
from app.files import describe_os_error, install_signal_exit
from app.scene.contract import MODES

EXIT_USAGE = 2


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="shadelab", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command")

    render = sub.add_parser("render", help="render a scene headless to PNG")
    render.add_argument("scene", nargs="?", help="scene TOML (default: the bundled scene)")
    render.add_argument("--mode", choices=[*MODES, "all"], help="shading mode (default: scene's)")
    render.add_argument("--size", type=size_arg, help="WxH in pixels (default: scene's)")
    render.add_argument("--out", type=Path,
                        help="output PNG (default: SCENE-MODE.png here, never replacing a file)")
    render.add_argument("--separate", action="store_true",
                        help="with --mode all: one file per mode instead of a labelled strip")
    render.add_argument("--force", action="store_true", help="overwrite an existing output file")
    render.add_argument("--shaders", choices=["specialised", "uber"], default="specialised",
                        help="programs generated from the scene's structure (default), or one "
                             "uber program per mode driven by uniforms")
    render.add_argument("--dump-shaders", type=Path, metavar="DIR",
                        help="write the final GLSL of each program used, with its cache key, to DIR")
    render.add_argument("--max-memory", type=memory_arg, metavar="SIZE",
                        help="memory a scene may need, e.g. 8G (default: half the available memory)")
    _backend_option(render)

    info = sub.add_parser("info", help="print the OpenGL backend, renderer and versions")
    _backend_option(info)

    view = sub.add_parser("view", help="open the interactive viewer")
    view.add_argument("scene", nargs="?", help="scene TOML (default: the bundled scene)")
    from app.viewer.options import add_view_arguments  # cheap: no GLFW import

    add_view_arguments(view)

    # Everything after `bench`, options and --help included, is app.bench's to parse: with
    # "-" not a prefix char here, "--quick" or "-h" first is a plain string REMAINDER takes.
    bench = sub.add_parser("bench", help="measure speed and accuracy (shadelab bench --help)",
                           add_help=False, prefix_chars="\0")
    bench.add_argument("args", nargs=argparse.REMAINDER)
    return parser


def _backend_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=["auto", "egl", "osmesa"], default="auto",
                   help="headless OpenGL backend (default: EGL, then OSMesa)")


def cmd_render(args: argparse.Namespace) -> int:
    from app.api import default_scene_path, render_modes
    from app.images import image_format, write_image, write_new_image
    from app.scene.parse import load_scene

    scene_path = Path(args.scene) if args.scene else default_scene_path()
    scene = load_scene(scene_path)
    mode = args.mode or scene.render.mode
    modes = MODES if mode == "all" else (mode,)
    if args.out is not None:  # refuse a bad name before the work, not after
        image_format(args.out)
    dumped: list[Path] = []

    def dump(renderer) -> None:  # before any PNG is written, so a refused dump writes nothing
        dumped.extend(renderer.programs.dump(args.dump_shaders, overwrite=args.force))

    images = render_modes(scene, modes, args.size, args.backend, shaders=args.shaders,
                          after=dump if args.dump_shaders else None, max_memory=args.max_memory)
    names = _output_names(args, scene_path.stem, modes, images)
    for path, _ in names:  # check every target before writing any (and its image type)
        image_format(path)
        if args.out is not None and os.path.lexists(path) and not args.force:
            raise ShadelabError(f"{path}: already exists (use --force to overwrite)")
    for path, img in names:
        written = write_image(img, path, args.force) if args.out else write_new_image(img, path)
        print(written)
    for path in dumped:
        print(path)
    return 0


def _output_names(args: argparse.Namespace, stem: str, modes: tuple[str, ...],
                  images: dict) -> list[tuple[Path, object]]:
    """(path, image) for each file to write; default names share one free `-N` suffix."""
    from app.images import labelled_strip, unique_path

    if len(modes) > 1 and not args.separate:
        return [(args.out or Path(f"{stem}-all.png"), labelled_strip(images))]
    if args.out is not None:
        if len(modes) == 1:
            return [(args.out, images[modes[0]])]
        return [(args.out.with_name(f"{args.out.stem}-{m}{args.out.suffix or '.png'}"), images[m])
                for m in modes]
    for n in range(10_000):
        tail = f"-{n}" if n else ""
        paths = [Path(f"{stem}-{m}{tail}.png") for m in modes]
        if all(unique_path(p) == p for p in paths):
            return list(zip(paths, (images[m] for m in modes), strict=True))
    raise ShadelabError(f"{stem}-*.png: no free output name")


def cmd_info(args: argparse.Namespace) -> int:
    from app.platforms.headless import create_context, gl_info

    with create_context(args.backend) as headless:
        print(f"backend: {headless.backend}")
        for key, value in gl_info(headless.ctx).items():
            print(f"{key}: {value}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from app.viewer import run_viewer
    from app.viewer.options import options_from_args

    return run_viewer(args.scene, options_from_args(args))


def cmd_bench(args: argparse.Namespace) -> int:
    from app.bench import main as bench_main

    return bench_main(args.args)


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `shadelab` console script and `python -m app`."""
    args = build_parser().parse_args(argv)
    if args.command is None:  # plain `shadelab`: the viewer, or headless without a display
        if _has_display():
            args = build_parser().parse_args(["view"])
        else:
            print("shadelab: no display found; rendering the default scene headless instead",
                  file=sys.stderr)
            args = build_parser().parse_args(["render", "--mode", "all"])
    handler = {"render": cmd_render, "info": cmd_info, "view": cmd_view, "bench": cmd_bench}
    logging.basicConfig(format="shadelab: note: %(message)s")  # e.g. duplicated faces dropped
    install_signal_exit()
    try:
        status = handler[args.command](args)
        sys.stdout.flush()  # a full or closed stdout fails here, inside the handler below
        return status
    except (ShadelabError, SceneError) as exc:
        print(f"shadelab: error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("shadelab: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # only stdout/stderr get here: every file path has its own message
        _quiet_stdout()
        print(f"shadelab: error: cannot write to standard output: {describe_os_error(exc)}",
              file=sys.stderr)
        return EXIT_USAGE


def _quiet_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    with contextlib.suppress(OSError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
