"""`shadelab bench`: the trade of speed for accuracy, measured.

    shadelab bench [matrix] [--quick | --full] [--out DIR] ...   mode x faces x shininess x size
    shadelab bench normals [--quick] [--out DIR]        vertex-normal weightings and crease splitting
    shadelab bench peers [--out DIR]                    frame time beside pyrender and PyVista
    shadelab bench overdraw [--out DIR]                 what culling and the depth pre-pass save
    shadelab bench variants ...                         specialised programs and lean buffers
    shadelab bench viewer ...                           the interactive viewer's frame loop
    shadelab bench SCENE.toml [--sizes ...] [--out DIR]  the trade on your scene, per object
    shadelab bench auto [--quick] [--out DIR]           --mode auto against the exhaustive optimum

matplotlib (``pip install -e '.[bench]'``, from a clone) is imported only here,
never by the core package.
"""

from __future__ import annotations

import importlib

# name -> (module, function(argv) -> int); imported only when chosen, so one
# benchmark's optional dependencies never load for another.
COMMANDS = {
    "matrix": ("app.bench.command", "matrix_command"),
    "normals": ("app.bench.normals_bench", "normals_command"),
    "peers": ("app.bench.peers", "peers_command"),
    "overdraw": ("app.bench.overdraw", "overdraw_command"),
    "variants": ("app.bench.variants", "bench_variants"),
    "viewer": ("app.bench.viewer", "bench_viewer"),
    "auto": ("app.bench.auto_bench", "auto_command"),
    "scene": ("app.bench.scene_bench", "scene_command"),  # `bench SCENE`: a path, not a name
}


def _is_scene_path(arg: str) -> bool:
    """`bench SCENE`: a scene TOML or a mesh file, told apart from a benchmark's name."""
    from app.geometry.mesh_io import SUPPORTED_SUFFIXES

    return arg.lower().endswith((".toml", *SUPPORTED_SUFFIXES))


HELP = ("-h", "--help", "help")


def usage() -> str:
    """`shadelab bench --help`: the benchmarks, then the matrix's own options."""
    lines = __doc__.strip().splitlines()
    overview = "\n".join(lines[1:lines.index("", 2)]).strip("\n")
    return (f"usage:\n{overview}\n\n`shadelab bench BENCHMARK --help` gives one benchmark's options; "
            "with none named, `shadelab bench` runs the matrix, whose options follow.\n\n")


def main(argv: list[str] | None = None) -> int:
    """Dispatch `shadelab bench ARGS...` (the matrix when no benchmark is named)."""
    argv = list(argv or [])
    if argv and argv[0] in HELP:
        print(usage(), end="", flush=True)
        argv = ["matrix", "--help"]
    command = argv[0] if argv and not argv[0].startswith("-") else "matrix"
    rest = argv[1:] if argv and argv[0] == command else argv
    if command not in COMMANDS and _is_scene_path(command):
        command, rest = "scene", argv
    if command not in COMMANDS:
        from app.errors import ShadelabError

        raise ShadelabError(f"bench: unknown benchmark {command!r} (expected {', '.join(COMMANDS)})")
    module, function = COMMANDS[command]
    return getattr(importlib.import_module(module), function)(rest)
