"""User-facing errors: the CLI prints them as one line and exits with code 2. And notes:
what a load did that the user should know (faces dropped, a texture ignored)."""

import sys
from collections.abc import Iterable

MAX_MESSAGE = 400  # characters: a message quoting a 2-million-element array stays one line


def one_line(text: str, limit: int = MAX_MESSAGE) -> str:
    """`text` safe to print as one line: control characters, NUL and undecodable bytes
    escaped (a user's binary never reaches the terminal raw), cut to `limit` characters."""
    safe = "".join(c if c.isprintable() else repr(c)[1:-1] for c in " ".join(text.split("\n")))
    if len(safe) <= limit:
        return safe
    tail = f"... ({len(safe)} chars)"
    return safe[:limit - len(tail)] + tail


def print_notes(notes: Iterable[str], program: str = "shadelab") -> None:
    """The one way load notes reach the terminal: `shadelab: note: ...` on stderr, one line each
    (render, bench; the viewer says `shadelab view:` and shows them on its HUD too)."""
    for note in notes:
        print(f"{program}: note: {one_line(note)}", file=sys.stderr, flush=True)


def print_warnings(warnings: Iterable[str], program: str = "shadelab") -> None:
    """The one way warnings reach the terminal: `shadelab: warning: ...` on stderr, one line
    each (what was done is not what the user is likely to want: nothing visible, a budget
    missed)."""
    for warning in warnings:
        print(f"{program}: warning: {one_line(warning)}", file=sys.stderr, flush=True)


class StructureError(ValueError):
    """What a mesh file says that its bytes contradict (app/geometry/mesh_check.py;
    mesh_io adds the file's name)."""


class ShadelabError(Exception):
    """A problem with the user's input (scene, mesh, option) or environment."""


class SceneError(ShadelabError):
    """A scene file (or one of its keys) is invalid.

    `source` names the file, `key` the dotted key path (e.g. ``light[1].cutoff``).
    """

    def __init__(self, source: str, key: str | None, message: str) -> None:
        self.source, self.key, self.message = source, key, message
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {message}")


class MeshError(ShadelabError):
    """A mesh file cannot be read or holds no usable triangles."""

    def __init__(self, source: str, message: str) -> None:
        self.source, self.message = source, message
        super().__init__(f"{source}: {message}")


class BackendError(ShadelabError):
    """No OpenGL context could be created (says what to install)."""
