"""Figures 8-13: smooth shading — Gouraud, vertex normals, their source, Phong and
renormalisation, the small highlight, and the real edges smooth shading removes."""

import copy
from pathlib import Path

import numpy as np

from app.geometry.normals import WEIGHTINGS, angular_error_deg, face_normals
from app.lecture.diagrams import arrows_over, project, vertex_buffer
from app.lecture.gallery import FRAGMENT_BOUND, PICTURE_SAMPLES, Gallery, erode, image_error
from app.lecture.live import LiveSpec, Variant, changed
from app.lecture.plots import Series, heat, line_plot
from app.lecture.result import Panel, Result, multisampled
from app.reference.lighting import shade, to_8bit
from app.resources import asset_dir, bundled_meshes
from app.scene.contract import Scene

# A demonstration program: Phong's vertex stage, a fragment stage that forgets to renormalise
# and uses the naive pow(max(N·H, 0), n) (shaders/lecture/phong_naive.frag).
NAIVE = {"vertex_shader": "phong.vert", "fragment_shader": "lecture/phong_naive.frag"}


def gouraud(g: Gallery, scene: Scene) -> Result:
    panels, counts = [], {}
    for mode, label in (("flat", "flat: lit once per face"),
                        ("gouraud", "Gouraud: lit at the 3 vertices, colour interpolated"),
                        ("phong", "Phong: lit at every fragment")):
        g.render(scene, mode)  # single-sampled: its fragments are counted
        counts[mode] = g.stats
        panels.append(Panel(mode, label, g.picture(scene, mode)))
    r = Result(panels, "Gouraud shading (Henri Gouraud, 1971): apply the lighting at the 3 "
               "vertices of each triangle, then interpolate the colour across it. Lighting needs a "
               "normal, and a normal is defined for a face: for a vertex it must come from "
               "somewhere (figures 9 and 10).")
    r.reference = "the mesh's faces and vertices, and the pixels it covers"
    r.measures = "the renderer's count of lighting evaluations in one frame"
    r.sampling = multisampled(PICTURE_SAMPLES) + "; the counts are of a single-sampled draw (one " \
        "fragment a covered pixel)"
    for mode, s in counts.items():
        r.add(f"lighting evaluations per frame, {mode}", f"{s.evaluations} (one per {s.per})",
              f"evaluations_{mode}", s.evaluations)
    s = counts["phong"]
    r.values.update(faces=s.faces, vertices=s.vertices, fragments=counts["phong"].fragments)
    return r


def _with(scene: Scene, **changes) -> Scene:
    """A copy of `scene` whose first object has these attributes changed."""
    s = copy.copy(scene)
    s.objects = [copy.copy(o) for o in scene.objects]
    for k, v in changes.items():
        setattr(s.objects[0], k, v)
    return s


def _normal_error(g: Gallery, scene: Scene) -> np.ndarray:
    """Degrees between the loaded first mesh's vertex normals and the exact sphere's."""
    g.renderer.load(scene)
    mesh = g.renderer.meshes[0]
    return angular_error_deg(mesh.normals, mesh.positions)


FAN_CUBE = "corner-fan.obj"  # assets/scenes/lecture: eight top triangles meet one corner


def pixel_normal_error(g: Gallery, t) -> np.ndarray:
    """Per covered pixel, degrees between the normal the render lit with and the exact unit
    sphere's normal at that same surface point (the point's own direction from the centre),
    so the facets' position error is left out: normals against normals."""
    of = g.renderer.frame(None, g.size[0] / g.size[1]).objects[0]
    to_object = np.linalg.inv(of.model_view)
    p = t.position[t.covered, :3].astype(np.float64) @ to_object[:3, :3].T + to_object[:3, 3]
    exact = p @ of.normal_matrix.T  # the sphere's normal at p is p's direction
    return angular_error_deg(t.normal[t.covered, :3].astype(np.float64), exact)


def one_vertex(g: Gallery, scene: Scene, image: np.ndarray) -> np.ndarray:
    """`image` with one vertex's face normals (blue, from their centroids), their normalised
    sum (red) and the exact normal (green) drawn over it."""
    r = g.renderer
    mesh, of = r.meshes[0], r.frame(None, g.size[0] / g.size[1]).objects[0]
    eye = np.linalg.inv(of.model_view)[:3, 3]
    facing = np.sum(mesh.normals * (eye - mesh.positions), axis=1)
    cos = facing / np.linalg.norm(eye - mesh.positions, axis=1)
    px = project(of.mvp, mesh.positions, g.size)
    # about 50° from the line of sight, upper left: its normals neither dots nor edge-on
    score = np.abs(cos - 0.65) + 10 * (px[:, 0] > g.size[0] / 2) + 10 * (px[:, 1] > g.size[1] / 2)
    v = int(np.argmin(np.where(cos > 0, score, np.inf)))
    here = np.flatnonzero((mesh.faces == v).any(axis=1))
    corners = mesh.positions[mesh.faces[here]]
    unit, _ = face_normals(mesh.positions, mesh.faces[here])
    length = 0.35
    arrows = []
    for c, n in zip(corners.mean(axis=1), unit, strict=True):
        a, b = project(of.mvp, np.array([c, c + length * n]), g.size)
        arrows.append((a, b, (60, 110, 230)))
    p = mesh.positions[v]
    for n, colour in ((mesh.normals[v], (220, 40, 40)), (p / np.linalg.norm(p), (40, 170, 60))):
        a, b = project(of.mvp, np.array([p, p + 1.3 * length * n]), g.size)
        arrows.append((a, b, colour))
    return arrows_over(image, arrows)


def vertex_heat(g: Gallery, image: np.ndarray, error: np.ndarray, top: float) -> np.ndarray:
    """`image` greyed, each vertex the eye sees as a dot coloured by its normal's error."""
    r = g.renderer
    mesh, of = r.meshes[0], r.frame(None, g.size[0] / g.size[1]).objects[0]
    eye = np.linalg.inv(of.model_view)[:3, 3]
    seen = np.sum(mesh.positions * (eye - mesh.positions), axis=1) > 0.05
    grey = np.repeat(image.mean(axis=-1, keepdims=True), 3, axis=-1) * 0.5 + 60
    px = project(of.mvp, mesh.positions[seen], g.size)
    colours = heat(error[seen][None, :], np.ones((1, seen.sum()), bool), top)[0]
    radius = max(2.0, g.size[0] / 80)
    return arrows_over(grey.astype(np.uint8), [], [(c, tuple(int(x) for x in rgb), radius)
                                                   for c, rgb in zip(px, colours, strict=True)])


def fan_cube(scene: Scene, weighting: str) -> Scene:
    """Figure 9's scene with the corner-fan cube, normals averaged across every edge."""
    s = copy.copy(scene)
    o = copy.copy(scene.objects[0])
    o.mesh, o.base_dir, o.params = FAN_CUBE, asset_dir() / "scenes" / "lecture", {}
    o.normals, o.weighting, o.crease_angle = "computed", weighting, 180.0
    o.rotate, o.scale = np.array([20.0, -45.0, 0.0]), np.full(3, 0.6)
    s.objects = [o]
    return s


def vertex_normals(g: Gallery, scene: Scene) -> Result:
    panels, errors, images = [], {}, {}
    r = Result([], "")
    for w in WEIGHTINGS:
        s = _with(scene, normals="computed", weighting=w)
        errors[w] = _normal_error(g, s)
        t = g.targets(s, "phong")
        images[w] = t.color
        pixel = pixel_normal_error(g, t)
        r.add(f"{w}: vertex normal against the exact one", f"mean {errors[w].mean():.2f}°, "
              f"max {errors[w].max():.2f}°", f"error_{w}", [float(errors[w].mean()), float(errors[w].max())])
        r.add(f"{w}: normal Phong lit each pixel with against the exact one there",
              f"mean {pixel.mean():.2f}°", f"pixel_{w}", float(pixel.mean()))
    top = max(float(e.max()) for e in errors.values())
    g.renderer.load(_with(scene, normals="computed", weighting="uniform"))
    panels.append(Panel("vertex", "one vertex: its faces' N̂ (blue), their sum normalised (red), "
                        "the exact normal (green)", one_vertex(g, scene, g.picture(scene, "flat"))))
    for w in WEIGHTINGS:
        g.renderer.load(_with(scene, normals="computed", weighting=w))
        panels.append(Panel(w, f"{w}" + (" (the slide's)" if w == "uniform" else "") +
                            f": each vertex's error, black 0 to white {top:.1f}°",
                            vertex_heat(g, images[w], errors[w], top)))
    corner = {}
    for w in ("uniform", "angle"):
        s = fan_cube(scene, w)
        g.renderer.load(s)
        mesh = g.renderer.meshes[0]
        k = np.argmin(np.linalg.norm(mesh.positions - 1.0, axis=1))
        corner[w] = float(angular_error_deg(mesh.normals[k:k + 1], np.ones((1, 3)))[0])
        panels.append(Panel(f"fan-{w}", f"{w}: a corner shared by 8 + 1 + 1 triangles, "
                            f"{corner[w]:.0f}° off the diagonal", g.picture(s, "phong"),
                            wrong=w == "uniform"))
    r.panels = panels
    r.caption = ("The normal of a vertex shared by n triangles: N = N̂1 + … + N̂n, normalised (uniform "
                 "weighting, the slide's), beside weighting each face by its area or by its angle at "
                 "the vertex. On a coarse UV sphere they differ by fractions of a degree; where one side "
                 "of a corner has many triangles (the cube's fanned top), uniform weighting leans the "
                 "normal towards it and angle weighting does not.")
    r.reference = ("the exact sphere's normal: at each vertex, and at each pixel's own surface point "
                   "(so the facets' position error is left out); the cube corner's diagonal")
    r.measures = "angles between normals, in degrees"
    r.sampling = multisampled(PICTURE_SAMPLES, "the error maps (their pixels are measured normals)")
    r.add("fan cube: the corner's normal off the diagonal, uniform / angle",
          f"{corner['uniform']:.1f}° / {corner['angle']:.1f}°", "fan_corner", corner)
    return r


def normal_source(g: Gallery, scene: Scene) -> Result:
    born, computed = _with(scene, normals="auto"), _with(scene, normals="computed")
    err = _normal_error(g, computed)
    g.renderer.load(born)
    mesh = g.renderer.meshes[0]
    r = Result([Panel("buffer", "the vertex buffer: each vertex's position and normal",
                      vertex_buffer(mesh.positions, mesh.normals, (2 * g.size[0], g.size[1])))],
               "Where the normal comes from: some models are born with their normals (a sphere, a "
               "cylinder, a parametric surface sampled); otherwise they are computed from the faces once, "
               "before drawing, and sent as a per-vertex attribute, like the positions. The pipeline "
               "never computes them.")
    r.reference = "the exact sphere's normal at each vertex, and at each pixel's own surface point"
    r.measures = "angles between normals, in degrees (the facets' position error left out)"
    pixels = {}
    for name, s, label in (("born", born, "normals born with the model (analytic)"),
                           ("computed", computed, "normals computed from the faces (angle-weighted)")):
        t = g.targets(s, "phong")
        pixels[name] = (t, pixel_normal_error(g, t))
        r.panels.append(Panel(name, label, t.color))
        r.add(f"{name}: normal Phong lit each pixel with against the exact one there",
              f"mean {pixels[name][1].mean():.2f}°, max {pixels[name][1].max():.2f}°", f"pixel_{name}",
              float(pixels[name][1].mean()))
    t = pixels["computed"][0]
    top = max(float(pixels["computed"][1].max()), 1e-3)
    angle = np.zeros(t.covered.shape)
    angle[t.covered] = pixels["computed"][1]
    r.panels.append(Panel("difference", f"computed normals' error per pixel, black 0 to white {top:.1f}°",
                          heat(angle, t.covered, top)))
    r.add("angle between computed and analytic vertex normals",
          f"mean {err.mean():.3f}°, max {err.max():.3f}°", "angle", [float(err.mean()), float(err.max())])
    return r


def peak(color: np.ndarray, mask: np.ndarray) -> int:
    """A white highlight's peak over `mask` in 8-bit levels: the largest of each pixel's least
    channel (white light lifts all three; a coloured material's diffuse only some)."""
    return int(color[mask].min(axis=-1).max()) if mask.any() else 0


def renormalisation(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    right = g.targets(scene, "phong")
    wrong = g.demonstration(scene, NAIVE)
    e_right = image_error(right.color, right.covered, ref)
    e_wrong = image_error(wrong.color, wrong.covered, ref)
    mask = erode(right.covered & wrong.covered)
    diff = (right.color.astype(int) - wrong.color.astype(int)).max(axis=-1)
    length = np.linalg.norm(wrong.normal[..., :3].astype(np.float64), axis=-1)
    row = g.size[1] // 2
    x = np.flatnonzero(mask[row])
    plot = line_plot([Series("|N| of the interpolated normal", x, length[row, x])],
                     (2 * g.size[0], g.size[1]), "|N| along the middle row: 1 at the vertices, "
                     "shorter inside each face", "pixel column", "|N|", (0.9, 1.0))
    top = 24  # the darkening (a few levels) shows; the highlight's loss saturates white
    r = Result([Panel("unnormalised", "raw interpolated N in pow(max(N·H, 0), n)", wrong.color, wrong=True),
                Panel("phong", "Phong: N renormalised, then lit", right.color),
                Panel("analytic", "the exact sphere (ray cast)", ref.color),
                Panel("difference", f"Phong − naive: black 0, white ≥ {top} levels",
                      heat(np.abs(diff), mask, top)),
                Panel("length", "|N| across the faces (measured)", plot)],
               "Phong shading (Bui-Tuong Phong, 1973): interpolate the normal, renormalise it, then "
               "light. Two unit normals interpolated give a shorter one: without renormalising, each "
               "face darkens towards its middle and the highlight comes out dim and faceted. Phong "
               "shading (a shading) is not the Phong lighting model (an illumination model).")
    r.reference = "the exact sphere, ray cast in float64 (app/reference/raycast.py)"
    r.measures = ("highlight peak: the largest least channel on the sphere; darkening: Phong minus the "
                  "naive program per pixel; |N|: the length of the normal the naive program lit with")
    peaks = {"phong": peak(right.color, mask), "naive": peak(wrong.color, mask),
             "exact": peak(ref.color, erode(ref.covered))}
    r.add("highlight peak: exact / Phong / naive", f"{peaks['exact']} / {peaks['phong']} / "
          f"{peaks['naive']} levels", "peaks", peaks)
    r.add("darkening without renormalisation (mean / largest)",
          f"{diff[mask].mean():.1f} / {diff[mask].max()} levels", "darker", float(diff[mask].mean()))
    r.add("|N| of the raw interpolated normal (least / mean)",
          f"{length[mask].min():.3f} / {length[mask].mean():.3f}", "length",
          [float(length[mask].min()), float(length[mask].mean())])
    r.add("error against the exact sphere: Phong / naive", f"{e_right.mean:.2f} / {e_wrong.mean:.2f} "
          "levels (mean)", "error_right", e_right.mean)
    r.values["error_wrong"] = e_wrong.mean
    return r


def small_highlight(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    inner = erode(ref.covered)
    r = Result([], "Gouraud against Phong on a coarse mesh with a high specular exponent: Gouraud "
               "lights only the vertices, so a highlight smaller than a face is missed or smeared; "
               "Phong lights every fragment and finds it. Gouraud is cheaper (one evaluation per "
               "vertex), Phong better, especially for small highlights.")
    r.reference = "the exact sphere, ray cast in float64 (app/reference/raycast.py)"
    r.measures = ("the highlight's peak (the largest of each pixel's least channel), the image error, "
                  "the renderer's count of lighting evaluations (the cost; figure 16 sweeps it), and the "
                  f"frame time at {FRAGMENT_BOUND[0]}x{FRAGMENT_BOUND[1]}, where fragments decide it")
    peaks = {"exact": peak(ref.color, inner)}
    for mode in ("gouraud", "phong"):
        t = g.targets(scene, mode)
        e = image_error(t.color, t.covered, ref)
        peaks[mode] = peak(t.color, inner & t.covered)
        r.panels.append(Panel(mode, f"{mode.capitalize()}: highlight peak {peaks[mode]}", t.color))
        r.add(f"{mode}: error against the exact sphere", e.text(), f"error_{mode}", e.mean)
        r.add(f"{mode}: lighting evaluations per frame", f"{g.stats.evaluations} (one per {g.stats.per}"
              + (" and side)" if mode == "gouraud" and scene.render.two_sided else ")"),
              f"evaluations_{mode}", g.stats.evaluations)
    r.panels.append(Panel("analytic", f"the exact sphere: peak {peaks['exact']}", ref.color))
    r.add("the highlight's peak: exact / Phong / Gouraud",
          f"{peaks['exact']} / {peaks['phong']} / {peaks['gouraud']} levels", "peaks", peaks)
    for mode in ("gouraud", "phong"):
        spread = g.frame_spread(scene, mode)
        r.add(f"{mode}: frame at {FRAGMENT_BOUND[0]}x{FRAGMENT_BOUND[1]} (draw + glFinish)", spread.text(),
              f"ms_{mode}", spread.median)
    return r


def crease_truth(g: Gallery, scene: Scene, smooth) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel: the equation at the smooth render's points with the flat render's face
    normal (the scene's objects share the first one's material), and where both cover."""
    flat = g.targets(scene, "flat")
    frame = g.renderer.frame(None, g.size[0] / g.size[1])
    both = flat.covered & smooth.covered
    truth = np.array(smooth.color)
    truth[both] = to_8bit(shade(smooth.position[both, :3], flat.normal[both, :3], frame.lights,
                                scene.objects[0].material))
    return truth, both


def edge_error(g: Gallery, scene: Scene, crease: float):
    s = copy.copy(scene)
    s.objects = [copy.copy(o) for o in scene.objects]
    for o in s.objects:
        o.normals, o.crease_angle = "computed", crease
    smooth = g.targets(s, "phong")
    vertices = sum(len(m.positions) for m in g.renderer.meshes)
    truth, both = crease_truth(g, s, smooth)
    mask = erode(both)
    diff = np.abs(smooth.color.astype(int) - truth.astype(int)).max(axis=-1)[mask]
    return smooth.color, vertices, float(diff.mean()), int(diff.max())


def fandisk_path() -> Path:
    """The bundled fandisk.obj (assets/meshes, app.resources.bundled_meshes)."""
    return bundled_meshes() / "fandisk.obj"


def real_edges(g: Gallery, scene: Scene) -> Result:
    r = Result([], "Gouraud and Phong are for smooth surfaces: they remove the false edges, but "
               "also the real ones. Averaging the normals across a crease (wrong) rounds the cube and "
               "the cylinder's rim; the fix is to duplicate the vertices at the creases, each copy with "
               "the normal of its own side. On fandisk.obj (shipped in assets/meshes) a crease angle of "
               "180° rounds every edge; 10° and 40° keep them.")
    r.reference = ("the float64 equation at each pixel with the true face normal there (exact for the "
                   "cube and the cylinder's rim; on fandisk.obj only on its flat parts)")
    r.measures = "the mean error against that, in 8-bit levels, and the vertices each choice needs"
    for crease, name, label, wrong in ((180.0, "averaged", "normals averaged across the creases", True),
                                       (30.0, "duplicated", "vertices duplicated at creases > 30°", False)):
        image, vertices, mean, worst = edge_error(g, scene, crease)
        r.panels.append(Panel(name, f"{label}, {vertices} vertices", image, wrong=wrong))
        r.add(f"{name}: vertices", str(vertices), f"vertices_{name}", vertices)
        r.add(f"{name}: error against face-normal truth", f"mean {mean:.2f}, max {worst} levels",
              f"error_{name}", mean)
    _fandisk(g, scene, r)
    return r


def _fandisk(g: Gallery, scene: Scene, r: Result) -> None:
    path = fandisk_path()
    s = copy.copy(scene)
    base = copy.copy(scene.objects[0])
    base.mesh, base.base_dir, base.params = str(path), path.parent, {}
    base.translate, base.rotate, base.scale = np.zeros(3), np.array([30.0, -40.0, 0.0]), np.ones(3)
    s.objects = [base]
    s.camera = None
    g.renderer.load(s)
    s.camera = copy.deepcopy(g.renderer.scene_camera)  # framed to fit its vertices
    for crease in (10.0, 40.0, 180.0):
        image, vertices, mean, _ = edge_error(g, s, crease)
        r.panels.append(Panel(f"fandisk-{int(crease)}", f"fandisk.obj, crease {crease:g}°, "
                              f"{vertices} vertices", image, wrong=crease == 180.0))
        r.add(f"fandisk, crease {crease:g}°: error against face-normal truth", f"mean {mean:.2f} levels",
              f"fandisk_{int(crease)}", mean)


def weighting_live(scene: Scene) -> LiveSpec:
    """The three weightings of the face normals around a vertex (the file's: uniform), then the
    fanned cube corner with uniform and angle weighting."""
    variants = [changed(scene, f"{w} weighting", weighting=w) for w in WEIGHTINGS]
    variants += [Variant(f"fanned cube corner, {w} weighting", fan_cube(scene, w))
                 for w in ("uniform", "angle")]
    return LiveSpec(variants, "weighting", default=list(WEIGHTINGS).index(scene.objects[0].weighting))


def source_live(scene: Scene) -> LiveSpec:
    return LiveSpec([changed(scene, "normals born with the model", normals=scene.objects[0].normals),
                     changed(scene, "normals computed from the faces", normals="computed")],
                    "where the normals come from")


def renormalisation_live(scene: Scene) -> LiveSpec:
    """Icospheres of 20, 80 and 320 faces (the file's: 80), and the naive program as a switch."""
    variants = [changed(scene, f"icosphere, {20 * 4 ** k} faces", {"subdivisions": k}) for k in (0, 1, 2)]
    return LiveSpec(variants, "tessellation", ("renormalise off: raw N in pow(max(N·H, 0), n)", NAIVE),
                    default=int(scene.objects[0].params.get("subdivisions", 1)))


def crease_live(scene: Scene) -> LiveSpec:
    """The cube and cylinder with normals averaged across every edge, split at 30° (the
    file's), and at 5°, below the 7.5° between the cylinder's sides: faceted again."""
    return LiveSpec([changed(scene, f"crease angle {a:g}°" + (": averaged" if a == 180 else ""),
                             normals="computed", crease_angle=a) for a in (180.0, 30.0, 5.0)],
                    "crease angle", default=1, shininess=False)
