"""User-facing errors: the CLI prints them as one line and exits with code 2."""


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
