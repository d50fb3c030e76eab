"""From the measured cells to a choice: the cheapest mode and tessellation within
an error budget, and up to which face count Gouraud is cheaper than Phong.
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


def closest(rows: list[dict], metric: str) -> dict:
    """The (mode, faces) whose worst error over the shininess values is smallest, with that
    worst error: what missing the budget "at every shininess" means, not the best case."""
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        if r[metric] is not None:
            groups.setdefault((r["mode"], r["faces"]), []).append(r)
    worst = min((max(g, key=lambda r: r[metric]) for g in groups.values()), key=lambda r: r[metric])
    return {"mode": worst["mode"], "faces": worst["faces"], "error": worst[metric],
            "shininess": worst["shininess"]}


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
        result["sizes"][f"{w}x{h}"] = {"cheapest": pick, "closest": closest(here, metric),
                                       "crossover": cross}
        result["lines"] += [f"- **{w}x{h}**: {_pick_sentence(pick, here, budget, metric)}",
                            f"  {_crossover_sentence(cross, here)}"]
    return result


def _pick_sentence(pick: dict | None, rows: list[dict], budget: float, metric: str) -> str:
    name = METRIC_NAMES.get(metric, metric)
    if pick is None:
        near = closest(rows, metric)
        return (f"nothing measured meets {name} ≤ {budget:g} at every shininess; the closest is "
                f"{near['mode']} at {faces_label(near['faces'])} faces, whose worst case is "
                f"{near['error']:.3f} (at n={near['shininess']:g})")
    return (f"for {name} ≤ {budget:g} at every shininess, the cheapest is **{pick['mode']} at "
            f"{faces_label(pick['faces'])} faces**: {pick['ms']:.1f} ms a frame, worst {name} "
            f"{pick['error']:.3f}")


def _crossover_sentence(cross: dict, rows: list[dict]) -> str:
    covered = max(r["fragments"] for r in rows)
    top = cross["table"][-1]["faces"] if cross["table"] else 0

    def below(faces: int | None, what: str) -> str:
        if faces is None:
            return f"{what} at every face count measured (up to {faces_label(top)} faces)"
        return (f"{what} below {faces_label(faces)} faces and not from there on "
                f"({faces / cross['pixels']:.2f} faces per image pixel, "
                f"{faces / covered:.2f} per covered pixel)")

    sentence = (f"{below(cross['by_time'], 'Gouraud draws a frame faster than Phong')}. "
                f"{below(cross['by_evaluations'], 'It evaluates the lighting fewer times')}: "
                "once per vertex against once per covered pixel.")
    if cross["table"]:
        last = cross["table"][-1]
        sentence += (f" At {faces_label(last['faces'])} faces Gouraud's frame takes "
                     f"{last['gouraud_ms'] / last['phong_ms']:.2f}x Phong's.")
    return sentence
