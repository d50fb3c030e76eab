"""The Pareto plot: error against frame time, one curve per mode (in tessellation
order), one panel per (image size, shininess), each point labelled with its face
count, and the Pareto front (the cells nothing beats in both) drawn behind."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from app.bench.report import faces_label
from app.outputs import write_atomic

_COLOURS = {"flat": "#1f77b4", "gouraud": "#2ca02c", "phong": "#d62728"}


_REGIONS = {"object_flip": "over the object", "total_flip": "over the image",
            "shading_flip": "over the interior"}


def pareto_front(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The (time, error) points no other point beats in both, fastest first."""
    front: list[tuple[float, float]] = []
    for x, y in sorted(points):
        if not front or y < front[-1][1]:
            front.append((x, y))
    return front


def pareto_plot(rows: list[dict], path: Path, budget: float, metric: str = "object_flip",
                write: Callable[[Path, Callable[[BinaryIO], None]], object] | None = None) -> Path:
    """Write the plot as PNG (matplotlib, an optional dependency: shadelab[bench]), atomically
    or through `write(path, writer)` (an output group's)."""
    from matplotlib.figure import Figure  # no pyplot: no global state, no GUI backend

    sizes = sorted({(r["width"], r["height"]) for r in rows})
    shininess = sorted({r["shininess"] for r in rows})
    fig = Figure(figsize=(4.2 * len(shininess), 3.6 * len(sizes)), layout="constrained")
    axes = fig.subplots(len(sizes), len(shininess), squeeze=False, sharey=True)
    for i, size in enumerate(sizes):
        for j, n in enumerate(shininess):
            here = [r for r in rows if (r["width"], r["height"]) == size and r["shininess"] == n]
            _panel(axes[i][j], here, budget, metric)
            axes[i][j].set_title(f"{size[0]}x{size[1]}, shininess {n:g}", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("median frame time (ms, log)")
    for row in axes:
        row[0].set_ylabel(f"mean FLIP {_REGIONS.get(metric, metric)} (log)")
    axes[0][0].legend(fontsize=8, loc="best")
    def save(f: BinaryIO) -> None:
        fig.savefig(f, format="png", dpi=110)
    if write is None:
        write_atomic(path, save, overwrite=True)
    else:
        write(path, save)
    return path


# Where each mode's face counts sit by its points (offset points, alignment): on three
# sides, so the modes' labels of one tessellation, often at one spot, do not overprint.
_LABEL_AT = {"flat": (3, 3, "left"), "gouraud": (3, -9, "left"), "phong": (-3, 3, "right")}


def _panel(ax, rows: list[dict], budget: float, metric: str) -> None:
    measured = [r for r in rows if r[metric] is not None]
    front = pareto_front([(r["ms_median"], max(r[metric], 1e-5)) for r in measured])
    if front:
        fx, fy = zip(*front, strict=True)
        ax.step(fx, fy, where="post", color="0.55", linewidth=3, alpha=0.35, zorder=0,
                label="Pareto front")
    for mode, colour in _COLOURS.items():
        # in tessellation order: the curve is the path of one mode as faces grow
        points = sorted((r["faces"], r["ms_median"], max(r[metric], 1e-5))
                        for r in measured if r["mode"] == mode)
        if not points:
            continue
        faces, x, y = zip(*points, strict=True)
        ax.plot(x, y, "o-", color=colour, label=mode, markersize=4, linewidth=1.2)
        for f, xi, yi in points:
            dx, dy, ha = _LABEL_AT[mode]
            ax.annotate(faces_label(f), (xi, yi), textcoords="offset points", xytext=(dx, dy),
                        fontsize=6, color=colour, ha=ha)
    ax.axhline(budget, color="0.4", linestyle="--", linewidth=0.8)
    ax.text(0.98, budget, f"budget {budget:g}", transform=ax.get_yaxis_transform(), fontsize=7,
            color="0.3", va="bottom", ha="right")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_ticks(ax)
    ax.grid(True, which="both", linewidth=0.3, alpha=0.5)


def _plain_ticks(ax) -> None:
    """Log axes labelled 1, 2, 5, 10, ... in plain numbers, minor ticks unlabelled: within a
    decade matplotlib's own labels (3x10^0 4x10^0) run into each other."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())
