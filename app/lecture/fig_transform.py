"""Figures 14-16: which matrices the normal gets, and where the equation runs."""

import numpy as np

from app.lecture.diagrams import circle_under_projection
from app.lecture.gallery import Gallery, erode, image_error
from app.lecture.live import LiveSpec, Variant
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


def where_computed(g: Gallery, scene: Scene) -> Result:
    ref = g.reference(scene)
    r = Result([], "Where is the lighting computed? The same equation and the same scene, run "
               "in a different stage: flat in the vertex shader once per face, Gouraud in the vertex "
               "shader per vertex, Phong in the fragment shader per fragment. Cost and error, "
               "measured in this run.")
    for mode in MODES:
        t = g.targets(scene, mode)
        s = g.stats
        e = image_error(t.color, t.covered, ref)
        ms = g.frame_ms(scene, mode)
        r.panels.append(Panel(mode, mode.capitalize(), t.color))
        r.add(f"{mode}: where the equation runs", WHERE[mode], f"where_{mode}", WHERE[mode])
        r.add(f"{mode}: evaluations per frame", str(s.evaluations), f"evaluations_{mode}", s.evaluations)
        r.add(f"{mode}: frame time (draw + glFinish, median)", f"{ms:.3f} ms", f"ms_{mode}", ms)
        r.add(f"{mode}: error against the exact sphere", e.text(), f"error_{mode}", e.mean)
    r.values.update(faces=g.stats.faces, vertices=g.stats.vertices)
    return r


def projection_live(scene: Scene) -> LiveSpec:
    return LiveSpec([Variant("", scene)], toggle=("normals × the projection too (z flip undone)",
                                                  BY_PROJECTION, {"NO_Z_FLIP": True}))


def normal_matrix_live(scene: Scene) -> LiveSpec:
    return LiveSpec([Variant("", scene)], toggle=("inverse transpose off: normals × M", BY_MODEL_VIEW))
