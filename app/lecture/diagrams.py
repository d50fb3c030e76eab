"""Explanatory diagrams drawn with Pillow: a triangle's normal, a circle's normals under a
perspective projection, an interleaved vertex buffer. Each is geometry computed here in
float64 and drawn, not a render; the figure that shows one says so."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

INK, GREEN, RED, BLUE, GREY = (40, 40, 40), (30, 150, 60), (200, 40, 40), (50, 90, 200), (150, 150, 150)


def _font(size: int) -> ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


def _arrow(draw: ImageDraw.ImageDraw, a, b, colour, width: int = 2) -> None:
    a, b = np.asarray(a, float), np.asarray(b, float)
    draw.line([tuple(a), tuple(b)], fill=colour, width=width)
    d = b - a
    n = np.linalg.norm(d)
    if n < 1e-9:
        return
    d /= n
    side = np.array([-d[1], d[0]])
    head = max(6.0, 3.0 * width)
    draw.polygon([tuple(b), tuple(b - head * d + 0.5 * head * side), tuple(b - head * d - 0.5 * head * side)],
                 fill=colour)


def triangle_normal(size: tuple[int, int]) -> np.ndarray:
    """v0, v1, v2 of one triangle in an oblique view, its edges e1 = v1 − v0 and e2 = v2 − v0,
    N = e1 × e2 standing on it, and the counter-clockwise winding that makes N point out."""
    w, h = size
    img = Image.new("RGB", (w, h), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    fs = max(10, h // 14)
    v = np.array([[0.0, 0.0, 0.0], [1.6, 0.0, 0.2], [0.5, 0.0, -1.1]])  # in the plane y = 0
    e1, e2 = v[1] - v[0], v[2] - v[0]
    n = np.cross(e2, e1)  # y up: (v2 − v0) × (v1 − v0) would point down for this order
    n = np.cross(e1, e2) if n[1] < 0 else n
    n = 1.1 * n / np.linalg.norm(n)

    def px(p):  # an oblique projection: x right, y up, z receding up and to the right
        p = np.asarray(p, float)
        return (w * 0.2 + (p[0] + 0.45 * -p[2]) * w * 0.3, h * 0.85 - (p[1] + 0.6 * -p[2]) * h * 0.42)

    centre = v.mean(axis=0)
    draw.polygon([px(p) for p in v], fill=(225, 232, 245), outline=INK)
    _arrow(draw, px(v[0]), px(v[1]), BLUE, 3)
    _arrow(draw, px(v[0]), px(v[2]), GREEN, 3)
    _arrow(draw, px(centre), px(centre + n), RED, 3)
    for k, p in enumerate(v):
        draw.text(px(p), f"v{k}", fill=INK, font=_font(fs), anchor="rt" if k == 0 else "lt")
    # (the built-in font has no minus, times or arrow glyphs: ASCII stands in)
    mid = px((v[0] + v[1]) / 2)
    draw.text((mid[0], mid[1] + 0.6 * fs), "e1 = v1 - v0", fill=BLUE, font=_font(fs), anchor="mt")
    draw.text(px((v[0] + v[2]) / 2 + [-0.05, 0, 0]), "e2 = v2 - v0", fill=GREEN, font=_font(fs),
              anchor="rm")
    draw.text(px(centre + n), "  N = e1 x e2", fill=RED, font=_font(fs), anchor="lm")
    # the winding v0 -> v1 -> v2 as an arrow round the centre, in the triangle's plane
    ring = [centre + 0.22 * np.array([np.cos(t), 0.0, np.sin(t)]) for t in np.linspace(3.4, 0.9, 24)]
    draw.line([px(q) for q in ring[:-1]], fill=INK, width=2)
    _arrow(draw, px(ring[-3]), px(ring[-1]), INK, 2)
    draw.text((w - 4, 4), "v0 -> v1 -> v2 runs counter-clockwise", fill=INK, font=_font(fs), anchor="ra")
    draw.text((w - 4, 6 + fs), "seen from where N points", fill=INK, font=_font(fs), anchor="ra")
    draw.text((4, 4), "unit normal: N / |N|", fill=RED, font=_font(fs))
    return np.asarray(img)


def circle_under_projection(size: tuple[int, int], centre: tuple[float, float], radius: float,
                            fov_y: float, near: float, far: float) -> tuple[np.ndarray, float]:
    """A circle's slice of eye space (x, z) and its normals, beside the same circle after the
    perspective projection (NDC x, z) with the normals pushed through the projection's
    Jacobian (red: wrong) and the true perpendiculars of the projected curve (green). Returns
    the image and the largest angle, in degrees, between red and green (the z flip undone)."""
    w, h = size
    img = Image.new("RGB", (w, h), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    fs = max(10, h // 15)
    f = 1.0 / np.tan(np.radians(fov_y) / 2)
    c2, d2 = -(far + near) / (far - near), -2 * far * near / (far - near)
    a = np.linspace(0, 2 * np.pi, 25)[:-1]
    p = np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=1)
    n = np.stack([np.cos(a), np.sin(a)], axis=1)
    seen = np.sum(n * -p, axis=1) > 0  # the half the eye (the origin) sees
    x, z = p[:, 0], p[:, 1]
    ndc = np.stack([f * x / -z, (c2 * z + d2) / -z], axis=1)
    # the Jacobian of (x, z) -> (NDC x, -NDC z): the projection with its z flip undone, so
    # that only its distortion of angles is left: [[f/-z, f x / z²], [0, -d2 / z²]]
    jac = np.zeros((len(p), 2, 2))
    jac[:, 0, 0], jac[:, 0, 1], jac[:, 1, 1] = f / -z, f * x / z ** 2, -d2 / z ** 2
    pushed = np.einsum("nij,nj->ni", jac, n)                    # J n: the normal as a direction
    true = np.einsum("nji,nj->ni", np.linalg.inv(jac), n)       # J^-T n: ⟂ the projected curve
    cos = np.sum(pushed * true, axis=1) / np.linalg.norm(pushed, axis=1) / np.linalg.norm(true, axis=1)
    angles = np.degrees(np.arccos(np.clip(cos, -1, 1)))[seen]

    def fit(points, box):
        lo, hi = points.min(axis=0), points.max(axis=0)
        scale = min((box[2] - box[0]) / (hi[0] - lo[0]), (box[3] - box[1]) / (hi[1] - lo[1])) * 0.7
        mid = (lo + hi) / 2
        return lambda q: (float((box[0] + box[2]) / 2 + (q[0] - mid[0]) * scale),
                          float((box[1] + box[3]) / 2 - (q[1] - mid[1]) * scale)), scale

    left, s1 = fit(p, (0, 2 * fs, w / 2, h))
    flipped = ndc * [1, -1]  # drawn with depth growing up the page, as eye z does
    right, s2 = fit(flipped, (w / 2, 2 * fs, w, h))
    length = 0.35 * radius
    for k in range(len(p)):
        if not seen[k]:
            continue
        _arrow(draw, left(p[k]), left(p[k] + length * n[k]), GREEN)
        q = flipped[k]
        for v, colour in ((true[k], GREEN), (pushed[k], RED)):
            u = v / np.linalg.norm(v) * length * s1 / s2
            _arrow(draw, right(q), right(q + u), colour)
    draw.line([left(q) for q in np.r_[p, p[:1]]], fill=INK, width=1)
    draw.line([right(q) for q in np.r_[flipped, flipped[:1]]], fill=INK, width=1)
    draw.text((w / 4, 4), "eye space (x, z)", fill=INK, font=_font(fs), anchor="ma")
    draw.text((3 * w / 4, 4), "after the projection (NDC x, depth)", fill=INK, font=_font(fs), anchor="ma")
    draw.text((w - 4, h - 4), f"red: pushed through it, up to {angles.max():.0f}° off the true "
              "normal (green)", fill=RED, font=_font(fs), anchor="rd")
    draw.line([(w / 2, 0), (w / 2, h)], fill=GREY)
    return np.asarray(img), float(angles.max())


def vertex_buffer(positions: np.ndarray, normals: np.ndarray, size: tuple[int, int], rows: int = 5
                  ) -> np.ndarray:
    """`rows` vertices spread over a mesh as the interleaved buffer the GPU reads: position |
    normal, 24 bytes a vertex, the byte offsets on top, each row's vertex index on the left."""
    w, h = size
    img = Image.new("RGB", (w, h), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    fs = max(10, h // 17)
    top, row_h = 3.2 * fs, (h - 5 * fs) / (rows + 1)
    cols = ["px", "py", "pz", "nx", "ny", "nz"]
    cw = (w - 10 - 3 * fs) / 6
    x0 = 3 * fs
    draw.text((4, 4), "vertex buffer: one attribute per vertex, like the position (24 bytes a vertex)",
              fill=INK, font=_font(fs))
    for j, name in enumerate(cols):
        x = x0 + j * cw
        draw.text((x + cw / 2, top - 1.2 * fs), f"{name} +{4 * j}", fill=BLUE if j < 3 else RED,
                  font=_font(fs), anchor="ma")
    picked = np.linspace(len(positions) // 7, len(positions) - 1, rows).astype(int)
    for i, k in enumerate(picked):
        y = top + i * row_h
        draw.text((4, y + row_h / 2), str(k), fill=INK, font=_font(fs), anchor="lm")
        values = list(positions[k]) + list(normals[k])
        for j, value in enumerate(values):
            x = x0 + j * cw
            draw.rectangle([x, y, x + cw, y + row_h], outline=GREY,
                           fill=(232, 238, 252) if j < 3 else (252, 234, 232))
            draw.text((x + cw / 2, y + row_h / 2), f"{value:+.3f}", fill=INK, font=_font(fs), anchor="mm")
    draw.text((4, h - 4), "the normals are computed once, before drawing (pre-processing), and sent with "
              "the positions", fill=INK, font=_font(max(9, fs - 1)), anchor="ld")
    return np.asarray(img)


def project(mvp: np.ndarray, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Object-space points to pixel coordinates (x right, y down) through `mvp`."""
    p = np.c_[np.asarray(points, float), np.ones(len(points))] @ mvp.T
    ndc = p[:, :2] / p[:, 3:]
    return np.stack([(ndc[:, 0] + 1) / 2 * size[0], (1 - ndc[:, 1]) / 2 * size[1]], axis=1)


def arrows_over(image: np.ndarray, arrows: list[tuple[np.ndarray, np.ndarray, tuple]],
                dots: list[tuple[np.ndarray, tuple, float]] = ()) -> np.ndarray:
    """`image` with arrows (from, to, colour) and dots (centre, colour, radius) drawn over it,
    all in pixel coordinates."""
    img = Image.fromarray(np.ascontiguousarray(image))
    draw = ImageDraw.Draw(img)
    for centre, colour, radius in dots:
        x, y = centre
        draw.ellipse([x - radius, y - radius, x + radius, y + radius], fill=colour, outline=(0, 0, 0))
    for a, b, colour in arrows:
        _arrow(draw, a, b, colour, 2)
    return np.asarray(img)
