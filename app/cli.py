"""The `shadelab` command: render, info, view, init, bench, lecture.

User errors (bad scene, bad mesh, missing backend) print one line and exit 2.
"""

import argparse
import contextlib
import os
import sys
from pathlib import Path

from app import __version__
from app.argparsing import ArgumentParser, memory_arg, size_arg
from app.errors import SceneError, ShadelabError, one_line, print_notes, print_warnings
from app.files import describe_os_error, install_signal_exit
from app.scene.contract import MODES, UP_AXES

EXIT_USAGE = 2
SCENE_HELP = ("scene TOML, or a mesh file (OBJ, PLY, STL, OFF, glTF/GLB) in a default scene "
              "(default: the bundled scene)")


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="shadelab", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"shadelab {__version__}")
    sub = parser.add_subparsers(dest="command")

    render = sub.add_parser("render", help="render a scene or a mesh headless to PNG")
    render.add_argument("scene", nargs="?", help=SCENE_HELP)
    render.add_argument("--mode", choices=[*MODES, "all", "auto"],
                        help="shading mode (default: scene's); auto: per object, the cheapest mode and "
                             "level of detail within --budget, or the most accurate within --frame-budget")
    render.add_argument("--budget", type=float, help="with --mode auto: mean ꟻLIP per object (default 0.05)")
    render.add_argument("--frame-budget", type=float, metavar="MS",
                        help="with --mode auto: the most accurate choice whose frame fits MS")
    render.add_argument("--verify", action="store_true",
                        help="with --mode auto: measure the final image's error into the sidecar")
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
    _up_option(render)
    render.add_argument("--max-memory", type=memory_arg, metavar="SIZE",
                        help="memory a scene may need, e.g. 8G (default: half the available memory)")
    _backend_option(render)

    info = sub.add_parser("info", help="print the OpenGL backend, renderer and versions")
    _backend_option(info)

    view = sub.add_parser("view", help="open the interactive viewer")
    view.add_argument("scene", nargs="?", help=SCENE_HELP)
    from app.viewer.options import add_view_arguments  # cheap: no GLFW import

    add_view_arguments(view)
    view.add_argument("--lecture", type=int, metavar="N",
                      help="open the scene of lecture figure N (shadelab lecture)")

    init = sub.add_parser("init", help="write a commented scene file to start editing from")
    init.add_argument("mesh", nargs="?", type=Path,
                      help="mesh file to frame and light (default: a copy of the bundled scene, "
                           "assets/scenes/default.toml)")
    init.add_argument("--out", type=Path,
                      help="scene file to write (default: scene.toml here, or the first free "
                           "scene-N.toml); an existing file is never replaced")
    _up_option(init)

    # Everything after `bench`, options and --help included, is app.bench's to parse: with
    # "-" not a prefix char here, "--quick" or "-h" first is a plain string REMAINDER takes.
    bench = sub.add_parser("bench", help="measure speed and accuracy (shadelab bench --help)",
                           add_help=False, prefix_chars="\0")
    bench.add_argument("args", nargs=argparse.REMAINDER)

    lecture = sub.add_parser("lecture", help="render the lecture's figures, numbers and index.html")
    lecture.add_argument("--out", type=Path, required=True, metavar="DIR",
                         help="folder for the PNGs, numbers.json and index.html")
    lecture.add_argument("--size", type=size_arg, help="panel size WxH (default: 320x240)")
    lecture.add_argument("--force", action="store_true", help="overwrite DIR's existing files")
    lecture.add_argument("--only", metavar="N,...", help="only these figures, e.g. 1,3,5")
    _backend_option(lecture)
    return parser


def _backend_option(p: argparse.ArgumentParser) -> None:
    from app.platforms.headless import BACKENDS

    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="headless OpenGL backend; auto (the default) tries EGL, then OSMesa")


def _up_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--up", choices=UP_AXES,
                   help="the mesh's up axis, turned to point up in the picture (default: y; "
                        "e.g. z for CAD and Blender exports)")


def cmd_render(args: argparse.Namespace) -> int:
    from app.api import default_scene_path, render_modes
    from app.images import image_format, write_image, write_new_image
    from app.scene.parse import load_scene_or_mesh

    scene_path = Path(args.scene) if args.scene else default_scene_path()
    scene = load_scene_or_mesh(scene_path, args.up, args.size)
    mode = args.mode or scene.render.mode
    if mode == "auto" or args.budget is not None or args.frame_budget is not None or args.verify:
        return _render_auto(args, scene, scene_path)
    modes = MODES if mode == "all" else (mode,)
    if args.out is not None:  # refuse a bad name before the work, not after
        image_format(args.out)
    dumped: list[Path] = []

    def dump(renderer) -> None:  # before any PNG is written, so a refused dump writes nothing
        dumped.extend(renderer.programs.dump(args.dump_shaders, overwrite=args.force))

    images = render_modes(scene, modes, args.size, args.backend, shaders=args.shaders,
                          after=dump if args.dump_shaders else None, max_memory=args.max_memory,
                          notes=print_notes, warnings=print_warnings)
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


def _render_auto(args: argparse.Namespace, scene, scene_path: Path) -> int:
    """--mode auto: the image and a JSON sidecar beside it (same name, .json)."""
    import json

    from app.adaptive.choose import check_budget, check_frame_budget
    from app.api import headless_context
    from app.bench.auto import render_auto
    from app.files import write_atomic
    from app.images import image_format, write_image
    from app.scene.object_mesh import scene_notes

    if args.mode != "auto":
        raise ShadelabError(f"--budget, --frame-budget and --verify go with --mode auto "
                            f"(not --mode {args.mode})")
    if args.budget is not None and args.frame_budget is not None:
        raise ShadelabError("give one budget: --budget (error) or --frame-budget (ms), not both")
    if args.budget is not None:  # refused before any GL work
        check_budget(args.budget)
    if args.frame_budget is not None:
        check_frame_budget(args.frame_budget)
    path = args.out or _free_pair(Path(f"{scene_path.stem}-auto.png"))
    image_format(path)
    sidecar_path = path.with_suffix(".json")
    for target in (path, sidecar_path):
        if os.path.lexists(target) and not args.force:
            raise ShadelabError(f"{target}: already exists (use --force to overwrite)")
    print_notes(scene_notes(scene))  # the meshes' too: the levels of detail read them anyway
    with headless_context(args.backend) as headless:
        image, sidecar = render_auto(headless.ctx, scene, tuple(args.size or scene.render.size),
                                     args.budget, args.frame_budget, args.verify)
    text = json.dumps(sidecar, indent=1, allow_nan=False, default=float) + "\n"
    print(write_image(image, path, args.force))
    print(write_atomic(sidecar_path, lambda f: f.write(text.encode()), args.force))
    for o in sidecar["objects"]:
        measured = f", measured {o['measured_error']:.4f}" if "measured_error" in o else ""
        print(f"object[{o['object']}] {Path(o['mesh']).name}: {o['mode']}, {o['lod']} "
              f"({o['faces']} faces), predicted ꟻLIP {o['predicted_error']:.4f}{measured}, "
              f"{o['predicted_ms']:.2f} ms alone")
    print(f"frame: {sidecar['measured_frame_ms']:.2f} ms measured, decision "
          f"{sidecar['decision_ms']['total']:.0f} ms")
    budget = sidecar["budget"]
    if budget["kind"] == "frame" and sidecar["measured_frame_ms"] > budget["ms"]:
        print(f"shadelab: warning: the frame measured {sidecar['measured_frame_ms']:.2f} ms, over "
              f"--frame-budget {budget['ms']:g} (predicted {sidecar['predicted_frame_ms']:.2f} ms "
              f"from each object's cost line)", file=sys.stderr)
    missed = [f"object[{o['object']}] ({Path(o['mesh']).name})" for o in sidecar["objects"]
              if not o["within_budget"]]
    if missed:
        print(f"shadelab: warning: no choice meets the budget for {', '.join(missed)}; drawn with "
              "the most accurate choice (see the sidecar)", file=sys.stderr)
    return 0


def _free_pair(path: Path) -> Path:
    """The first of path, path-1, ... free together with its .json sidecar."""
    for n in range(10_000):
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}") if n else path
        if not (os.path.lexists(candidate) or os.path.lexists(candidate.with_suffix(".json"))):
            return candidate
    raise ShadelabError(f"{path}: no free output name")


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
    from app.platforms.headless import create_context
    from app.platforms.info import gl_info

    with create_context(args.backend) as headless:
        print(f"backend: {headless.backend}")
        for key, value in gl_info(headless.ctx).items():
            print(f"{key}: {value}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from app.viewer import run_viewer
    from app.viewer.options import options_from_args

    scene = args.scene
    if args.lecture is not None:
        from app.lecture.registry import figure

        if scene is not None:
            raise ShadelabError(f"give a scene ({scene}) or --lecture {args.lecture}, not both")
        scene = str(figure(args.lecture).scene_path())
    return run_viewer(scene, options_from_args(args))


def cmd_init(args: argparse.Namespace) -> int:
    from app.files import write_atomic, write_new
    from app.scene.from_mesh import scene_toml

    out = args.out or Path("scene.toml")
    text = scene_toml(args.mesh, out, args.up or "y").encode()
    if args.out is None:
        written = write_new(out, lambda f: f.write(text))
    else:
        try:
            written = write_atomic(out, lambda f: f.write(text))
        except ShadelabError as exc:  # init has no --force: say so without suggesting one
            raise ShadelabError(str(exc).replace(" (use --force to overwrite)",
                                                 "; init never replaces a file")) from None
    print(written)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from app.bench import main as bench_main

    return bench_main(args.args)


def cmd_lecture(args: argparse.Namespace) -> int:
    from app.lecture.command import run_lecture
    from app.lecture.registry import parse_only

    figures = parse_only(args.only) if args.only else None
    print(run_lecture(args.out, args.size, args.force, figures, args.backend))
    return 0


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
    handler = {"render": cmd_render, "info": cmd_info, "view": cmd_view, "init": cmd_init,
               "bench": cmd_bench, "lecture": cmd_lecture}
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
