"""Small modules: no module of the package is over 400 lines (issue 23: a module that
grows past that holds more than one concept and is split by concept)."""

from pathlib import Path

import pytest

APP = Path(__file__).resolve().parents[2] / "app"
LIMIT = 400


@pytest.mark.parametrize("path", sorted(APP.rglob("*.py")), ids=lambda p: str(p.relative_to(APP)))
def test_no_module_is_over_400_lines(path):
    lines = len(path.read_text().splitlines())
    assert lines <= LIMIT, f"{path.relative_to(APP.parent)}: {lines} lines"
