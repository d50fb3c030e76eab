"""The docs stay a front page plus topic pages whose links resolve and whose code runs."""

import re
from pathlib import Path

import pytest

from tests.support.cli import python

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
PAGES = [README, *sorted((ROOT / "docs").glob("*.md"))]
README_LIMIT = 12 * 1024
# Written by another branch (generated from app/viewer/keymap.py); links to it are
# checked once it exists.
GENERATED_ELSEWHERE = {ROOT / "docs" / "keys.md"}

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)


def anchor(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors_of(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text())
    return {anchor(m) for m in re.findall(r"^#{1,6} +(.+?) *#*$", text, re.M)}


def relative_links(page: Path) -> list[str]:
    text = FENCE.sub("", page.read_text())
    text = re.sub(r"`[^`\n]*`", "", text)  # links quoted as code are examples, not links
    return [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]


def python_blocks(page: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), re.S | re.M)


def test_the_readme_is_a_front_page():
    assert README.stat().st_size <= README_LIMIT, f"README.md is {README.stat().st_size} bytes"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
    broken = []
    for target in relative_links(page):
        path, _, fragment = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if dest in GENERATED_ELSEWHERE and not dest.exists():
            continue
        if not dest.exists():
            broken.append(f"{target}: no such file")
        elif fragment and dest.suffix == ".md" and fragment not in anchors_of(dest):
            broken.append(f"{target}: no heading #{fragment}")
    assert not broken, f"{page.name}: " + "; ".join(broken)


def test_the_anchor_rule_is_githubs():
    assert anchor("Peers: `shadelab bench peers`") == "peers-shadelab-bench-peers"
    assert anchor("The lighting equation, as implemented") == "the-lighting-equation-as-implemented"


def test_the_link_check_finds_a_broken_link(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Top\n[ok](#top) [file](page.md) [gone](missing.md) `[code](x.md)`\n")
    assert relative_links(page) == ["#top", "page.md", "missing.md"]
    assert anchors_of(page) == {"top"}


def test_the_readme_has_python_to_run():
    assert python_blocks(README), "README.md has no ```python block"


@pytest.mark.parametrize("index", range(len(python_blocks(README))))
def test_the_readme_python_runs_as_written(index, tmp_path):
    """Each block in a fresh interpreter, in an empty folder: no reliance on the checkout's cwd."""
    code = python_blocks(README)[index]
    done = python(code, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]


def test_ci_runs_the_readme_test_command():
    """The README's second command (set up and run the suite) is the one `.ci/run` runs."""
    blocks = re.findall(r"^```sh\n(.*?)\n^```", README.read_text(), re.S | re.M)
    assert len(blocks) >= 2, "README.md lost its two commands"
    test_command = blocks[1].strip()
    assert "pytest" in test_command
    assert test_command in (ROOT / ".ci" / "run").read_text().splitlines()
    assert test_command in (ROOT / "docs" / "testing.md").read_text()
