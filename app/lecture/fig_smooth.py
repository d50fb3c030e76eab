"""Figures 8-13: smooth shading — Gouraud, vertex normals, their source, Phong and
renormalisation, the small highlight, and the real edges smooth shading removes."""

import copy
from pathlib import Path

import numpy as np

from app.geometry.normals import WEIGHTINGS, angular_error_deg
from app.lecture.gallery import Gallery, erode, image_error
from app.lecture.live import LiveSpec, changed
from app.lecture.plots import Series, heat, line_plot
from app.lecture.result import Panel, Result
from app.reference.lighting import shade, to_8bit
from app.resources import bundled_meshes
from app.scene.contract import Scene

# A demonstration program: Phong's vertex stage, a fragment stage that forgets to renormalise
# and uses the naive pow(max(N·H, 0), n) (shaders/lecture/phong_naive.frag).
NAIVE = {"vertex_shader": "phong.vert", "fragment_shader": "lecture/phong_naive.frag"}


def gouraud(g: Gallery, scene: Scene) -> Result:
    panels, counts = [], {}
    for mode, label in (("flat", "flat: lit once per face"),
                        ("gouraud", "Gouraud: lit at the 3 vertices, colour interpolated"),
                        ("phong", "Phong: lit at every fragment")):
        panels.append(Panel(mode, label, g.render(scene, mode)))
        counts[mode] = g.stats
    r = Result(panels, "Gouraud shading (Henri Gouraud, 1971): apply the lighting at the 3 "
               "vertices of each triangle, then interpolate the colour across it. Lighting needs a "
               "normal, and a normal is defined for a face: for a vertex it must come from "
               "somewhere (figures 9 and 10).")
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


def vertex_normals(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    panels = []
    r = Result([], "")
    for w in WEIGHTINGS:
        s = _with(scene, normals="computed", weighting=w)
        err = _normal_error(g, s)
        t = g.targets(s, "phong")
        panels.append(Panel(w, f"{w} weighting" + (" (the slide's)" if w == "uniform" else ""), t.color))
        r.add(f"{w}: angular error against the analytic normal",
              f"mean {err.mean():.3f}°, max {err.max():.3f}°", f"error_{w}", [float(err.mean()),
                                                                             float(err.max())])
        r.add(f"{w}: image error against the exact sphere",
              image_error(t.color, t.covered, ref).text(), f"image_{w}",
              image_error(t.color, t.covered, ref).mean)
    panels.append(Panel("analytic", "the exact sphere (ray cast)", ref.color))
    r.panels = panels
    r.caption = ("The normal of a vertex shared by n triangles: N = N̂1 + N̂2 + … + N̂n, then "
                 "normalised (uniform weighting, the slide's), beside weighting each face by its area or "
                 "by its angle at the vertex, on an irregular mesh (a coarse UV sphere: thin triangles "
                 "at the poles, wide ones at the equator). The numbers say which comes closest.")
    return r


def normal_source(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    born, computed = _with(scene, normals="auto"), _with(scene, normals="computed")
    err = _normal_error(g, computed)
    r = Result([], "Where the normal comes from: some models are born with their normals "
               "(a sphere, a cylinder, a parametric surface sampled); otherwise they are computed from "
               "the faces as a pre-processing step and sent as a per-vertex attribute, like positions. "
               "On a coarse mesh the image error is dominated by the facets' positions, so the "
               "normals' source changes it little (the numbers say by how much, and which way).")
    for name, s, label in (("born", born, "normals born with the model (analytic)"),
                           ("computed", computed, "normals computed from the faces (angle-weighted)")):
        t = g.targets(s, "phong")
        e = image_error(t.color, t.covered, ref)
        r.panels.append(Panel(name, label, t.color))
        r.add(f"image error against the exact sphere, {name}", e.text(), f"image_{name}", e.mean)
    r.panels.append(Panel("analytic", "the exact sphere (ray cast)", ref.color))
    r.add("angle between computed and analytic vertex normals",
          f"mean {err.mean():.3f}°, max {err.max():.3f}°", "angle", [float(err.mean()), float(err.max())])
    return r


def peak(color: np.ndarray, mask: np.ndarray) -> int:
    """The brightest channel over `mask`: a highlight's peak in 8-bit levels."""
    return int(color[mask].max()) if mask.any() else 0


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
    r.measures = ("highlight peak: the brightest channel on the sphere; darkening: Phong minus the "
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
    r = Result([], "Gouraud against Phong on a coarse mesh with a high specular exponent: Gouraud "
               "lights only the vertices, so it misses or smears a highlight smaller than a face; "
               "Phong lights every fragment and finds it. Gouraud is much cheaper (one evaluation "
               "per vertex), Phong better, especially for small highlights.")
    for mode in ("gouraud", "phong"):
        t = g.targets(scene, mode)
        e = image_error(t.color, t.covered, ref)
        ms = g.frame_ms(scene, mode)
        r.panels.append(Panel(mode, mode.capitalize(), t.color))
        r.add(f"{mode}: error against the exact sphere", e.text(), f"error_{mode}", e.mean)
        r.add(f"{mode}: frame time (draw + glFinish, median)", f"{ms:.3f} ms", f"ms_{mode}", ms)
    r.panels.append(Panel("analytic", "the exact sphere (ray cast)", ref.color))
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
               "the normal of its own side (right). Error: against the equation with the true face "
               "normal at each pixel (exact for the cube and the cylinder's rim; on fandisk.obj, "
               "whose curved parts are meant smooth, only on its flat parts).")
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
    """The three weightings of the face normals around a vertex (the file's: uniform)."""
    return LiveSpec([changed(scene, f"{w} weighting", weighting=w) for w in WEIGHTINGS], "weighting",
                    default=list(WEIGHTINGS).index(scene.objects[0].weighting))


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
