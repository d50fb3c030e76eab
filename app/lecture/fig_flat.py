"""Figures 4-7: flat shading — the face normal, its false edges, more faces, Mach bands."""

import copy

import numpy as np

from app.geometry.shapes import make_shape, shape_params
from app.lecture.diagrams import triangle_normal
from app.lecture.gallery import Gallery, erode
from app.lecture.live import LiveSpec, changed
from app.lecture.plots import Series, bands, line_plot
from app.lecture.result import Panel, Result
from app.reference.lighting import shade, to_8bit
from app.scene.contract import Scene

SLIDE_QUOTE = "“non sembra nemmeno una sfera” (it doesn't even look like a sphere)"


def face_colours(g: Gallery, scene: Scene) -> np.ndarray:
    """The equation at each face's centroid with N = (v1 − v0) × (v2 − v0), 8-bit, float64,
    lit from the side the eye sees (two-sided), for the loaded first object."""
    r = g.renderer
    frame = r.frame(None, g.size[0] / g.size[1])
    mesh, of = r.meshes[0], frame.objects[0]
    p = mesh.positions @ of.model_view[:3, :3].T + of.model_view[:3, 3]
    v0, v1, v2 = (p[mesh.faces[:, k]] for k in range(3))
    n = np.cross(v1 - v0, v2 - v0)
    centre = (v0 + v1 + v2) / 3.0
    n = np.where((np.sum(n * -centre, axis=1) < 0)[:, None], -n, n)
    return to_8bit(shade(centre, n, frame.lights, scene.objects[0].material))


def face_normal(g: Gallery, scene: Scene) -> Result:
    t = g.targets(scene, "flat")
    expected = face_colours(g, scene)
    face = t.normal[..., 3].astype(np.int64)
    inner = erode(t.covered)
    diff = np.abs(t.color[inner].astype(int) - expected[face[inner]].astype(int)).max()
    faces = len(g.renderer.meshes[0].faces)
    side = copy.deepcopy(scene)  # seen from the side and above, the normals stand out of their faces
    side.camera.eye = np.array([2.2, 2.0, 1.6])
    shown = g.with_normals(side, "flat", "face")
    r = Result([Panel("diagram", "one triangle: v0, v1, v2, its edges and N = e1 × e2",
                      triangle_normal((2 * g.size[0], g.size[1]))),
                Panel("flat", f"flat shading: one colour per face ({faces} faces)", t.color),
                Panel("normals", "every face's N (the viewer's overlay), seen from the side", shown)],
               "The normal of a triangle is its orientation in space: N = (v1 − v0) × (v2 − v0), "
               "N̂ = N / |N|, pointing to the side from which v0 → v1 → v2 runs counter-clockwise. "
               "Flat shading lights each face once with it and fills the face with that colour.")
    r.reference = "the float64 equation at each face's centroid with that face's N (app/reference/lighting.py)"
    r.measures = "the largest difference between a pixel and the equation at its own face's centroid"
    r.add("faces", str(faces), "faces", faces)
    r.add("visible faces", str(len(np.unique(face[inner]))), "visible_faces",
          int(len(np.unique(face[inner]))))
    r.add("largest |pixel − equation at its face's centroid|", f"{diff} levels", "max_diff", int(diff))
    return r


def interior_jumps(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Largest colour difference (levels) from each pixel to its right and lower neighbours."""
    a = image.astype(np.int32)
    right = np.abs(a[:, 1:] - a[:, :-1]).max(axis=-1)
    down = np.abs(a[1:] - a[:-1]).max(axis=-1)
    jump = np.zeros(mask.shape, np.int32)
    jump[:, :-1] = right
    jump[:-1] = np.maximum(jump[:-1], down)
    return jump[mask]


def false_edges(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    flat, phong = g.render(scene, "flat"), g.render(scene, "phong")
    mask = erode(ref.covered, 2)
    jumps = {"flat": interior_jumps(flat, mask), "analytic": interior_jumps(ref.color, mask)}
    obj = scene.objects[0]
    faces = len(make_shape(obj.mesh, obj.params).faces)
    r = Result([Panel("flat", f"flat shading, {faces} faces", flat),
                Panel("phong", "Phong shading, same mesh", phong),
                Panel("analytic", "the exact sphere (ray cast)", ref.color)],
               "Curved surfaces approximated by triangles and flat shaded show false edges: "
               f"{SLIDE_QUOTE} — an ugly artefact.")
    for name, j in jumps.items():
        r.add(f"largest jump between neighbouring pixels, {name}", f"{j.max()} levels",
              f"max_jump_{name}", int(j.max()))
    return r


def row_steps(color: np.ndarray, face: np.ndarray, covered: np.ndarray) -> np.ndarray:
    """|colour step| (levels, red) wherever the middle row crosses from one face to the next."""
    row = color.shape[0] // 2
    red, f, c = color[row, :, 0].astype(int), face[row], covered[row]
    cross = c[1:] & c[:-1] & (f[1:] != f[:-1])
    return np.abs(np.diff(red))[cross]


def more_faces(g: Gallery, scene: Scene) -> Result:
    t = g.targets(scene, "flat")
    faces = len(g.renderer.meshes[0].faces)
    steps = row_steps(t.color, t.normal[..., 3].astype(int), t.covered)
    ref = g.reference(scene)
    row = g.size[1] // 2
    x = np.flatnonzero(t.covered[row])
    plot = line_plot([Series("flat, measured", x, t.color[row, x, 0], steps=True),
                      Series("exact sphere", x, ref.color[row, x, 0], dashed=True)],
                     (2 * g.size[0], g.size[1]), f"red along the middle row, {faces} faces",
                     "pixel column", "level (0-255)")
    r = Result([Panel("flat", f"flat shading, {faces} faces", t.color),
                Panel("profile", "intensity along the middle row: still a staircase", plot)],
               "More faces make the problem less visible, but with more than 10,000 faces the "
               "false edges are still there: the intensity along a line is a staircase, one step "
               "per face, and steps of even one 8-bit level stay visible (figure 7).")
    r.add("faces", str(faces), "faces", faces)
    r.add("mean / largest step at a face boundary (middle row)",
          f"{steps.mean():.2f} / {steps.max()} levels", "mean_step", float(steps.mean()))
    r.values["max_step"] = int(steps.max())
    vanish = _steps_vanish(g, scene)
    r.add("faces at which the mean step falls below 1 level", vanish, "steps_vanish", vanish)
    return r


def _steps_vanish(g: Gallery, scene: Scene) -> str:
    """Double the tessellation until the mean step is below one level, or faces get narrower
    than two pixels along the row (then no 8-bit image of this size can tell)."""
    obj = scene.objects[0]
    params = dict(obj.params)
    segments = int(params.get("segments", 64))
    try:
        while True:
            segments *= 2
            if segments > 4096:
                return "never at this size"
            obj.params = {**params, "segments": segments}
            t = g.targets(scene, "flat")
            steps = row_steps(t.color, t.normal[..., 3].astype(int), t.covered)
            row = g.size[1] // 2
            if steps.size == 0 or t.covered[row].sum() / max(steps.size, 1) < 2:
                return f"never at this size (faces narrower than 2 px beyond {segments // 2} segments)"
            if steps.mean() < 1.0:
                return f"{len(g.renderer.meshes[0].faces)} faces ({segments} segments)"
    finally:
        obj.params = params


def plateaus(values: np.ndarray) -> np.ndarray:
    """The value of each run of equal neighbours, in order."""
    starts = np.r_[True, values[1:] != values[:-1]]
    return values[starts]


def perceived(levels: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sketch of the perceived profile: lateral inhibition modelled as an unsharp mask
    (I + 0.6·(I − blur(I))). A model of perception, not a measurement."""
    edges = np.linspace(0, width, len(levels) + 1).astype(int)
    actual = np.repeat(levels.astype(float), np.diff(edges))
    kernel = np.exp(-0.5 * (np.arange(-12, 13) / 4.0) ** 2)
    padded = np.pad(actual, 12, mode="edge")
    blurred = np.convolve(padded, kernel / kernel.sum(), mode="same")[12:-12]
    return np.arange(width), actual, actual + 0.6 * (actual - blurred)


def mach_bands(g: Gallery, scene: Scene) -> Result:
    t = g.targets(scene, "flat")
    flat = t.color
    row = g.size[1] // 2
    red = flat[row, t.covered[row], 0]
    levels = plateaus(red)
    strip = bands(levels, g.size)
    x, actual, seen = perceived(levels, g.size[0])
    plot = line_plot([Series("actual (a staircase)", x, actual),
                      Series("perceived: a model, not a measurement", x, seen, dashed=True)],
                     (2 * g.size[0], g.size[1]), "Mach bands", "position along the strip",
                     "level (0-255)")
    r = Result([Panel("flat", "flat shading", flat),
                Panel("bands", "the middle row's plateaus as uniform bands", strip),
                Panel("plot", "actual intensity against a sketch of the perceived one", plot)],
               "Mach bands: the eye never misses the contrast between regions of uniform colour, "
               "even when there are many and the differences are small; the brain exaggerates "
               "the contrast at each edge (the dashed curve is a model of that, an unsharp mask, "
               "not a measurement). The artefact is hard to kill.")
    r.add("bands (faces crossed by the middle row)", str(len(levels)), "bands", int(len(levels)))
    r.add("smallest / largest step between bands",
          f"{np.abs(np.diff(levels.astype(int))).min()} / {np.abs(np.diff(levels.astype(int))).max()} levels",
          "steps", np.abs(np.diff(levels.astype(int))).tolist())
    r.values["levels"] = levels.astype(int).tolist()
    return r


def tessellation_live(scene: Scene) -> LiveSpec:
    """The figure's sphere at a quarter, half, the file's and twice its segments and rings
    (up to 40,000 faces, so the page stays small enough to mail)."""
    obj = scene.objects[0]
    p = shape_params(obj.mesh, obj.params)
    variants, default = [], 0
    for f in (0.25, 0.5, 1.0, 2.0):
        segments, rings = max(3, round(p["segments"] * f)), max(2, round(p["rings"] * f))
        faces = 2 * segments * (rings - 1)
        if f != 1.0 and (faces > 40_000 or segments < 6):
            continue
        default = len(variants) if f == 1.0 else default
        variants.append(changed(scene, f"{segments} × {rings}: {faces} faces",
                                {"segments": segments, "rings": rings}))
    return LiveSpec(variants, "tessellation", default=default)
