"""index.html: one self-contained page, the PNGs beside it, no server, no network, no framework.

The only script marks each image with `data-loaded="naturalWidth"` once the
page has loaded, so a headless browser's DOM dump shows which images decoded.
"""

from dataclasses import dataclass
from html import escape

from app.lecture.result import Result

STYLE = """
body { font-family: sans-serif; max-width: 1400px; margin: 1em auto; padding: 0 1em; color: #222; }
.figure { margin: 2em 0; border-top: 1px solid #ccc; padding-top: 1em; }
.panels { display: flex; flex-wrap: wrap; gap: 8px; }
.panel { margin: 0; }
.panel img { display: block; max-width: 100%; }
.panel figcaption { font-size: 0.9em; }
.wrong figcaption { color: #b00; font-weight: bold; }
.wrong img { outline: 3px solid #b00; }
table { border-collapse: collapse; margin-top: 0.5em; }
td { border: 1px solid #ddd; padding: 2px 8px; }
.machine { background: #f4f4f4; padding: 0.5em 1em; }
"""

SCRIPT = """
window.addEventListener('load', function () {
  document.querySelectorAll('img').forEach(function (img) {
    img.setAttribute('data-loaded', String(img.naturalWidth));
  });
  document.body.setAttribute('data-ready', '1');
});
"""


@dataclass
class PageFigure:
    number: int
    title: str
    result: Result
    files: list[str]  # each panel's PNG, beside index.html


def panel_html(name: str, label: str, wrong: bool) -> str:
    cls = "panel wrong" if wrong else "panel"
    text = f"WRONG: {label}" if wrong and not label.startswith("WRONG") else label
    return (f'<figure class="{cls}"><img src="{escape(name)}" alt="{escape(text)}">'
            f"<figcaption>{escape(text)}</figcaption></figure>")


def figure_html(f: PageFigure) -> str:
    panels = "".join(panel_html(name, p.label, p.wrong)
                     for name, p in zip(f.files, f.result.panels, strict=True))
    rows = "".join(f"<tr><td>{escape(k)}</td><td class=\"number\">{escape(v)}</td></tr>"
                   for k, v in f.result.numbers)
    return (f'<figure id="figure-{f.number}" class="figure"><h2>{f.number}. {escape(f.title)}</h2>'
            f'<div class="panels">{panels}</div>'
            f'<p class="caption">{escape(f.result.caption)}</p>'
            f'<table class="numbers">{rows}</table></figure>')


def page_html(figures: list[PageFigure], machine: dict[str, str], run: dict[str, str]) -> str:
    """The whole page; `machine` and `run` (size, date, seconds, command) head it."""
    facts = {"GL renderer": machine["gl_renderer"], "GL version": machine["gl_version"],
             "CPU": machine["cpu"], **run}
    head = "".join(f"<li>{escape(k)}: <span class=\"fact\">{escape(v)}</span></li>"
                   for k, v in facts.items())
    body = "".join(figure_html(f) for f in figures)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<title>shadelab: the shading lecture, reproduced</title>"
            f"<style>{STYLE}</style><script>{SCRIPT}</script></head><body>"
            "<h1>Shading: applying the lighting, reproduced</h1>"
            "<p>Every claim of the lecture (F. Ganovelli, <i>Shading: applicare il Lighting</i>) "
            "as a scene, a figure and a number measured by shadelab in this run. "
            "Open any scene live with <code>shadelab view --lecture N</code>.</p>"
            f'<div class="machine"><b>Measured on</b><ul>{head}</ul></div>'
            f"{body}</body></html>\n")
