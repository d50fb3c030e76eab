"""index.html in a real browser (headless Chromium, WebGL2 through SwiftShader, driven over the
DevTools protocol): every image decodes, every caption and number is shown, every live view
draws the renderer's image of its figure and every control changes it; without WebGL2 the
static panels stay. A screenshot is kept as a test artefact."""

import json
import os

import numpy as np
import pytest
from PIL import Image

from app.lecture.registry import FIGURES, figure
from app.render.renderer import Renderer
from app.render.request import COVERAGE, DrawRequest
from app.scene.parse import load_scene
from tests.support.browser import Browser, decode
from tests.support.lecture import SIZE, gallery_run

# These read one gallery run (a subprocess of `shadelab lecture`) or drive a browser or a
# window: out of the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

ARTEFACTS_ENV = "SHADELAB_TEST_ARTEFACTS"
CHANGED = 20  # pixels that must differ by more than 2 levels for "the picture changed"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return gallery_run(tmp_path_factory.getbasetemp())


@pytest.fixture(scope="module")
def page(run, tmp_path_factory):
    with Browser(tmp_path_factory.mktemp("chromium"), (1280, 900)) as b:
        b.open((run.out / "index.html").as_uri())
        yield b


def live(number: int) -> str:
    return f'div.live[data-figure="{number}"]'


def state(page: Browser) -> list[dict]:
    return page.evaluate("Array.from(document.querySelectorAll('canvas')).map(function (c) {"
                         " return {figure: c.dataset.figure, drawn: c.dataset.drawn || '',"
                         " error: c.dataset.error || ''}; })")


def renderer_image(gl_ctx, number: int) -> tuple[np.ndarray, np.ndarray]:
    """The renderer's image of figure `number`'s scene file at the gallery's size, and coverage."""
    r = Renderer(gl_ctx)
    try:
        r.load(load_scene(figure(number).scene_path()))
        out = r.render(DrawRequest(None, SIZE, outputs={COVERAGE}))
        return out.color, out.covered
    finally:
        r.release()


def changed(a: np.ndarray, b: np.ndarray, by: int = 2) -> int:
    """Pixels whose colour differs by more than `by` levels."""
    return int((np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > by).sum())


def test_every_image_loads_and_every_caption_and_number_is_shown(run, page):
    images = page.evaluate("Array.from(document.querySelectorAll('img[data-file]')).map(function (i) {"
                           " return [i.dataset.file, i.naturalWidth, i.src.slice(0, 22)]; })")
    files = [name for f in run.numbers["figures"].values() for name in f["files"]]
    assert sorted(name for name, _, _ in images) == sorted(files)
    assert all(width > 0 and src == "data:image/png;base64," for _, width, src in images)
    text = " ".join(page.evaluate("document.body.innerText").split())
    for entry in run.numbers["figures"].values():
        assert " ".join(entry["caption"].split()) in text
        for label, value in entry["numbers"]:
            assert label in text and value in text
        assert f"Slide: “{entry['slide']}”" in text
    assert run.numbers["machine"]["gl_renderer"] in text and run.numbers["machine"]["cpu"] in text


def test_every_live_view_draws_the_renderers_image_of_its_figure(page, gl_ctx):
    views = state(page)
    assert [v["figure"] for v in views] == [str(f.number) for f in FIGURES]
    assert [v for v in views if v["drawn"] != "1" or v["error"]] == []
    for f in FIGURES:
        shown = page.canvas(f'canvas[data-figure="{f.number}"]')
        expected, covered = renderer_image(gl_ctx, f.number)
        close = np.abs(shown.astype(int) - expected.astype(int)).max(axis=-1) <= 2
        assert close[covered].mean() >= 0.99, (f.number, close[covered].mean())
        assert close[~covered].mean() >= 0.99, f.number  # the background too


def _set(page: Browser, selector: str, value) -> None:
    page.evaluate(f"(function () {{ var e = document.querySelector({json.dumps(selector)});"
                  f" e.value = {json.dumps(str(value))};"
                  " e.dispatchEvent(new Event('input', {bubbles: true})); })()")


def _click(page: Browser, selector: str) -> None:
    page.evaluate(f"document.querySelector({json.dumps(selector)}).click()")


def controls_of(page: Browser, number: int) -> list[tuple[str, object, object]]:
    """(selector, changed value, default value) of each slider and switch of a live view."""
    found = page.evaluate(f"Array.from(document.querySelectorAll('{live(number)} input')).map("
                          "function (e) { return [e.name, e.type, e.min, e.max, e.value]; })")
    out = []
    for name, kind, low, high, value in found:
        selector = f'{live(number)} input[name="{name}"]'
        if kind == "checkbox":
            out.append((selector, "click", "click"))
        elif name == "variant":  # the next tessellation, crease angle, setting ...
            out.append((selector, int(value) + 1 if int(value) < int(high) else int(value) - 1, value))
        elif name != "wipe":  # a sixth of the range away: 60° for a light, 2^-1.3 for shininess
            step = (float(low) - float(high)) / 6
            out.append((selector, float(value) + (step if float(value) + step >= float(low) else -step),
                        value))
    return out


@pytest.mark.parametrize("number", [f.number for f in FIGURES])
def test_every_control_of_a_live_view_changes_the_picture(page, number):
    canvas = f'canvas[data-figure="{number}"]'
    before = page.canvas(canvas)
    mode = page.evaluate(f"document.querySelector('{live(number)} button[aria-pressed=\"true\"]')"
                         ".dataset.mode")
    for other in {"flat", "gouraud", "phong"} - {mode}:
        _click(page, f'{live(number)} button[data-mode="{other}"]')
        # any change: on figure 13's flat-sided cube Gouraud and Phong differ by a level or two
        assert changed(page.canvas(canvas), before, by=0) >= CHANGED, (number, other)
    _click(page, f'{live(number)} button[data-mode="{mode}"]')
    assert changed(page.canvas(canvas), before) == 0
    for selector, value, default in controls_of(page, number):
        if value == "click":
            _click(page, selector)
            assert changed(page.canvas(canvas), before) >= CHANGED, selector
            _click(page, selector)
        else:
            _set(page, selector, value)
            assert changed(page.canvas(canvas), before) >= CHANGED, selector
            _set(page, selector, default)
        assert changed(page.canvas(canvas), before) == 0, selector  # back where it was
    page.drag(canvas, 60, 20)
    assert changed(page.canvas(canvas), before) >= CHANGED  # the orbit turned the view
    _click(page, f'{live(number)} button[name="reset"]')
    assert changed(page.canvas(canvas), before) == 0
    h, w = before.shape[:2]
    shown = page.screenshot(canvas)[:h, :w]
    _set(page, f'{live(number)} input[name="wipe"]', 100)
    wiped = page.screenshot(canvas)[:h, :w]
    _set(page, f'{live(number)} input[name="wipe"]', 50)
    half = page.screenshot(canvas)[:h, :w]
    _set(page, f'{live(number)} input[name="wipe"]', 0)
    reference = decode(page.evaluate(f"document.querySelector('{live(number)} img.wipe').src"))
    assert changed(shown, before) == 0  # what is shown is the canvas
    assert changed(wiped, reference) == 0  # the wipe across: the float64 reference instead
    assert changed(half[:, : w // 2 - 1], reference[:, : w // 2 - 1]) == 0
    assert changed(half[:, w // 2 + 1:], before[:, w // 2 + 1:]) == 0


def test_without_webgl2_each_view_says_why_and_the_static_panels_stay(run, tmp_path):
    with Browser(tmp_path / "profile", (1280, 900), flags=("--disable-webgl",)) as b:
        b.open((run.out / "index.html").as_uri())
        views = state(b)
        assert len(views) == len(FIGURES)
        assert all(v["error"] and v["drawn"] != "1" for v in views)
        widths = b.evaluate("Array.from(document.querySelectorAll('img[data-file]'))"
                            ".map(function (i) { return i.naturalWidth; })")
        assert widths and min(widths) > 0


def test_a_screenshot_of_the_page_is_kept(page, tmp_path):
    shot = page.screenshot()
    assert shot.shape[1] == 1280
    assert np.unique(shot.reshape(-1, 3), axis=0).shape[0] > 64  # drawn, not blank
    if os.environ.get(ARTEFACTS_ENV):
        os.makedirs(os.environ[ARTEFACTS_ENV], exist_ok=True)
        Image.fromarray(shot).save(os.path.join(os.environ[ARTEFACTS_ENV], "lecture-index.png"))


def test_a_figures_panels_sit_on_one_row_at_1280_px_and_the_contents_link_every_figure(page):
    tops = page.evaluate("Array.from(document.querySelectorAll('section.figure')).map(function (s) {"
                         " return Array.from(s.querySelectorAll('.panel')).map(function (p) {"
                         " return p.getBoundingClientRect().top; }); })")
    assert len(tops) == len(FIGURES) and all(len(set(t)) == 1 for t in tops)
    right = page.evaluate("Math.max.apply(null, Array.from(document.querySelectorAll('.panel, .live'))"
                          ".map(function (p) { return p.getBoundingClientRect().right; }))")
    assert right <= 1280
    links = page.evaluate("Array.from(document.querySelectorAll('nav a')).map(function (a) {"
                          " return a.getAttribute('href'); })")
    assert links == [f"#figure-{f.number}" for f in FIGURES]
