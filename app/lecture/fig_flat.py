"""Figures 4-7: flat shading — the face normal, its false edges, more faces, Mach bands."""

import copy

import numpy as np
from PIL import Image

from app.geometry.faces import partners
from app.geometry.shapes import make_shape, shape_params
from app.lecture.diagrams import triangle_normal
from app.lecture.gallery import PICTURE_SAMPLES, Gallery, erode
from app.lecture.live import LiveSpec, changed
from app.lecture.plots import Series, bands, line_plot
from app.lecture.result import Panel, Result, multisampled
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
    r.reference = "the float64 equation at each face's centroid with its N (app/reference/lighting.py)"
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
    flat, phong = g.render(scene, "flat"), g.picture(scene, "phong")  # flat's jumps are measured
    mask = erode(ref.covered, 2)
    jumps = {"flat": interior_jumps(flat, mask), "analytic": interior_jumps(ref.color, mask)}
    obj = scene.objects[0]
    faces = len(make_shape(obj.mesh, obj.params).faces)
    r = Result([Panel("flat", f"flat shading, {faces} faces", flat),
                Panel("phong", "Phong shading, same mesh", phong),
                Panel("analytic", "the exact sphere (ray cast)", ref.color)],
               "Curved surfaces approximated by triangles and flat shaded show false edges: "
               f"{SLIDE_QUOTE} — an ugly artefact.")
    r.reference = "the exact sphere, ray cast in float64 (app/reference/raycast.py)"
    r.measures = "the largest colour jump between neighbouring pixels inside the sphere, in 8-bit levels"
    r.sampling = multisampled(PICTURE_SAMPLES, "the flat panel")
    for name, j in jumps.items():
        r.add(f"largest jump between neighbouring pixels, {name}", f"{j.max()} levels",
              f"max_jump_{name}", int(j.max()))
    return r


def seen_faces(g: Gallery, t) -> np.ndarray:
    """Each pixel's face as flat lights it (app/geometry/faces.py): its triangle's index, or
    for a quad's two triangles, lit as one, the lower of the two; from the loaded first mesh."""
    mesh = g.renderer.meshes[0]
    mate = partners(mesh.positions, mesh.faces)
    face = np.clip(t.normal[..., 3].astype(np.int64), 0, len(mate) - 1)
    return np.where(mate[face] >= 0, np.minimum(face, mate[face]), face)


def row_steps(color: np.ndarray, face: np.ndarray, covered: np.ndarray,
              lit: np.ndarray | None = None) -> np.ndarray:
    """|colour step| (levels, red) wherever the middle row crosses from one face to the next
    (with `lit`, only where both pixels are lit: a boundary in the shadow has no step to see)."""
    row = color.shape[0] // 2
    red, f, c = color[row, :, 0].astype(int), face[row], covered[row]
    cross = c[1:] & c[:-1] & (f[1:] != f[:-1])
    if lit is not None:
        cross &= lit[row, 1:] & lit[row, :-1]
    return np.abs(np.diff(red))[cross]


def lit_pixels(t, lights) -> np.ndarray:
    """Pixels some light reaches (N·L > 0 with the normal the render used)."""
    p, n = t.position[..., :3].astype(np.float64), t.normal[..., :3].astype(np.float64)
    lit = np.zeros(t.covered.shape, bool)
    for light in lights:
        to_light = -light.direction if light.type == "directional" else light.position - p
        lit |= np.sum(n * to_light, axis=-1) > 0
    return lit & t.covered


def stretched(image: np.ndarray, centre: tuple[int, int], half: tuple[int, int], out: tuple[int, int]
              ) -> tuple[np.ndarray, int, int]:
    """A crop round `centre` (row, column) of half-size `half`, its red levels stretched from
    their least..largest to 0..255, enlarged (nearest) to `out` = (W, H); and that range."""
    (r, c), (hh, hw) = centre, half
    crop = image[r - hh:r + hh, c - hw:c + hw, 0].astype(float)
    lo, hi = int(crop.min()), int(crop.max())
    grey = np.round((crop - lo) / max(hi - lo, 1) * 255).astype(np.uint8)
    big = np.asarray(Image.fromarray(grey).resize(out, Image.NEAREST))
    return np.repeat(big[..., None], 3, axis=2), lo, hi


SWEEP = ((12, 6), (40, 26), (128, 79), (256, 157))  # 120, 2,000, 19,968 and 79,872 faces


def more_faces(g: Gallery, scene: Scene) -> Result:
    obj = scene.objects[0]
    params = dict(obj.params)
    frame = g.renderer.frame(None, g.size[0] / g.size[1]) if g.renderer.scene is scene else None
    rows, shown = [], None
    for segments, rings in SWEEP:
        obj.params = {**params, "segments": segments, "rings": rings}
        t = g.targets(scene, "flat")
        frame = g.renderer.frame(None, g.size[0] / g.size[1])
        faces = len(g.renderer.meshes[0].faces)
        lit = lit_pixels(t, frame.lights)
        steps = row_steps(t.color, seen_faces(g, t), t.covered, lit)
        width = lit[g.size[1] // 2].sum() / max(len(steps), 1)
        rows.append((faces, steps, width))
        if (segments, rings) == (params.get("segments"), params.get("rings")):
            shown = t
    obj.params = params
    t = shown if shown is not None else g.targets(scene, "flat")
    faces = len(make_shape(obj.mesh, params).faces)
    row = g.size[1] // 2
    x = np.flatnonzero(t.covered[row])
    ref = g.reference(scene)
    profile = line_plot([Series("flat, measured", x, t.color[row, x, 0], steps=True),
                         Series("exact sphere", x, ref.color[row, x, 0], dashed=True)],
                        (2 * g.size[0], g.size[1]), f"red along the middle row, {faces} faces",
                        "pixel column", "level (0-255)", legend="left")
    counts = np.log10([f for f, _, _ in rows])
    sweep = line_plot([Series("mean step, lit boundaries", counts, [s.mean() for _, s, _ in rows]),
                       Series("largest step", counts, [s.max() for _, s, _ in rows])],
                      (2 * g.size[0], g.size[1]), f"step at a face boundary against faces "
                      f"({rows[0][0]} faces: {rows[0][1].mean():.0f} levels, off the top)",
                      "log10 faces", "levels", (0.0, 12.0))
    lit_cols = np.flatnonzero(lit_pixels(t, g.renderer.frame(None, g.size[0] / g.size[1]).lights)[row])
    centre = (row, int(np.clip(lit_cols.mean() if lit_cols.size else g.size[0] // 2,
                               g.size[0] // 10, g.size[0] - g.size[0] // 10)))
    half = (max(4, g.size[1] // 16), max(4, g.size[0] // 16))
    inset, lo, hi = stretched(t.color, centre, half, g.size)
    zoom = g.size[0] / (2 * half[1])
    r = Result([Panel("flat", f"flat shading, {faces} faces", t.color),
                Panel("inset", f"zoomed ×{zoom:.0f}, levels {lo}..{hi} stretched to 0..255", inset),
                Panel("sweep", "the step against the face count (lit boundaries only)", sweep),
                Panel("profile", "intensity along the middle row: a staircase", profile)],
               "More faces make the problem less visible, but above 10,000 faces the false edges are "
               "still there: the intensity along a line is a staircase, one step per face. The steps "
               "shrink with the face count; the stretched inset shows the ones left, and figure 7 why "
               "the eye sees small ones.")
    r.reference = "the exact sphere, ray cast in float64, for the profile (app/reference/raycast.py)"
    r.measures = ("the change of red level where the middle row crosses from one face to the next, "
                  "counted only where both faces are lit (a boundary in the shadow has no step); a "
                  "quad's two triangles are one face, lit once, so its diagonal is no boundary")
    for f, steps, width in rows:
        r.add(f"{f} faces: mean / largest step, {len(steps)} lit boundaries, {width:.1f} px a face",
              f"{steps.mean():.2f} / {steps.max()} levels", f"steps_{f}", [float(steps.mean()),
                                                                         int(steps.max()), len(steps)])
    mine = next(s for f, s, _ in rows if f == faces)
    r.values.update(faces=faces, mean_step=float(mine.mean()), max_step=int(mine.max()))
    return r


def plateaus(values: np.ndarray) -> np.ndarray:
    """The value of each run of equal neighbours, in order."""
    starts = np.r_[True, values[1:] != values[:-1]]
    return values[starts]


def unsharp(profile: np.ndarray) -> np.ndarray:
    """A sketch of the perceived profile: lateral inhibition modelled as an unsharp mask,
    I + 0.6·(I − blur(I)). A model of perception, not a measurement."""
    actual = np.asarray(profile, float)
    kernel = np.exp(-0.5 * (np.arange(-12, 13) / 4.0) ** 2)
    padded = np.pad(actual, 12, mode="edge")
    blurred = np.convolve(padded, kernel / kernel.sum(), mode="same")[12:-12]
    return actual + 0.6 * (actual - blurred)


def perceived(levels: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plateaus as a staircase `width` pixels wide, and its perceived sketch (`unsharp`)."""
    edges = np.linspace(0, width, len(levels) + 1).astype(int)
    actual = np.repeat(levels.astype(float), np.diff(edges))
    return np.arange(width), actual, unsharp(actual)


GOURAUD_COARSE = {"segments": 12, "rings": 6}  # figure 7's Gouraud sphere: 120 faces
GOURAUD_FACES = 2 * 12 * (6 - 1)


def face_slopes(x: np.ndarray, profile: np.ndarray, face: np.ndarray) -> np.ndarray:
    """The least-squares slope (levels per pixel) of `profile` over each run of one face of
    at least 4 pixels, in order along the row."""
    starts = np.flatnonzero(np.r_[True, face[1:] != face[:-1]])
    ends = np.r_[starts[1:], len(face)]
    return np.array([np.polyfit(x[a:b], profile[a:b], 1)[0] for a, b in zip(starts, ends, strict=True)
                     if b - a >= 4])


def mach_bands(g: Gallery, scene: Scene) -> Result:
    t = g.targets(scene, "flat")
    flat = t.color
    row = g.size[1] // 2
    red = flat[row, t.covered[row], 0]
    levels = plateaus(red)
    strip = bands(levels, g.size)
    x, actual, seen = perceived(levels, g.size[0])
    wide = (3 * g.size[0] // 2, g.size[1])
    plot = line_plot([Series("actual (a staircase)", x, actual),
                      Series("perceived: a model, not a measurement", x, seen, dashed=True)],
                     wide, "flat: Mach bands at each step", "position along the strip", "level (0-255)",
                     legend="left")
    obj = scene.objects[0]
    params = obj.params
    obj.params = {**params, **GOURAUD_COARSE}  # coarse, so that its kinks are far apart
    faceted = g.targets(scene, "flat")
    smooth = g.targets(scene, "gouraud")
    obj.params = params
    cols = np.flatnonzero(smooth.covered[row] & faceted.covered[row])
    profile = smooth.color[row, cols, 0].astype(float)
    face = faceted.normal[row, cols, 3].astype(int)  # flat's face index: where the faces meet
    slopes = face_slopes(cols, profile, face)
    kinks = np.abs(np.diff(slopes))
    gplot = line_plot([Series("Gouraud, actual: straight within a face", cols, profile),
                       Series("perceived: a model, not a measurement", cols, unsharp(profile), dashed=True)],
                      wide, "Gouraud: bands where the slope kinks", "pixel column", "level (0-255)",
                      legend="left")
    lo, hi = int(profile.min()), int(profile.max())
    inset = np.round(np.clip((smooth.color.astype(float) - lo) / max(hi - lo, 1), 0, 1) * 255)
    inset = np.where(smooth.covered[..., None], inset, 255).astype(np.uint8)
    r = Result([Panel("flat", "flat shading", flat),
                Panel("bands", "the middle row's plateaus as uniform bands", strip),
                Panel("plot", "actual intensity against a sketch of the perceived one", plot),
                Panel("gouraud", f"Gouraud, {GOURAUD_FACES} faces, levels {lo}..{hi} stretched",
                      inset),
                Panel("gouraud-plot", "Gouraud's profile and its sketched perception", gplot)],
               "Mach bands: the eye never misses the contrast between regions of uniform colour, even "
               "small and many; the brain exaggerates it at each edge (dashed: a model of that, an "
               "unsharp mask). Gouraud's colour has no steps, but its slope kinks at every edge, and "
               "the eye draws bands there too (Gouraud, 1971, says so). The artefact is hard to kill.")
    r.reference = "a model of lateral inhibition (an unsharp mask), drawn dashed: not a measurement"
    r.measures = ("flat: the steps between the plateaus the middle row crosses; Gouraud: how much the "
                  "slope of its middle row changes from one pixel to the next, at face edges and inside")
    r.add("bands (faces crossed by the middle row)", str(len(levels)), "bands", int(len(levels)))
    r.add("smallest / largest step between bands",
          f"{np.abs(np.diff(levels.astype(int))).min()} / {np.abs(np.diff(levels.astype(int))).max()} levels",
          "steps", np.abs(np.diff(levels.astype(int))).tolist())
    r.add(f"Gouraud: change of slope from face to face ({len(kinks)} edges), mean / largest",
          f"{kinks.mean():.2f} / {kinks.max():.2f} levels per pixel", "gouraud_kinks",
          [float(kinks.mean()), float(kinks.max())])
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
