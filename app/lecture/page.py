"""index.html: one self-contained page (every image a data URI, no external script, style or
fetch), the PNGs kept beside it for slides, and each figure's live WebGL2 view.

The page's one script is web/live.js (the live views) plus a few lines that mark each
image with `data-loaded="naturalWidth"` once the page has loaded, so a headless
browser's DOM dump shows which images decoded. `export_html` is the same live view
for any scene (`shadelab export`).
"""

import json
from dataclasses import dataclass
from html import escape
from pathlib import Path

from app.lecture.result import Result

WEB = Path(__file__).resolve().parent / "web"

STYLE = """
body { font-family: sans-serif; max-width: 1260px; margin: 1em auto; padding: 0 10px; color: #222; }
nav ol { columns: 2; font-size: 0.95em; }
.figure { margin: 2em 0 0; border-top: 1px solid #ccc; padding-top: 0.5em; }
.figure h2 { margin: 0.2em 0; font-size: 1.25em; }
.slide { color: #555; margin: 0.2em 0; }
.panels { display: flex; flex-wrap: nowrap; gap: 6px; align-items: flex-start; }
.panel { margin: 0; min-width: 0; }
.panel img { display: block; width: 100%; height: auto; image-rendering: pixelated; }
.panel figcaption { font-size: 0.8em; }
.wrong figcaption { color: #b00; font-weight: bold; }
.wrong img { outline: 3px solid #b00; outline-offset: -3px; }
.below { display: flex; gap: 16px; margin-top: 0.6em; align-items: flex-start; }
.text { flex: 1 1 0; min-width: 0; }
.caption { margin: 0 0 0.4em; }
.facts { font-size: 0.9em; margin: 0.2em 0; }
table { border-collapse: collapse; font-size: 0.9em; }
td { border: 1px solid #ddd; padding: 2px 6px; vertical-align: top; }
.machine { background: #f4f4f4; padding: 0.4em 1em; font-size: 0.9em; }
.live { flex: 0 0 auto; display: flex; align-items: flex-start; gap: 8px; background: #f7f7f9; padding: 6px; }
.live .stage { position: relative; line-height: 0; }
.live canvas { display: block; outline: 1px solid #999; cursor: grab; }
.live img.wipe { position: absolute; left: 0; top: 0; pointer-events: none; clip-path: inset(0 100% 0 0); }
.live .controls { font-size: 0.8em; width: 190px; display: flex; flex-direction: column; gap: 3px; }
.live .controls input[type=range] { width: 100%; margin: 0; }
.live button[aria-pressed=true] { background: #335; color: #fff; }
.live .error { color: #b00; display: none; }
.live.failed .error { display: block; }
.live.failed canvas { display: none; }
"""

MARK_IMAGES = """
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
    slide: str           # the lecture slide's own (Italian) title
    result: Result
    files: list[str]     # each panel's PNG, beside index.html
    images: list[str]    # the same PNGs as data URIs, for the page
    live: dict | None = None  # app.lecture.live.live_payload


def script() -> str:
    """The page's one script: the live views and the image marker."""
    return (WEB / "live.js").read_text(encoding="utf-8") + MARK_IMAGES


def _json(data: dict) -> str:
    """JSON safe inside a <script> element."""
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/")


def _slider(name: str, label: str, low: float, high: float, step: float, value: float) -> str:
    return (f'<label>{escape(label)}<input type="range" name="{name}" min="{low:g}" max="{high:g}" '
            f'step="{step:g}" value="{value:g}"></label>')


def live_html(payload: dict) -> str:
    """The live view's canvas, wipe image, controls and embedded data."""
    w, h = payload["size"]
    variants = payload["variants"]
    first = variants[payload["default"]]
    modes = "".join(f'<button type="button" data-mode="{m}">{m} ({m[0]})</button>'
                    for m in ("flat", "gouraud", "phong"))
    controls = [f"<div>{modes}</div>"]
    if payload["shininess"]:
        controls.append(_slider("shininess", "shininess ×2^k", -4, 4, 0.25, 0))
    controls += [_slider("light-yaw", "light: turn about the up axis (°)", -180, 180, 5, 0),
                 _slider("light-pitch", "light: tilt (°)", -80, 80, 5, 0)]
    if len(variants) > 1:
        controls.append(_slider("variant", payload["variant_name"] or "variant", 0, len(variants) - 1,
                                1, payload["default"])
                        + f'<span class="variant-label">{escape(first["label"])}</span>')
    if payload["toggle"]:
        controls.append(f'<label><input type="checkbox" name="wrong"> {escape(payload["toggle"])}'
                        " (Phong)</label>")
    controls += [_slider("wipe", "wipe: float64 reference ←", 0, 100, 1, 0),
                 '<button type="button" name="reset">reset view (r)</button>',
                 '<span class="about"></span>',
                 "<span>drag to orbit; keys f, g, p on the canvas</span>"]
    figure = escape(str(payload["figure"]))
    return (f'<div class="live" data-figure="{figure}">'
            f'<div class="stage"><canvas width="{w}" height="{h}" tabindex="0" data-figure="{figure}" '
            f'style="width:{w}px;height:{h}px" aria-label="live view"></canvas>'
            f'<img class="wipe" width="{w}" height="{h}" alt="float64 reference" '
            f'src="{first["reference"]}"><p class="error">WebGL2 is unavailable: the static panels '
            f'above show this figure.</p></div>'
            f'<div class="controls">{"".join(controls)}</div>'
            f'<script type="application/json">{_json(payload)}</script></div>')


def panel_html(name: str, label: str, wrong: bool, width: int, uri: str) -> str:
    """One panel: its image (`uri`, `width` pixels wide: its share of the row), its label."""
    cls = "panel wrong" if wrong else "panel"
    text = f"WRONG: {label}" if wrong and not label.startswith("WRONG") else label
    return (f'<figure class="{cls}" style="flex: {width} 1 0">'
            f'<img src="{uri}" data-file="{escape(name)}" alt="{escape(text)}">'
            f"<figcaption>{escape(text)}</figcaption></figure>")


def figure_html(f: PageFigure) -> str:
    r = f.result
    panels = "".join(panel_html(name, p.label, p.wrong, p.image.shape[1], uri)
                     for name, p, uri in zip(f.files, r.panels, f.images, strict=True))
    rows = "".join(f"<tr><td>{escape(k)}</td><td class=\"number\">{escape(v)}</td></tr>"
                   for k, v in r.numbers)
    facts = "".join(f'<p class="facts"><b>{k}:</b> {escape(v)}</p>'
                    for k, v in (("Reference", r.reference), ("The number measures", r.measures),
                                ("Pictures", r.sampling)) if v)
    live = live_html(f.live) if f.live else ""
    return (f'<section id="figure-{f.number}" class="figure"><h2>{f.number}. {escape(f.title)}</h2>'
            f'<p class="slide">Slide: “{escape(f.slide)}”</p>'
            f'<div class="panels">{panels}</div><div class="below">{live}'
            f'<div class="text"><p class="caption">{escape(r.caption)}</p>{facts}'
            f'<table class="numbers">{rows}</table></div></div></section>')


def _document(title: str, body: str) -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>{body}"
            f"<script>{script()}</script></body></html>\n")


def page_html(figures: list[PageFigure], machine: dict[str, str], run: dict[str, str]) -> str:
    """The whole page; `machine` and `run` (size, date, seconds, command) head it."""
    facts = {"GL renderer": machine["gl_renderer"], "GL version": machine["gl_version"],
             "CPU": machine["cpu"], **run}
    head = "".join(f"<li>{escape(k)}: <span class=\"fact\">{escape(v)}</span></li>"
                   for k, v in facts.items())
    toc = "".join(f'<li><a href="#figure-{f.number}">{escape(f.title)}</a> — “{escape(f.slide)}”</li>'
                  for f in figures)
    body = "".join(figure_html(f) for f in figures)
    return _document("shadelab: the shading lecture, reproduced",
                     "<h1>Shading: applying the lighting, reproduced</h1>"
                     "<p>Every claim of the lecture (F. Ganovelli, <i>Shading: applicare il Lighting</i>) "
                     "as a scene, a figure and a number measured by shadelab in this run, each with a "
                     "live WebGL2 view running shadelab's own shaders (drag to orbit). Open any scene "
                     "in the desktop viewer with <code>shadelab view --lecture N</code>.</p>"
                     f'<div class="machine"><b>Measured on</b><ul>{head}</ul></div>'
                     f"<nav><b>Contents</b><ol>{toc}</ol></nav>{body}")


def export_html(title: str, payload: dict, rows: list[tuple[str, str]]) -> str:
    """One scene's live view and its numbers per mode (`shadelab export --html`)."""
    table = "".join(f"<tr><td>{escape(k)}</td><td class=\"number\">{escape(v)}</td></tr>" for k, v in rows)
    return _document(f"shadelab: {title}",
                     f"<h1>{escape(title)}</h1><p>flat, Gouraud and Phong of one lighting model, drawn "
                     "by shadelab's own shaders in WebGL2. Drag to orbit.</p>"
                     f'<div class="below">{live_html(payload)}<div class="text">'
                     f'<table class="numbers">{table}</table></div></div>')
