"""Hostile option values and combinations: an option is used or refused in one line, never
accepted and ignored; a value the command accepts never ends in a traceback (issue 26).

The refusals come before any GL work, so they run in-process through `cli.main`.
"""

import numpy as np
import pytest

from app.cli import main
from app.lecture.command import MIN_SIZE
from app.lecture.plots import Series, line_plot
from tests.support.cli import shadelab


def refused(capsys, *argv: str) -> str:
    """`shadelab ARGV` in-process: exit 2 and one `shadelab: error:` line, which is returned."""
    assert main(list(argv)) == 2
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 1 and lines[0].startswith("shadelab: error: "), err
    return lines[0]


@pytest.mark.parametrize("extra, words", [
    (["--mode", "flat", "--separate"], ["--separate", "--mode all", "not flat"]),
    (["--separate"], ["--separate", "not phong"]),  # the bundled scene's mode
    (["--mode", "auto", "--dump-shaders", "glsl"], ["--dump-shaders", "auto"]),
    (["--mode", "auto", "--shaders", "uber"], ["--shaders uber", "auto"]),
    (["--force"], ["--force", "--out"]),  # default names never replace a file
])
def test_render_options_that_would_be_ignored_are_refused(tmp_path, monkeypatch, capsys, extra, words):
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, "render", "--size", "16x12", *extra)
    assert all(w in line for w in words), line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("only", ["", ",", " "])
def test_lecture_only_with_no_figure_is_refused_not_all_figures(tmp_path, capsys, only):
    line = refused(capsys, "lecture", "--out", str(tmp_path / "g"), "--only", only)
    assert "--only" in line and "not a figure number" in line
    assert not (tmp_path / "g").exists()


@pytest.mark.parametrize("size", ["1x1", "7x5", "63x64", "64x63"])
def test_lecture_sizes_below_its_smallest_panel_are_refused(tmp_path, capsys, size):
    """1x1 to 7x5 passed --size and ended in a Pillow traceback (a plot's frame inverted)."""
    line = refused(capsys, "lecture", "--out", str(tmp_path / "g"), "--size", size)
    assert f"--size {size}" in line and f"{MIN_SIZE[0]}x{MIN_SIZE[1]}" in line
    assert not (tmp_path / "g").exists()


@pytest.mark.slow
def test_the_lecture_draws_every_figure_at_its_smallest_panel(tmp_path):
    r = shadelab("lecture", "--out", "g", "--size", f"{MIN_SIZE[0]}x{MIN_SIZE[1]}", cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "g" / "index.html").exists()


@pytest.mark.parametrize("size", [(128, 640), (2 * MIN_SIZE[0], MIN_SIZE[1]), (1280, 64)])
def test_a_plot_fits_its_frame_at_any_panel_shape(size):
    """The labels' size followed the height alone: a tall panel (64x640) put the plot's left
    margin right of its right one, and Pillow refused the frame."""
    x = np.linspace(0.0, 1.0, 9)
    image = line_plot([Series("a", x, x * x)], size, "title", "x", "y")
    assert image.shape == (size[1], size[0], 3)
    assert (image != 255).any()  # something drawn
