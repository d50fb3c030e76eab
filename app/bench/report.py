"""Writing a run: CSV as it goes, then JSON and a Markdown summary.

The CSV gets one row per cell the moment the cell is measured, flushed, so
an interrupted or killed run keeps everything it finished.
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
from pathlib import Path
from typing import TextIO

from app.bench.machine import SINGLE_SAMPLED, machine_lines
from app.errors import ShadelabError
from app.files import describe_os_error
from app.outputs import write_text_atomic

# The machine, in every row (`machine.cell_columns`): the same in all rows of a run.
MACHINE_FIELDS = ("gl_renderer", "gl_version", "cpu", "versions")
# Columns, in order; every cell row has exactly these keys.
FIELDS = (
    "mode", "faces", "vertices", "rings", "segments", "shininess", "width", "height", "pixels",
    "frames", "ms_median", "ms_p25", "ms_p75", "ms_min", "ms_max", "gpu_ms",
    "evaluations", "per", "fragments", "vertex_bytes", "index_bytes",
    "total_mean_abs", "total_max_abs", "total_psnr", "total_share_off", "total_flip",
    "object_mean_abs", "object_max_abs", "object_psnr", "object_share_off", "object_flip",
    "shading_mean_abs", "shading_max_abs", "shading_psnr", "shading_share_off", "shading_flip",
    "shading_pixels", "coverage_mismatch", *MACHINE_FIELDS,
)


class CsvLog:
    """cells.csv, written row by row; created with the first row, so a run that fails
    before measuring anything leaves no header-only file to block its rerun."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file: TextIO | None = None
        self._writer: csv.DictWriter | None = None
        self.rows = 0

    def write(self, row: dict) -> None:
        try:
            if self._file is None:
                self._file = self.path.open("x", newline="")  # prepare_out cleared the way
                self._writer = csv.DictWriter(self._file, fieldnames=FIELDS)
                self._writer.writeheader()
            self._writer.writerow({k: ("" if row.get(k) is None else row[k]) for k in FIELDS})
            self._file.flush()
            self.rows += 1
        except OSError as exc:  # a full disk, or the folder changed under the run
            if self.rows == 0 and self._file is not None:  # ours, and a header alone would
                self.close()                                   # only block the rerun
                self.path.unlink(missing_ok=True)
            raise ShadelabError(f"{self.path}: cannot write: {describe_os_error(exc)}") from None

    def close(self) -> None:
        if self._file is not None:
            with contextlib.suppress(OSError):  # write() has reported the error already
                self._file.close()
            self._file = None


def write_json(path: Path, meta: dict, rows: list[dict], recommendation: dict) -> None:
    """All cells with the run's metadata and recommendation, written atomically."""
    doc = {"meta": meta, "recommendation": recommendation, "cells": rows}
    write_text_atomic(path, json.dumps(doc, indent=1, allow_nan=False) + "\n", overwrite=True)


def _fmt(value: float | int | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}f}"


def faces_label(faces: int) -> str:
    """80, 1.5k, 25k, 500k, 1.0M."""
    if faces >= 999_500:
        return f"{faces / 1e6:.1f}M"
    if faces >= 10_000:
        return f"{faces / 1e3:.0f}k"
    if faces >= 1000:
        return f"{faces / 1e3:.1f}k"
    return str(faces)


def _per_shininess(rows: list[dict], key: str, digits: int) -> str:
    return " / ".join(_fmt(r[key], digits) for r in sorted(rows, key=lambda r: r["shininess"]))


def size_table(rows: list[dict]) -> list[str]:
    """One Markdown table of one image size: a line per (faces, mode)."""
    shininess = sorted({r["shininess"] for r in rows})
    ns = "/".join(f"{s:g}" for s in shininess)
    lines = [f"| faces | mode | ms median [p25–p75] | evaluations | buffers KiB "
             f"| ꟻLIP total (n={ns}) | ꟻLIP object (n={ns}) | ꟻLIP shading (n={ns}) "
             f"| max err shading (n={ns}) |",
             "|---:|---|---:|---:|---:|---|---|---|---|"]
    groups: dict[tuple[int, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["faces"], r["mode"]), []).append(r)
    for (faces, mode), group in sorted(groups.items()):
        first = group[0]
        kib = (first["vertex_bytes"] + first["index_bytes"]) / 1024
        lines.append(
            f"| {faces_label(faces)} | {mode} | {first['ms_median']:.1f} "
            f"[{first['ms_p25']:.1f}–{first['ms_p75']:.1f}] | {first['evaluations']:,} | {kib:,.0f} "
            f"| {_per_shininess(group, 'total_flip', 3)} | {_per_shininess(group, 'object_flip', 3)} "
            f"| {_per_shininess(group, 'shading_flip', 3)} "
            f"| {_per_shininess(group, 'shading_max_abs', 0)} |")
    return lines


def summary_markdown(meta: dict, rows: list[dict], recommendation: dict) -> str:
    """The run as Markdown: machine, method, recommendation, one table per size."""
    plan = meta["plan"]
    status = ("complete" if meta["complete"]
              else f"interrupted: {len(rows)} of {meta['cells_planned']} cells done")
    lines = [f"# shadelab bench: {plan['name']} run ({status}, {meta['seconds']:.0f} s)", "",
             *machine_lines(meta["machine"]), "",
             f"Frame time: wall clock of clear + draw + `ctx.finish()`, median of {plan['frames']} "
             f"frames after {plan['warmup']} warm-up, modes interleaved frame by frame. "
             f"{meta['timing_note']} GPU timer queries: {meta['gpu_timer']['reason']}.", "",
             "Errors against the float64 ray-cast reference, 8-bit: *total* over the whole "
             "image, *object* over the pixels either image covers (the total less the background "
             "both agree on), *shading* over pixels both images cover, silhouette band excluded. "
             "Frame times on a shared machine: compare them as ratios within one run.", "",
             SINGLE_SAMPLED, "",
             "## Recommendation", "", *recommendation["lines"], ""]
    for width, height in plan["sizes"]:
        here = [r for r in rows if (r["width"], r["height"]) == (width, height)]
        if here:
            lines += [f"## {width}x{height}", "", *size_table(here), ""]
    return "\n".join(lines)
