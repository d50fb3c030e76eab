"""`bench auto`'s check of the local bound on the lecture's failure cases.

Each case is a scene where a cheap candidate keeps the mean ꟻLIP inside the default
budget but fails where one looks: a close shiny sphere whose highlight Gouraud loses
(lecture figure 12, at its n = 200 and at n = 512), flat facets under a point light
(a floor, and lecture figure 5's sphere) and under a spot light (the bundled scene's
floor, lecture figure 3's plane), and the dimples of a decimated smooth mesh (torus.STL,
quadknot.obj). For every candidate inside the mean budget it records the worst tile
and whether the default local bound rejects it; FAILING names the candidates judged to
show the failure by eye in the images this writes (failures.png: the reference, each
of them, and auto's choice), and auto's choice at the default budgets must show none.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from app.adaptive.choose import DEFAULT_BUDGET, DEFAULT_LOCAL_BUDGET
from app.adaptive.cost import CostModel
from app.adaptive.reference import alone
from app.adaptive.session import Session
from app.bench.auto_scenes import auto_scene, lecture_scene, shinier
from app.images import labelled_strip, write_png
from app.render.request import DrawRequest
from app.resources import bundled_meshes, default_scene_path
from app.scene.contract import Scene
from app.scene.parse import load_scene, parse_scene

SIZE = (320, 240)
# (case, mode, level): candidates inside the mean budget judged by eye to show the failure
FAILING = {
    ("highlight n=512", "gouraud", 3), ("highlight n=512", "gouraud", 4),
    ("highlight n=512", "flat", 3), ("highlight n=512", "flat", 4),
    ("highlight n=200", "gouraud", 3), ("highlight n=200", "gouraud", 4), ("highlight n=200", "flat", 4),
    ("facets, point light", "flat", 2), ("facets, spot light", "flat", 2),
    ("lecture 3 spot", "gouraud", 2),
    ("dimples torus.STL", "phong", 2), ("dimples quadknot", "phong", 3),
}


def cases() -> list[tuple[str, Scene]]:
    """The failure cases, each a one-object scene."""
    base = bundled_meshes()
    bundled = load_scene(default_scene_path())
    floor = parse_scene({
        "camera": {"eye": [0.0, 2.0, 3.5], "target": [0.0, 0.0, 0.0], "fov_y": 45.0, "near": 0.1,
                   "far": 20.0},
        "light": [{"type": "point", "position": [0.5, 1.2, 0.5], "diffuse": [0.9] * 3,
                   "specular": [0.6] * 3, "attenuation": [1.0, 0.3, 0.3]}],
        "object": [{"mesh": "plane", "scale": [2.5, 1.0, 2.5],
                    "material": {"diffuse": [0.6] * 3, "specular": [0.4] * 3, "shininess": 32.0}}]},
        source="<a floor under a close point light>")
    return [("highlight n=512", shinier(lecture_scene("12-small-highlight"), 512.0)),
            ("highlight n=200", lecture_scene("12-small-highlight")),
            ("facets, point light", floor),
            ("lecture 5 point", lecture_scene("05-flat-false-edges")),
            ("facets, spot light", replace(alone(bundled, bundled.objects[3]),
                                           source="<the bundled scene's floor>")),
            ("lecture 3 spot", lecture_scene("03-spotlight")),
            ("dimples torus.STL", auto_scene("torus.STL", 0.0, 64.0, base)),
            ("dimples quadknot", auto_scene("quadknot.obj", 0.0, 64.0, base))]


def failure_rows(ctx, model: CostModel, png: Path) -> dict:
    """Every case's candidates inside the mean budget, their worst tile, which the default
    bound rejects, and auto's choice; the summary lines, a Markdown table, and `png`."""
    rows, strips = [], []
    for case, scene in cases():
        session = Session(ctx, scene, SIZE, model)
        try:
            rows += _case_rows(case, session)
            chosen = session.decide().choices[0]
            pick = (chosen.mode, chosen.level)
            rows.append({"case": case, "mode": chosen.mode, "level": chosen.level, "lod": chosen.lod,
                         "mean": chosen.predicted_error, "local": chosen.predicted_local,
                         "auto": True, "failing": (case, *pick) in FAILING})
            strips.append(_strip(session, case, pick))
        finally:
            session.release()
    write_png(np.vstack(_padded(strips)), png, overwrite=True)
    return _summary(rows)


def _case_rows(case: str, session: Session) -> list[dict]:
    out = []
    for c in session.candidates(0):
        e = session.errors(0, c)
        if e["flip"] > DEFAULT_BUDGET:
            continue
        out.append({"case": case, "mode": c.mode, "level": c.level,
                    "lod": session.ladders[0][c.level].label, "mean": e["flip"], "local": e["local"],
                    "auto": False, "failing": (case, c.mode, c.level) in FAILING})
    return out


def _strip(session: Session, case: str, pick: tuple[str, int]) -> np.ndarray:
    """The reference, each failing candidate, and auto's choice, labelled."""
    images = {f"{case}: reference": session.reference(0).color}
    for key in sorted(k for k in FAILING if k[0] == case):
        images[f"{key[1]} {session.ladders[0][key[2]].label}"] = _render(session, key[1], key[2])
    images[f"auto: {pick[0]} {session.ladders[0][pick[1]].label}"] = _render(session, *pick)
    return labelled_strip(images)


def _render(session: Session, mode: str, level: int) -> np.ndarray:
    r = session.renderer(0, level)
    return r.render(DrawRequest(mode, SIZE, session.scene.camera)).color


def _padded(strips: list[np.ndarray]) -> list[np.ndarray]:
    width = max(s.shape[1] for s in strips)
    return [np.pad(s, ((0, 4), (0, width - s.shape[1]), (0, 0))) for s in strips]


def _summary(rows: list[dict]) -> dict:
    bound = DEFAULT_LOCAL_BUDGET
    failing = [r for r in rows if r["failing"] and not r["auto"]]
    caught = sum(r["local"] > bound for r in failing)
    passed = [r for r in rows if not r["failing"] and not r["auto"]]
    over = sum(r["local"] > bound for r in passed)
    picks = [r for r in rows if r["auto"]]
    bad = [r["case"] for r in picks if r["failing"]]
    lines = [f"- failure cases: the default local bound ({bound:g}) rejects {caught}/{len(failing)} "
             f"candidates that keep the mean inside {DEFAULT_BUDGET:g} but show the failure, and "
             f"{over}/{len(passed)} of the others inside the mean budget; auto's choice shows the "
             f"failure in {len(bad)}/{len(picks)} cases" + (f" ({', '.join(bad)})" if bad else "")]
    table = ["| case | candidate | mean ꟻLIP | worst tile | shows the failure | rejected by the "
             "default bound |", "|---|---|---:|---:|---|---|"]
    for r in rows:
        who = f"auto's choice: {r['mode']}, {r['lod']}" if r["auto"] else f"{r['mode']}, {r['lod']}"
        table.append(f"| {r['case']} | {who} | {r['mean']:.4f} | {r['local']:.3f} "
                     f"| {'yes' if r['failing'] else 'no'} | {'yes' if r['local'] > bound else 'no'} |")
    return {"rows": rows, "lines": lines, "table": table, "caught": caught, "failing": len(failing),
            "auto_failing": len(bad)}

