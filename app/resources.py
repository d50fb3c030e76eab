"""Where shaders/ and assets/ are: inside the installed wheel, or at the repo top."""

from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    for candidate in (_PKG / name, _PKG.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"shadelab data folder '{name}' not found beside {_PKG}")


def shader_dir() -> Path:
    """The folder holding the GLSL sources."""
    return _find("shaders")


def asset_dir() -> Path:
    """The folder holding bundled scenes and meshes."""
    return _find("assets")


def default_scene_path() -> Path:
    """The bundled scene rendered when no scene is given."""
    return asset_dir() / "scenes" / "default.toml"


def bundled_meshes() -> Path:
    """The public test meshes shipped with shadelab (assets/meshes, SOURCES.md there):
    the lecture, `bench auto` and the tests use them, so nothing outside is needed."""
    return asset_dir() / "meshes"
