"""Figures 14-16: which matrices the normal gets, and where the equation runs."""

import numpy as np

from app.lecture.diagrams import circle_under_projection
from app.lecture.gallery import FRAGMENT_BOUND, Gallery, erode, image_error
from app.lecture.live import LiveSpec, Variant
from app.lecture.plots import Series, line_plot
from app.lecture.result import Panel, Result
from app.scene.contract import MODES, Scene

# Demonstration programs (shaders/lecture/): wrong on purpose, drawn only by the gallery.
BY_PROJECTION = {"vertex_shader": "lecture/normals_by_projection.vert",
                 "fragment_shader": "phong.frag"}
BY_MODEL_VIEW = {"vertex_shader": "lecture/normals_by_modelview.vert",
                 "fragment_shader": "phong.frag"}
WHERE = {"flat": "vertex shader, once per face (its own provoking vertex)",
         "gouraud": "vertex shader, once per vertex (per side)",
         "phong": "fragment shader, once per fragment"}


def normal_angle(normal: np.ndarray, covered: np.ndarray, ref) -> float:
    """Mean degrees between the normals a render used and the exact surface's, inside both."""
    mask = erode(covered & ref.covered)
    a, b = normal[mask, :3].astype(np.float64), ref.normal[mask]
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    return float(np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0))).mean())


def _right_and_wrong(g: Gallery, scene: Scene, stages: dict, wrong_label: str,
                     right_label: str, caption: str) -> Result:
    ref = g.reference(scene)
    wrong = g.demonstration(scene, stages)
    right = g.targets(scene, "phong")
    r = Result([Panel("wrong", wrong_label, wrong.color, wrong=True),
                Panel("right", right_label, right.color),
                Panel("analytic", "the exact surface (ray cast)", ref.color)], caption)
    r.reference = "the exact surface, ray cast in float64 (app/reference/raycast.py)"
    r.measures = ("the mean angle between the normal each program lit with and the exact one, and the "
                  "image error against the ray cast")
    for name, t in (("right", right), ("wrong", wrong)):
        e = image_error(t.color, t.covered, ref)
        r.add(f"{name}: error against the exact surface", e.text(), f"error_{name}", e.mean)
        angle = normal_angle(t.normal, t.covered, ref)
        r.add(f"{name}: mean angle between the normal used and the exact one", f"{angle:.2f}°",
              f"angle_{name}", angle)
    return r


def no_projection(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    right = g.targets(scene, "phong")
    unflipped = g.demonstration(scene, BY_PROJECTION, {"NO_Z_FLIP": True})
    flipped = g.demonstration(scene, BY_PROJECTION)
    obj, cam = scene.objects[0], scene.camera
    centre = (float(obj.translate[0] - cam.eye[0]), float(obj.translate[2] - cam.eye[2]))
    diagram, worst = circle_under_projection((2 * g.size[0], g.size[1]), centre, float(obj.scale[0]),
                                             cam.fov_y, cam.near, cam.far)
    r = Result([Panel("diagram", "a circle's normals before and after a perspective projection", diagram),
                Panel("right", "normals × model-view only: lit in eye space", right.color),
                Panel("wrong", "normals × the projection too, its z flip undone", unflipped.color,
                      wrong=True),
                Panel("flipped", "…and with the projection's z flip: turned away from the eye",
                      flipped.color, wrong=True),
                Panel("analytic", "the exact sphere (ray cast)", ref.color)],
               "Normals get the model-view matrix, not the projection: that is why the two are kept "
               "apart. The model-view keeps angles; the projection does not, so a normal pushed "
               "through it leaves the surface's perpendicular — most off the view's centre and "
               "under a wide field of view (here 90°).")
    r.reference = "the exact sphere, ray cast in float64 (app/reference/raycast.py)"
    r.measures = ("the mean angle between the normal each program lit with and the exact sphere's, "
                  "and the image error against the ray cast")
    for name, t in (("right", right), ("wrong", unflipped), ("flipped", flipped)):
        e = image_error(t.color, t.covered, ref)
        angle = normal_angle(t.normal, t.covered, ref)
        r.add(f"{name}: mean angle to the exact normal / image error",
              f"{angle:.1f}° / {e.mean:.1f} levels", f"angle_{name}", angle)
        r.values[f"error_{name}"] = e.mean
    r.add("diagram: largest angle between J·n and the true normal of the projected circle",
          f"{worst:.1f}°", "diagram_angle", worst)
    return r


def normal_matrix(g: Gallery, scene: Scene) -> Result:
    return _right_and_wrong(
        g, scene, BY_MODEL_VIEW, "normals multiplied by the model-view M",
        "normals multiplied by the normal matrix (M⁻¹)ᵀ",
        "Is a surface's normal still one after an affine transformation? No. For a tangent t' = Mt "
        "and n'ᵀt' = 0 we need n' = Kn with KᵀM = I, so K = (M⁻¹)ᵀ: the inverse transpose of the "
        "upper 3x3 of the model-view. A sphere scaled non-uniformly into an ellipsoid shows it.")


PER = {"flat": "face", "gouraud": "vertex and side", "phong": "covered pixel"}
COST_SWEEP = ((8, 5), (16, 9), (32, 17), (64, 33), (128, 65), (256, 129))  # 64 to 65,536 faces


def evaluation_sweep(g: Gallery, scene: Scene) -> tuple[np.ndarray, dict[str, list[int]]]:
    """Faces and, per mode, the lighting evaluations of one frame of the figure's sphere at
    each COST_SWEEP tessellation (the renderer's own counts)."""
    obj = scene.objects[0]
    params = obj.params
    faces, counts = [], {m: [] for m in MODES}
    try:
        for segments, rings in COST_SWEEP:
            obj.params = {**params, "segments": segments, "rings": rings}
            for mode in MODES:
                g.render(scene, mode)
                counts[mode].append(g.stats.evaluations)
            faces.append(g.stats.faces)
    finally:
        obj.params = params
    return np.array(faces), counts


def where_computed(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    sides = 2 if scene.render.two_sided else 1
    r = Result([], "Where is the lighting computed? The same equation and scene in a different stage: "
               "flat in the vertex shader once per face, Gouraud in the vertex shader once per vertex "
               f"({'twice, front and back, since the scene is lit on both sides' if sides == 2 else 'once'}"
               "), Phong in the fragment shader once per covered pixel. Gouraud's cost grows with the "
               "vertices, Phong's with the pixels the object covers.")
    r.reference = "the exact sphere, ray cast in float64 (app/reference/raycast.py), for the error"
    r.measures = ("the renderer's count of lighting evaluations per frame; frame times at "
                  f"{FRAGMENT_BOUND[0]}x{FRAGMENT_BOUND[1]} (median and quartiles); the error against "
                  "the exact sphere")
    for mode in MODES:
        t = g.targets(scene, mode)
        s = g.stats
        e = image_error(t.color, t.covered, ref)
        r.panels.append(Panel(mode, f"{mode.capitalize()}: {s.evaluations} evaluations", t.color))
        r.add(f"{mode}: where the equation runs", WHERE[mode], f"where_{mode}", WHERE[mode])
        r.add(f"{mode}: evaluations per frame", f"{s.evaluations} (one per {s.per}"
              + (", per side" if mode == "gouraud" and sides == 2 else "") + ")",
              f"evaluations_{mode}", s.evaluations)
        r.add(f"{mode}: error against the exact sphere", e.text(), f"error_{mode}", e.mean)
    r.values.update(faces=g.stats.faces, vertices=g.stats.vertices)
    faces, counts = evaluation_sweep(g, scene)
    plot = line_plot([Series(f"{m}: one per {PER[m]}", np.log10(faces), np.log10(counts[m])) for m in MODES],
                     (2 * g.size[0], g.size[1]), "lighting evaluations per frame against faces (log-log)",
                     "log10 faces", "log10 evaluations", (1.5, 6.0))
    r.panels.append(Panel("cost", "evaluations against tessellation, at this image size", plot))
    r.values["sweep"] = {"faces": faces.tolist(), **counts}
    for mode in MODES:
        spread = g.frame_spread(scene, mode)
        r.add(f"{mode}: frame at {FRAGMENT_BOUND[0]}x{FRAGMENT_BOUND[1]} (draw + glFinish)", spread.text(),
              f"ms_{mode}", spread.median)
    return r


def projection_live(scene: Scene) -> LiveSpec:
    return LiveSpec([Variant("", scene)], toggle=("normals × the projection too (z flip undone)",
                                                  BY_PROJECTION, {"NO_Z_FLIP": True}))


def normal_matrix_live(scene: Scene) -> LiveSpec:
    return LiveSpec([Variant("", scene)], toggle=("inverse transpose off: normals × M", BY_MODEL_VIEW))
