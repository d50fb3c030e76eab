"""`shadelab bench peers`' report: the paired ratios per cell, the flat paths' crossover, the
overdraw per mode, and the Markdown tables (app/bench/peers.py times the peers)."""

from __future__ import annotations

import numpy as np

from app.bench.machine import machine_lines
from app.bench.report import faces_label

FLAT_PATHS_RATIO = "flat vertex path / geometry path"
# The ratios reported per cell: (label, numerator peer, denominator peer)
RATIOS = (("Phong / hand-written", "shadelab", "handwritten"), ("Phong / floor", "shadelab", "floor"),
          ("Phong / PyVista", "shadelab", "pyvista"), ("flat / Gouraud", "shadelab-flat", "shadelab-gouraud"),
          ("flat (geometry shader) / Gouraud", "shadelab-flat-geometry", "shadelab-gouraud"),
          (FLAT_PATHS_RATIO, "shadelab-flat", "shadelab-flat-geometry"),
          ("Phong / Phong unculled", "shadelab", "shadelab-unculled"))


def cell_ratios(rows: list[dict]) -> dict[str, dict[str, float]]:
    """Each of RATIOS whose two peers were timed: the per-round ratio's median and quartiles."""
    rounds = {r["peer"]: np.asarray(r["ms_rounds"], float) for r in rows if r.get("ms_rounds")}
    out = {}
    for label, top, bottom in RATIOS:
        if top in rounds and bottom in rounds and len(rounds[top]) == len(rounds[bottom]):
            ratio = rounds[top] / rounds[bottom]
            ratio = ratio[np.isfinite(ratio)]
            if len(ratio):
                p25, median, p75 = np.percentile(ratio, [25, 50, 75])
                out[label] = {"median": float(median), "p25": float(p25), "p75": float(p75)}
    return out


def flat_crossover(ratios: list[dict]) -> dict[str, int | None]:
    """Per size, the fewest faces from which the flat layout's vertex path beat the geometry
    shader (paired median < 1) at that and every larger face count measured; None where it
    did not at the largest. The renderer's fixed default (`flat_path="vertex"`) is checked
    against this; it times nothing at run time."""
    out: dict[str, int | None] = {}
    for size in dict.fromkeys(r["size"] for r in ratios):
        cells = sorted((r["faces"], r[FLAT_PATHS_RATIO]["median"]) for r in ratios
                       if r["size"] == size and FLAT_PATHS_RATIO in r)
        start = None
        for faces, median in reversed(cells):
            if not median < 1:
                break
            start = faces
        if cells:
            out[size] = start
    return out


def _crossover_lines(crossover: dict[str, int | None]) -> list[str]:
    if not crossover:
        return []
    texts = [f"{size}: from {faces_label(faces)} faces" if faces is not None
             else f"{size}: not at the largest face count measured" for size, faces in crossover.items()]
    return ["", "Flat path crossover (the vertex path's paired median below the geometry "
            "shader's at that face count and every larger one measured): " + "; ".join(texts) + "."]


def _evaluations(rows: list[dict], peer: str) -> str:
    row = next((r for r in rows if r["peer"] == peer and "evaluations" in r), None)
    return f"{row['evaluations']:,} per {row['per']}" if row else "–"


OVERDRAW_PEERS = ("shadelab", "shadelab-unculled", "shadelab-gouraud", "shadelab-flat")


def _overdraw(rows: list[dict], peer: str) -> str:
    """A peer's fragments per visible sample, as its renderer counted them."""
    row = next((r for r in rows if r["peer"] == peer and r.get("overdraw")), None)
    return f"{row['overdraw']:.2f}" if row else "–"


def peers_markdown(rows: list[dict], machine: dict) -> str:
    lines = ["# shadelab bench peers", "", *machine_lines(machine), "",
             "Wall time of one headless frame including readback to a numpy array; median "
             "[p25–p75].", "", "| size | faces | renderer | anti-aliasing | ms median [p25–p75] |",
             "|---|---:|---|---|---:|"]
    for r in rows:
        time_text = r.get("error") or (f"{r['ms_median']:.1f} [{r['ms_p25']:.1f}–{r['ms_p75']:.1f}]"
                                       if "ms_median" in r else "no frame timed")
        lines.append(f"| {r['size']} | {faces_label(r['faces'])} | {r.get('renderer', r['peer'])} "
                     f"| {r.get('aa', '–')} | {time_text} |")
    cells = list(dict.fromkeys((r["size"], r["faces"]) for r in rows))
    lines += ["", "Ratios of frame times drawn in the same round (paired), median [p25–p75]; "
              "flat's and Gouraud's lighting evaluations per frame.", "",
              "| size | faces | " + " | ".join(label for label, _, _ in RATIOS)
              + " | flat evaluations | Gouraud evaluations |",
              "|---|---:|" + "---:|" * (len(RATIOS) + 2)]
    overdraw = ["", "Fragments shaded per visible sample (overdraw), per mode; Phong unculled is "
                "Phong with culling off.", "",
                "| size | faces | Phong | Phong unculled | Gouraud | flat |",
                "|---|---:|---:|---:|---:|---:|"]
    for size, faces in cells:
        cell = [r for r in rows if (r["size"], r["faces"]) == (size, faces)]
        ratios = cell_ratios(cell)
        texts = [f"{q['median']:.2f} [{q['p25']:.2f}–{q['p75']:.2f}]" if (q := ratios.get(label)) else "–"
                 for label, _, _ in RATIOS]
        evaluations = [_evaluations(cell, peer) for peer in ("shadelab-flat", "shadelab-gouraud")]
        lines.append(f"| {size} | {faces_label(faces)} | " + " | ".join(texts + evaluations) + " |")
        overdraw.append(f"| {size} | {faces_label(faces)} | "
                        + " | ".join(_overdraw(cell, p) for p in OVERDRAW_PEERS) + " |")
    lines += overdraw
    lines += _crossover_lines(flat_crossover(
        [{"size": size, "faces": faces, **cell_ratios([r for r in rows if (r["size"], r["faces"])
                                                        == (size, faces)])} for size, faces in cells]))
    return "\n".join(lines) + "\n"
