"""The package's layers: imports go strictly downward, and no module imports itself back.

Every import counts, including those inside functions and under TYPE_CHECKING:
a lazy import is still a dependency (docs/architecture.md has the picture).
"""

import ast
from pathlib import Path

import pytest

APP = Path(__file__).resolve().parents[2] / "app"

# Lowest first. Units in one layer may not import each other.
LAYERS: list[tuple[str, ...]] = [
    ("app", "app.errors", "app.resources", "app.stdio"),
    ("app.files", "app.signals"),
    ("app.output_steps",),
    ("app.outputs",),
    ("app.images", "app.geometry", "app.platforms"),
    ("app.scene",),
    ("app.reference", "app.render"),
    ("app.adaptive",),
    ("app.api", "app.argparsing"),
    ("app.viewer",),
    ("app.bench", "app.lecture"),
    ("app.cli",),
    ("app.__main__",),
]
RANK = {unit: i for i, units in enumerate(LAYERS) for unit in units}


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(source: str, known: set[str]) -> set[str]:
    """The app modules a source imports (`from pkg import submodule` counts as the submodule)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "app"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "app":
            subs = {f"{node.module}.{a.name}" for a in node.names} & known
            names_left = len(subs) < len(node.names)
            found |= subs | ({node.module} if names_left else set())
    return found


def graph_of(sources: dict[str, str]) -> dict[str, set[str]]:
    known = set(sources)
    return {mod: imports_of(text, known) - {mod} for mod, text in sources.items()}


def unit_of(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2])


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import of a higher layer, or of another unit in the same layer."""
    bad = []
    for mod, deps in graph.items():
        for dep in deps:
            a, b = unit_of(mod), unit_of(dep)
            if a != b and b != "app" and RANK[b] >= RANK[a]:
                bad.append(f"{mod} -> {dep}")
    return sorted(bad)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while (w := stack.pop()) != v:
                comp.append(w)
            if comp:
                found.append(sorted([v, *comp]))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def app_sources() -> dict[str, str]:
    return {module_name(p, APP): p.read_text() for p in APP.rglob("*.py")}


def test_every_unit_has_a_layer():
    assert {unit_of(m) for m in app_sources()} <= set(RANK)


def test_imports_only_go_down():
    assert upward_imports(graph_of(app_sources())) == []


def test_no_import_cycles():
    assert cycles(graph_of(app_sources())) == []


@pytest.mark.parametrize("sources, expected_up, expected_cycles", [
    ({"app.geometry.mesh": "from app.render.renderer import Renderer",
      "app.render.renderer": ""}, ["app.geometry.mesh -> app.render.renderer"], []),
    ({"app.render.renderer": "def f():\n    from app.reference.lighting import shade",
      "app.reference.lighting": ""}, ["app.render.renderer -> app.reference.lighting"], []),
    ({"app.viewer.a": "from app.viewer import b", "app.viewer.b": "import app.viewer.a"},
     [], [["app.viewer.a", "app.viewer.b"]]),
    ({"app.viewer.a": "from app.scene.contract import Scene", "app.scene.contract": ""}, [], []),
])
def test_the_checker_finds_upward_imports_and_cycles(sources, expected_up, expected_cycles):
    graph = graph_of(sources)
    assert upward_imports(graph) == expected_up
    assert cycles(graph) == expected_cycles
