"""Comments and docstrings name real things: every dotted `app.…` name resolves, every
repository path they cite exists, and the renderer's public surface stays small."""

import ast
import importlib
import inspect
import io
import re
import tokenize
from pathlib import Path

import pytest

from app.render.renderer import Renderer

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted((ROOT / "app").rglob("*.py")) + sorted((ROOT / "tests").rglob("*.py"))
SHADERS = sorted(p for p in (ROOT / "shaders").rglob("*") if p.is_file())
DOTTED = re.compile(r"\bapp(?:\.[A-Za-z_][A-Za-z_0-9]*)+")
PATH = re.compile(r"\b((?:app|tests|shaders|docs|assets)/[A-Za-z0-9_./-]+"
                  r"\.(?:py|glsl|vert|frag|geom|md|toml))")
PLACEHOLDERS = {"assets/scenes/lecture/NN-slug.toml"}  # a pattern, named as one


def prose(source: str) -> str:
    """The comments and docstrings of a Python source."""
    parts = [t.string for t in tokenize.generate_tokens(io.StringIO(source).readline)
             if t.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Module | ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            doc = ast.get_docstring(node, clean=False)
            parts += [doc] if doc else []
    return "\n".join(parts)


def resolves(name: str) -> bool:
    """Whether `a.b.c` is a module, or attributes of the longest module prefix."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_resolves_tells_a_stale_name():
    assert resolves("app.scene.frame.prepare_frame") and resolves("app.render")
    assert not resolves("app.frame.prepare_frame") and not resolves("app.scene.frame.nothing")


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_dotted_app_name_in_comments_and_docstrings_resolves(path):
    stale = sorted({m.group(0) for m in DOTTED.finditer(prose(path.read_text()))
                    if not resolves(m.group(0))})
    assert not stale, f"{path.relative_to(ROOT)} names {stale}"


@pytest.mark.parametrize("path", SOURCES + SHADERS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_repository_path_cited_exists(path):
    missing = sorted({m.group(1) for m in PATH.finditer(path.read_text())
                      if m.group(1) not in PLACEHOLDERS and not (ROOT / m.group(1)).exists()})
    assert not missing, f"{path.relative_to(ROOT)} cites {missing}"


def test_no_public_renderer_method_takes_more_than_four_parameters():
    for name, member in inspect.getmembers(Renderer, inspect.isfunction):
        if name.startswith("_") and name != "__init__":
            continue
        params = [p for p in inspect.signature(member).parameters if p != "self"]
        assert len(params) <= 4, f"Renderer.{name}{inspect.signature(member)}"


def test_the_renderer_has_one_entry_point_to_draw_and_one_to_render():
    public = {n for n, _ in inspect.getmembers(Renderer, inspect.isfunction) if not n.startswith("_")}
    assert public == {"load", "draw", "render", "keys", "frame", "world_points", "world_bounds",
                      "max_size", "release"}, public
