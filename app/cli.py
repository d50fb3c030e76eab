"""The `shadelab` command: render, info, view, init, bench, lecture, export.

User errors (bad scene, bad mesh, missing backend) print one line and exit 2.
"""

from __future__ import annotations

from app.signals import INTERRUPTED, install_signal_exit

# First, before the imports below (numpy alone is ~0.2 s): Ctrl-C or SIGTERM during them is
# then one line and 130 / 143, not a traceback, nor swallowed by an import guard.
install_signal_exit()

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from app import __version__
from app.argparsing import ArgumentParser, memory_option, size_arg
from app.errors import SceneError, ShadelabError, one_line, print_notes, print_warnings
from app.files import describe_os_error
from app.scene.contract import MODES, UP_AXES
from app.stdio import quiet, reserve_standard_fds, say_path, say_to_stderr

if TYPE_CHECKING:
    from app.outputs import OutputGroup
    from app.render.renderer import Renderer

EXIT_USAGE = 2
SCENE_HELP = ("scene TOML, or a mesh file (OBJ, PLY, STL, OFF, glTF/GLB) in a default scene "
              "(default: the bundled scene)")


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="shadelab", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"shadelab {__version__}")
    sub = parser.add_subparsers(dest="command")

    render = sub.add_parser("render", help="render a scene or a mesh headless to PNG or JPEG")
    render.add_argument("scene", nargs="?", help=SCENE_HELP)
    render.add_argument("--mode", choices=[*MODES, "all", "auto"],
                        help="shading mode (default: scene's); auto: per object, the cheapest mode and "
                             "level of detail within --budget, or the most accurate within --frame-budget")
    render.add_argument("--budget", type=float, help="with --mode auto: mean ꟻLIP per object (default 0.05)")
    render.add_argument("--local-budget", type=float, metavar="F",
                        help="with --mode auto: each object's worst 16x16 tile, its mean ꟻLIP above "
                             "Phong at full detail's there (default 0.1)")
    render.add_argument("--no-cache", action="store_true",
                        help="with --mode auto: decide afresh instead of reusing a cached decision")
    render.add_argument("--frame-budget", type=float, metavar="MS",
                        help="with --mode auto: the most accurate choice whose frame fits MS")
    render.add_argument("--verify", action="store_true",
                        help="with --mode auto: measure the final image's error into the sidecar")
    render.add_argument("--size", type=size_arg, help="WxH in pixels (default: scene's)")
    render.add_argument("--out", type=Path,
                        help="output PNG or JPEG, by its suffix (default: SCENE-MODE.png here, never "
                             "replacing a file)")
    render.add_argument("--separate", action="store_true",
                        help="with --mode all: one file per mode instead of a labelled strip")
    render.add_argument("--force", action="store_true", help="with --out: replace an existing file")
    render.add_argument("--shaders", choices=["specialised", "uber"], default="specialised",
                        help="programs generated from the scene's structure (default), or one "
                             "uber program per mode driven by uniforms")
    render.add_argument("--dump-shaders", type=Path, metavar="DIR",
                        help="write the final GLSL of each program used, with its cache key, to DIR")
    _up_option(render)
    memory_option(render, "a scene")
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
    memory_option(lecture, "one figure")
    _backend_option(lecture)

    export = sub.add_parser("export", help="write a scene's live WebGL2 view as one HTML file")
    export.add_argument("scene", help=SCENE_HELP.replace(" (default: the bundled scene)", ""))
    export.add_argument("--html", type=Path, required=True, metavar="OUT.html",
                        help="the page to write: self-contained, flat/Gouraud/Phong and their numbers")
    export.add_argument("--size", type=size_arg, help="canvas WxH (default: the scene's)")
    export.add_argument("--force", action="store_true", help="overwrite OUT.html")
    _up_option(export)
    _backend_option(export)
    return parser


def _backend_option(p: argparse.ArgumentParser) -> None:
    from app.platforms.headless import BACKENDS

    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="headless OpenGL backend; auto (the default) tries EGL, then OSMesa")


def _up_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--up", choices=UP_AXES,
                   help="the mesh's up axis, turned to point up in the picture (default: the "
                        "format's convention: z for STL, y for glTF, OBJ, PLY and OFF)")


def cmd_render(args: argparse.Namespace) -> int:
    from app.api import default_scene_path, render_modes
    from app.images import image_format, image_writer, labelled_strip
    from app.outputs import claim_outputs
    from app.scene.budget import check_images
    from app.scene.parse import load_scene_or_mesh

    scene_path = Path(args.scene) if args.scene else default_scene_path()
    kept = len(MODES) if args.mode == "all" else 1  # images held at once (a scene's mode is one)
    strip = kept > 1 and not args.separate
    scene = load_scene_or_mesh(scene_path, args.up, args.size, args.max_memory, kept, strip)
    mode = args.mode or scene.render.mode
    _refuse_ignored(args, mode)
    if mode == "auto" or any(v not in (None, False) for v in (
            args.budget, args.local_budget, args.frame_budget, args.verify, args.no_cache)):
        return _render_auto(args, scene, scene_path)
    modes = MODES if mode == "all" else (mode,)
    check_images(scene, args.size, args.max_memory, len(modes), strip)  # all it keeps, before the work
    names = _output_names(args, scene_path.stem, modes, strip)
    for path in names:  # refuse a bad name before the work, not after
        image_format(path)
    folders = [args.dump_shaders] if args.dump_shaders else []
    dumped: list[Path] = []
    with claim_outputs(names, overwrite=args.force, free_name=args.out is None,
                       folders=folders) as group:
        targets = group.paths  # the free `-N` names, claimed before the work
        images = render_modes(scene, modes, args.size, args.backend, shaders=args.shaders,
                              after=_dumper(group, args.dump_shaders, dumped),
                              max_memory=args.max_memory, notes=print_notes,
                              warnings=print_warnings)
        shown = [labelled_strip(images)] if strip else [images[m] for m in modes]
        for path, image in zip(targets, shown, strict=True):
            group.write(path, image_writer(image, path))
    for path in [*targets, *dumped]:
        say_path(path)
    return 0


def _refuse_ignored(args: argparse.Namespace, mode: str) -> None:
    """An option this combination would accept and ignore is refused, naming it."""
    not_auto = "goes with --mode flat, gouraud, phong or all (auto draws its own choice)"
    for given, what in [(args.separate and mode != "all", f"--separate goes with --mode all, not {mode}"),
                        (args.dump_shaders is not None and mode == "auto", f"--dump-shaders {not_auto}"),
                        (args.shaders == "uber" and mode == "auto", f"--shaders uber {not_auto}"),
                        (args.force and args.out is None, "--force replaces the file --out names; "
                         "default names never replace one (they take a free -N)")]:
        if given:
            raise ShadelabError(what)


def _dumper(group: OutputGroup, folder: Path | None,
            dumped: list[Path]) -> Callable[[Renderer], None] | None:
    """With --dump-shaders, what puts each program's GLSL into the output group, once the
    modes are drawn (the names come from the programs used)."""
    if folder is None:
        return None

    def dump(renderer: Renderer) -> None:
        for path, text in renderer.programs.dump_files(folder).items():
            group.add(path)
            group.write_bytes(path, text.encode("utf-8"))
            dumped.append(path)
    return dump


def _render_auto(args: argparse.Namespace, scene, scene_path: Path) -> int:
    """--mode auto: the image and a JSON sidecar beside it (same name, .json)."""
    import json

    from app.adaptive.choose import check_budget, check_frame_budget, check_local_budget
    from app.adaptive.render_auto import render_auto, summary_lines
    from app.api import headless_context
    from app.images import image_format, image_writer
    from app.outputs import claim_outputs
    from app.scene.object_mesh import scene_notes

    if args.mode != "auto":
        raise ShadelabError(f"--budget, --local-budget, --frame-budget, --verify and --no-cache go "
                            f"with --mode auto (not --mode {args.mode})")
    if args.frame_budget is not None and (args.budget is not None or args.local_budget is not None):
        raise ShadelabError("give one budget: --budget and --local-budget (error) or --frame-budget "
                            "(ms), not both")
    if args.budget is not None:  # refused before any GL work
        check_budget(args.budget)
    if args.local_budget is not None:
        check_local_budget(args.local_budget)
    if args.frame_budget is not None:
        check_frame_budget(args.frame_budget)
    path = args.out or Path(f"{scene_path.stem}-auto.png")
    image_format(path)
    with claim_outputs([path, path.with_suffix(".json")], overwrite=args.force,
                       free_name=args.out is None) as group:
        print_notes(scene_notes(scene))  # the meshes' too: the levels of detail read them anyway
        with headless_context(args.backend) as headless:
            auto = render_auto(headless.ctx, scene, tuple(args.size or scene.render.size),
                               args.budget, args.frame_budget, args.verify, args.local_budget,
                               use_cache=not args.no_cache)
        image, sidecar = auto.image, auto.sidecar
        text = json.dumps(sidecar, indent=1, allow_nan=False, default=float) + "\n"
        path, sidecar_path = group.paths
        group.write(path, image_writer(image, path))
        group.write_bytes(sidecar_path, text.encode())
    say_path(path)
    say_path(sidecar_path)
    print("\n".join(summary_lines(sidecar)))
    print_warnings(sidecar["warnings"])  # a blank picture: why (app/scene/visibility.py)
    budget = sidecar["budget"]
    if budget["kind"] == "frame" and sidecar["measured_frame_ms"] > budget["ms"]:
        print_warnings([f"the frame measured {sidecar['measured_frame_ms']:.2f} ms, over "
                        f"--frame-budget {budget['ms']:g} (predicted "
                        f"{sidecar['predicted_frame_ms']:.2f} ms from each object's cost line)"])
    missed = [f"object[{o['object']}] ({Path(o['mesh']).name})" for o in sidecar["objects"]
              if not o["within_budget"]]
    if missed:
        print_warnings([f"no choice meets the budget for {', '.join(missed)}; drawn with "
                        "the most accurate choice (see the sidecar)"])
    return 0


def _output_names(args: argparse.Namespace, stem: str, modes: tuple[str, ...],
                  strip: bool) -> list[Path]:
    """The files to write: one strip or one per mode; default names (without --out) get
    one shared free `-N` suffix when the group is claimed."""
    if strip:
        return [args.out or Path(f"{stem}-all.png")]
    if args.out is None:
        return [Path(f"{stem}-{m}.png") for m in modes]
    if len(modes) == 1:
        return [args.out]
    return [args.out.with_name(f"{args.out.stem}-{m}{args.out.suffix or '.png'}") for m in modes]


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
    from app.outputs import claim_outputs
    from app.scene.from_mesh import scene_toml

    out = args.out or Path("scene.toml")
    with claim_outputs([out], free_name=args.out is None,
                       exists="already exists; init never replaces a file") as group:
        out = group.paths[0]
        group.write_bytes(out, scene_toml(args.mesh, out, args.up).encode("utf-8"))
    say_path(out)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from app.bench import main as bench_main

    return bench_main(args.args)


def cmd_lecture(args: argparse.Namespace) -> int:
    from app.lecture.command import run_lecture
    from app.lecture.registry import parse_only

    figures = parse_only(args.only) if args.only is not None else None  # "" is refused
    say_path(run_lecture(args.out, args.size, args.force, figures, args.backend, args.max_memory))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from app.lecture.command import run_export

    say_path(run_export(Path(args.scene), args.html, args.size, args.force, args.up, args.backend))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `shadelab` console script and `python -m app`."""
    closed = reserve_standard_fds()
    if 1 in closed:  # `>&-`: the names of what was written could not be said
        return _fail("standard output is closed (nothing was done)")
    install_signal_exit()
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:  # plain `shadelab`: the viewer, or headless without a display
            if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
                args = build_parser().parse_args(["view"])
            else:
                print("shadelab: no display found; rendering the default scene headless instead",
                      file=sys.stderr)
                args = build_parser().parse_args(["render", "--mode", "all"])
        handler = {"render": cmd_render, "info": cmd_info, "view": cmd_view, "init": cmd_init,
                   "bench": cmd_bench, "lecture": cmd_lecture, "export": cmd_export}
        status = handler[args.command](args)
        sys.stdout.flush()  # a full or closed stdout fails here, inside the handler below
        return status
    except (ShadelabError, SceneError) as exc:
        return _fail(one_line(str(exc)))
    except KeyboardInterrupt:
        say_to_stderr(INTERRUPTED)
        return 130
    except OSError as exc:  # only stdout/stderr get here: every file path has its own message
        quiet(1)
        return _fail(f"cannot write to standard output: {describe_os_error(exc)}")


def _fail(message: str) -> int:
    say_to_stderr(f"shadelab: error: {message}")
    return EXIT_USAGE
