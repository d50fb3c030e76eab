"""From the measured cells to a choice: the cheapest mode and tessellation within
an error budget, and where Gouraud stops being cheaper than Phong.
"""

from __future__ import annotations

from statistics import median

from app.bench.report import faces_label

Size = tuple[int, int]


def _by_size(rows: list[dict]) -> dict[Size, list[dict]]:
    out: dict[Size, list[dict]] = {}
    for r in rows:
        out.setdefault((r["width"], r["height"]), []).append(r)
    return out


def cheapest_within(rows: list[dict], budget: float, metric: str) -> dict | None:
    """The (mode, faces) whose error meets `budget` at every shininess measured, fastest first."""
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["mode"], r["faces"]), []).append(r)
    passing = [(max(r["ms_median"] for r in g), max(r[metric] for r in g), key)
               for key, g in groups.items() if all(r[metric] is not None and r[metric] <= budget for r in g)]
    if not passing:
        return None
    ms, error, (mode, faces) = min(passing)
    return {"mode": mode, "faces": faces, "ms": ms, "error": error}


def _best_error(rows: list[dict], metric: str) -> dict:
    best = min((r for r in rows if r[metric] is not None), key=lambda r: r[metric])
    return {"mode": best["mode"], "faces": best["faces"], "error": best[metric],
            "shininess": best["shininess"]}


def crossover(rows: list[dict], pixels: int) -> dict:
    """Per face count: Gouraud's and Phong's median time and evaluations, and the first
    face count from which Gouraud costs at least as much as Phong (None: never measured)."""
    table = []
    for faces in sorted({r["faces"] for r in rows}):
        g = [r for r in rows if r["faces"] == faces and r["mode"] == "gouraud"]
        p = [r for r in rows if r["faces"] == faces and r["mode"] == "phong"]
        if g and p:
            table.append({"faces": faces, "gouraud_ms": median(r["ms_median"] for r in g),
                          "phong_ms": median(r["ms_median"] for r in p),
                          "gouraud_evaluations": g[0]["evaluations"],
                          "phong_evaluations": p[0]["evaluations"]})
    by_time = next((t["faces"] for t in table if t["gouraud_ms"] >= t["phong_ms"]), None)
    by_evals = next((t["faces"] for t in table
                     if t["gouraud_evaluations"] >= t["phong_evaluations"]), None)
    return {"pixels": pixels, "by_time": by_time, "by_evaluations": by_evals, "table": table}


METRIC_NAMES = {"object_flip": "ꟻLIP over the object", "total_flip": "ꟻLIP over the whole image",
                "shading_flip": "ꟻLIP over the interior"}


def recommend(rows: list[dict], budget: float, metric: str = "object_flip") -> dict:
    """The recommendation as data plus the sentences that say it."""
    result: dict = {"budget": budget, "metric": metric, "sizes": {}, "lines": []}
    for (w, h), here in sorted(_by_size(rows).items()):
        pick = cheapest_within(here, budget, metric)
        cross = crossover(here, w * h)
        result["sizes"][f"{w}x{h}"] = {"cheapest": pick, "best": _best_error(here, metric),
                                       "crossover": cross}
        result["lines"] += [f"- **{w}x{h}**: {_pick_sentence(pick, here, budget, metric)}",
                            f"  {_crossover_sentence(cross, here)}"]
    return result


def _pick_sentence(pick: dict | None, rows: list[dict], budget: float, metric: str) -> str:
    name = METRIC_NAMES.get(metric, metric)
    if pick is None:
        best = _best_error(rows, metric)
        return (f"nothing measured meets {name} ≤ {budget:g} at every shininess; the most accurate "
                f"cell is {best['mode']} at {faces_label(best['faces'])} faces ({best['error']:.3f} "
                f"at n={best['shininess']:g})")
    return (f"for {name} ≤ {budget:g} at every shininess, the cheapest is **{pick['mode']} at "
            f"{faces_label(pick['faces'])} faces**: {pick['ms']:.1f} ms a frame, worst {name} "
            f"{pick['error']:.3f}")


def _crossover_sentence(cross: dict, rows: list[dict]) -> str:
    covered = max(r["fragments"] for r in rows)
    top = cross["table"][-1]["faces"] if cross["table"] else 0

    def where(faces: int | None) -> str:
        if faces is None:
            return f"not up to {faces_label(top)} faces (faces/pixels {top / cross['pixels']:.2f})"
        return (f"from {faces_label(faces)} faces (faces/pixels {faces / cross['pixels']:.2f}, "
                f"faces/covered {faces / covered:.2f})")

    sentence = (f"Gouraud stops being cheaper than Phong in time {where(cross['by_time'])}; "
                f"in lighting evaluations {where(cross['by_evaluations'])}.")
    if cross["table"]:
        last = cross["table"][-1]
        sentence += (f" At {faces_label(last['faces'])} faces Gouraud's frame takes "
                     f"{last['gouraud_ms'] / last['phong_ms']:.2f}x Phong's.")
    return sentence
