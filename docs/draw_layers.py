"""Draw docs/layers.png, the package's layers, from the list tests/project/test_layers.py enforces.

    .venv/bin/python docs/draw_layers.py

Reading LAYERS from the test (not a copy of it) keeps the picture and the rule the same.
"""

import importlib.util
from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "layers.png"
BOX_H, GAP_Y, GAP_X, PAD = 44, 30, 14, 24
FILL, EDGE, TEXT, ARROW = (232, 240, 252), (60, 90, 150), (20, 20, 30), (120, 120, 120)


def load_layers() -> list[tuple[str, ...]]:
    test = ROOT / "tests" / "project" / "test_layers.py"
    spec = importlib.util.spec_from_file_location("test_layers", test)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.LAYERS


def label(unit: str) -> str:
    """`app.render` -> `app/render/`, `app.api` -> `app/api.py`, `app` -> `app/__init__.py`."""
    if unit == "app":
        return "app/__init__.py"
    path = unit.replace(".", "/")
    return path + "/" if (ROOT / path).is_dir() else path + ".py"


def font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.truetype("DejaVuSansMono.ttf", size)
    except OSError:  # no DejaVu: Pillow's own font, which scales since Pillow 10.1
        return ImageFont.load_default(size)


def draw(layers: list[tuple[str, ...]]) -> Image.Image:
    f, small = font(17), font(14)
    rows = [[label(u) for u in units] for units in reversed(layers)]  # highest layer on top
    widths = [[int(f.getlength(t)) + 28 for t in row] for row in rows]
    width = max(sum(w) + GAP_X * (len(w) - 1) for w in widths) + 2 * PAD + 60
    height = len(rows) * (BOX_H + GAP_Y) - GAP_Y + 2 * PAD + 30
    img = Image.new("RGB", (width, height), "white")
    d = ImageDraw.Draw(img)
    d.text((PAD, 6), "imports go down only (tests/project/test_layers.py); one row = one layer",
           fill=ARROW, font=small)
    for i, (row, ws) in enumerate(zip(rows, widths, strict=True)):
        y = PAD + 24 + i * (BOX_H + GAP_Y)
        x = (width - sum(ws) - GAP_X * (len(ws) - 1)) // 2
        for text, w in zip(row, ws, strict=True):
            d.rounded_rectangle((x, y, x + w, y + BOX_H), 8, fill=FILL, outline=EDGE, width=2)
            d.text((x + w // 2, y + BOX_H // 2), text, fill=TEXT, font=f, anchor="mm")
            x += w + GAP_X
        if i < len(rows) - 1:  # an arrow down to the next layer
            cx, y0, y1 = width // 2, y + BOX_H + 3, y + BOX_H + GAP_Y - 3
            d.line((cx, y0, cx, y1), fill=ARROW, width=2)
            d.polygon(((cx - 6, y1 - 8), (cx + 6, y1 - 8), (cx, y1)), fill=ARROW)
    return img


if __name__ == "__main__":
    draw(load_layers()).save(OUT, optimize=True)
    print(f"wrote {OUT.relative_to(ROOT)}")
