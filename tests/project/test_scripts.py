"""The scripts beside the suite import what they name: the measuring script
docs/results/regenerate.sh runs and the ones that draw or count the docs' figures. None
is run by a test, so a module they import that moves would break them unseen (one did)."""

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = ("tests/oracles/measure_numerics.py", "docs/draw_layers.py", "docs/draw_meshes.py",
           "docs/shoot_viewer.py",
           "docs/trace_walk.py")


@pytest.mark.parametrize("script", SCRIPTS)
def test_a_script_beside_the_suite_imports(script):
    spec = importlib.util.spec_from_file_location(f"script_{Path(script).stem}", REPO / script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # each runs its work under `if __name__ == "__main__"`
    assert module.__doc__, f"{script} says what it is for"
