"""`shadelab lecture`: the command, its output folder, progress and the page's content."""

import re

import pytest

from app.lecture.registry import FIGURES, figure, parse_only
from app.scene.parse import load_scene
from tests.support.lecture import REPO, SCENES, SIZE, gallery_run, shadelab

# These read one gallery run (a subprocess of `shadelab lecture`) or drive a browser or a
# window: out of the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    return gallery_run(tmp_path_factory.getbasetemp())


def test_every_figure_has_a_scene_file_that_loads():
    assert [f.number for f in FIGURES] == list(range(1, len(FIGURES) + 1))
    for f in FIGURES:
        assert f.scene_path().parent == SCENES
        load_scene(f.scene_path())  # raises on a bad scene


def test_progress_names_each_figure_k_of_n(run):
    n = len(FIGURES)
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith("figure ")]
    assert [re.match(r"figure (\d+) of (\d+):", ln).groups() for ln in lines] == \
        [(str(k), str(n)) for k in range(1, n + 1)]
    assert run.stdout.strip().endswith("index.html")


def test_every_panel_is_written_at_the_size_asked(run):
    for f in FIGURES:
        files = run.figure(f.number)["files"]
        assert files and all(name.startswith(f.stem + "-") for name in files)
        for name in files:
            h, w, _ = run.png(name).shape  # renders at the size, plots and diagrams wider
            assert h == SIZE[1] and w in (SIZE[0], 3 * SIZE[0] // 2, 2 * SIZE[0]), name


def test_the_page_names_the_machine_and_holds_every_caption_and_number(run):
    html = (run.out / "index.html").read_text()
    machine = run.numbers["machine"]
    assert machine["gl_renderer"] and machine["gl_renderer"] in html
    assert machine["cpu"] != "unknown CPU" and machine["cpu"] in html
    from html import escape
    for f in FIGURES:
        entry = run.figure(f.number)
        assert escape(entry["caption"]) in html
        for label, value in entry["numbers"]:
            assert escape(label) in html and escape(value) in html
        for name in entry["files"]:
            assert f'data-file="{name}"' in html and (run.out / name).is_file()  # embedded, and beside
        assert entry["slide"] and f"“{escape(entry['slide'])}”" in html
    assert "http://" not in html and "https://" not in html  # no network
    sources = re.findall(r'\bsrc="([^"]*)"', html)
    assert sources and all(s.startswith("data:image/png;base64,") for s in sources)
    assert "<link" not in html and "fetch(" not in html and "XMLHttpRequest" not in html
    assert html.count('<canvas ') == len(FIGURES)


@pytest.mark.slow
def test_an_existing_folder_is_never_overwritten_without_force(tmp_path):
    out = tmp_path / "g"
    out.mkdir()
    index = out / "index.html"
    index.write_text("mine")
    r = shadelab("lecture", "--out", str(out), "--size", "64x64", "--only", "1", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip() == f"shadelab: error: {index}: already exists (use --force to overwrite)"
    assert index.read_text() == "mine" and sorted(p.name for p in out.iterdir()) == ["index.html"]
    r = shadelab("lecture", "--out", str(out), "--size", "64x64", "--only", "1", "--force",
                 cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "figure 1 of 1:" in r.stdout and index.read_text() != "mine"
    r = shadelab("lecture", "--out", str(out), "--size", "64x64", "--only", "1", cwd=tmp_path)
    assert r.returncode == 2 and "already exists" in r.stderr  # its own PNGs are protected too


@pytest.mark.parametrize("args, message", [
    (["--only", "1,x"], "--only: 'x' is not a figure number"),
    (["--only", "99"], f"no lecture figure 99 (there are 1 to {len(FIGURES)})"),
])
def test_bad_arguments_are_one_line_errors(tmp_path, args, message):
    r = shadelab("lecture", "--out", str(tmp_path / "g"), *args, cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and message in r.stderr
    assert not (tmp_path / "g").exists()


@pytest.mark.slow
def test_view_lecture_resolves_to_the_figure_scene(tmp_path):
    r = shadelab("view", "--lecture", "99", cwd=tmp_path)
    assert r.returncode == 2 and "no lecture figure 99" in r.stderr
    r = shadelab("view", str(REPO / "assets/scenes/default.toml"), "--lecture", "1", cwd=tmp_path)
    assert r.returncode == 2 and "not both" in r.stderr
    assert figure(2).scene_path().name == "02-attenuation.toml"
    assert [f.number for f in parse_only("3, 1,3")] == [1, 3]
