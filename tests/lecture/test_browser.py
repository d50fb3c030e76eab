"""index.html in a real browser: headless Chromium loads it from disk, every image decodes,
every caption and number is on the page; a screenshot is kept as a test artefact."""

import os
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from PIL import Image

from tests.support import cli
from tests.support.lecture import gallery_run

# These read one gallery run (a subprocess of `shadelab lecture`) or drive a browser or a
# window: out of the fast developer loop, in CI (docs/testing.md).
pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ARTEFACTS_ENV = "SHADELAB_TEST_ARTEFACTS"

@pytest.fixture(autouse=True)
def _needs_chromium() -> None:
    """A missing browser fails (a skip would pass the requirement unchecked)."""
    if CHROMIUM is None:
        pytest.fail("chromium not installed: apt-get install chromium (.ci/run does)")


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    return gallery_run(tmp_path_factory.getbasetemp())


def chromium(tmp_path, *args: str) -> subprocess.CompletedProcess:
    return cli.run([CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", *args],
                   cwd=tmp_path)


class Dom(HTMLParser):
    """The images (src, data-loaded) and the visible text of a dumped DOM."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[dict] = []
        self.text: list[str] = []
        self.ready = False
        self._skip = 0

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs)
        if tag == "body" and attrs.get("data-ready") == "1":
            self.ready = True
        if tag in ("script", "style"):
            self._skip += 1

    def handle_endtag(self, tag):
        if tag in ("script", "style"):
            self._skip -= 1

    def handle_data(self, data):
        if not self._skip:
            self.text.append(data)


def test_every_image_loads_and_every_caption_and_number_is_shown(run, tmp_path):
    r = chromium(tmp_path, "--dump-dom", (run.out / "index.html").as_uri())
    assert r.returncode == 0, r.stderr[-2000:]
    dom = Dom()
    dom.feed(r.stdout)
    assert dom.ready  # the page's load handler ran
    files = [name for f in run.numbers["figures"].values() for name in f["files"]]
    assert sorted(img["src"] for img in dom.images) == sorted(files)
    not_loaded = [img["src"] for img in dom.images if int(img.get("data-loaded", "0")) <= 0]
    assert not_loaded == []
    text = " ".join(" ".join(dom.text).split())
    for entry in run.numbers["figures"].values():
        assert " ".join(entry["caption"].split()) in text
        for label, value in entry["numbers"]:
            assert label in text and value in text
    assert run.numbers["machine"]["gl_renderer"] in text and run.numbers["machine"]["cpu"] in text


def test_a_screenshot_of_the_page_is_kept(run, tmp_path):
    shot = tmp_path / "lecture-index.png"
    r = chromium(tmp_path, f"--screenshot={shot}", "--window-size=1400,2400",
                 (run.out / "index.html").as_uri())
    assert r.returncode == 0, r.stderr[-2000:]
    image = Image.open(shot)
    assert image.size == (1400, 2400)
    assert np.unique(np.asarray(image.convert("L"))).size > 16  # the page rendered, not blank
    if os.environ.get(ARTEFACTS_ENV):
        target = os.path.join(os.environ[ARTEFACTS_ENV], shot.name)
        os.makedirs(os.environ[ARTEFACTS_ENV], exist_ok=True)
        shutil.copyfile(shot, target)
