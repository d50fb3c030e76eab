"""`shadelab bench`: the trade of speed for accuracy, measured.

    shadelab bench [--quick | --full] [--out DIR] ...   the mode x faces x shininess x size matrix
    shadelab bench normals [--quick] [--out DIR]        vertex-normal weightings and crease splitting
    shadelab bench peers [--out DIR]                    frame time beside pyrender and PyVista
    shadelab bench viewer ...                           the interactive viewer's frame loop

matplotlib and flip-evaluator (``pip install 'shadelab[bench]'``) are imported
only here, never by the core package.
"""

from __future__ import annotations


def main(argv: list[str] | None = None) -> int:
    """Dispatch `shadelab bench ARGS...`; returns the exit code."""
    argv = list(argv or [])
    command = argv[0] if argv and not argv[0].startswith("-") else "matrix"
    rest = argv[1:] if argv and argv[0] == command else argv
    if command == "viewer":  # the viewer's own benchmark, written with the viewer
        from app.viewer.bench import bench_viewer

        return bench_viewer(rest)
    if command == "normals":
        from app.bench.normals_bench import normals_command

        return normals_command(rest)
    if command == "peers":
        from app.bench.peers import peers_command

        return peers_command(rest)
    if command == "matrix":
        from app.bench.command import matrix_command

        return matrix_command(rest)
    from app.errors import ShadelabError

    raise ShadelabError(f"bench: unknown benchmark {command!r} (expected matrix, normals, peers or viewer)")
