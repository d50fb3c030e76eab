"""`app/bench` is imported by the bench command only (issue 23): no module outside it
imports it, but `shadelab bench`'s own handler in app/cli.py."""

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[2] / "app"


def bench_imports(tree: ast.AST) -> list[ast.AST]:
    found = []
    for node in ast.walk(tree):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                 [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
        if any(n == "app.bench" or n.startswith("app.bench.") for n in names):
            found.append(node)
    return found


def test_only_the_bench_command_imports_app_bench():
    outside = []
    for path in APP.rglob("*.py"):
        if path.is_relative_to(APP / "bench") or path == APP / "cli.py":
            continue
        if bench_imports(ast.parse(path.read_text())):
            outside.append(str(path.relative_to(APP.parent)))
    assert outside == []
    cli = ast.parse((APP / "cli.py").read_text())
    handlers = [f for f in cli.body if isinstance(f, ast.FunctionDef) and bench_imports(f)]
    assert [f.name for f in handlers] == ["cmd_bench"]
    assert len(bench_imports(cli)) == len(bench_imports(handlers[0]))
