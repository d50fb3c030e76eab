"""`bench auto`'s write-up: the rules' summary, the Markdown page and the plot."""

from __future__ import annotations

import statistics
from pathlib import Path

from app.bench.auto_spread import spread_lines
from app.bench.machine import SINGLE_SAMPLED, machine_lines

ORBIT_DEGREES = 10


def rules(rows: list[dict], failures: dict, bundled: dict) -> dict:
    """The 95 % within-budget and 1.1x cost rules over the cases an optimum exists for; the
    decision's CPU against a plain render's; the cache; the failure cases."""
    feasible = [r for r in rows if r["optimum"] is not None]
    n = max(len(feasible), 1)
    within = sum(r["within_budget"] for r in feasible)
    cheap = sum(r["cost_ratio"] <= 1.1 for r in feasible)
    orbit = sum(r["orbit_error"] <= r["budget"] and r["orbit_local"] <= r["local_budget"]
                for r in feasible)
    cpu = [r["decision_cpu_s"] / r["plain_run"]["cpu_s"] for r in rows]
    hits = sum(r["cache_run"]["hit"] and r["cache_run"]["same"] for r in rows)
    hit_wall = [r["cache_run"]["wall_s"] / r["plain_run"]["wall_s"] for r in rows]
    hit_cpu = [r["cache_run"]["cpu_s"] / r["plain_run"]["cpu_s"] for r in rows]
    saving = [r["phong_full"]["ms"] / r["auto"]["ms"] for r in rows]
    lines = [
        f"- auto within both budgets (mean ꟻLIP and worst tile): {within}/{len(feasible)} cases "
        f"({within / n:.0%}; rule: 95 %)",
        f"- auto's frame within 1.1x the exhaustive optimum's: {cheap}/{len(feasible)} ({cheap / n:.0%}; "
        f"rule: 95 %)",
        f"- cases no candidate meets: {len(rows) - len(feasible)}",
        f"- the choice kept after a {ORBIT_DEGREES}° orbit still within both budgets: {orbit}/"
        f"{len(feasible)} ({orbit / n:.0%})",
        f"- decision CPU over a plain `render --mode phong`'s CPU (the whole process): median "
        f"{statistics.median(cpu):.2f}, max {max(cpu):.2f} (goal: about 2)",
        f"- a second run read its decision from the cache in {hits}/{len(rows)} cases; its wall time "
        f"over the plain render's: median {statistics.median(hit_wall):.2f} (CPU "
        f"{statistics.median(hit_cpu):.2f})",
        f"- auto's frame against always-Phong at full detail (the table's): median "
        f"{statistics.median(saving):.1f}x faster, {min(saving):.1f}x to {max(saving):.1f}x",
        f"- the bundled scene at {bundled['size'][0]}x{bundled['size'][1]}: decided in "
        f"{bundled['decision_cpu_s']:.2f} s of CPU ({bundled['decision_wall_s']:.2f} s wall; the whole "
        f"`render --mode auto` {bundled['auto_run']['cpu_s']:.2f} s of CPU against "
        f"{bundled['plain_run']['cpu_s']:.2f} s for `--mode phong`), {bundled['saving']:.1f}x faster "
        f"than Phong at full detail: {'; '.join(bundled['choices'])}",
        *failures["lines"],
    ]
    return {"cases": len(rows), "feasible": len(feasible), "within": within, "within_1_1x": cheap,
            "orbit_within": orbit, "cpu_ratio_median": statistics.median(cpu),
            "cache_hits": hits, "lines": lines}


def markdown(rows: list[dict], meta: dict) -> str:
    cm = meta["cost_model"]
    lines = ["# shadelab bench auto", "", *machine_lines(meta["machine"]), "",
             *meta["summary"]["lines"], "",
             f"Cost model: {cm['source']}{_fit_text(cm)}",
             "", SINGLE_SAMPLED, "",
             f"Budgets: mean ꟻLIP as in the budget column, worst 16x16 tile {meta['local_budget']:g} above "
             "Phong at full detail's (the default). Frame times: the exhaustive table's medians "
             "(15 frames a candidate, interleaved). The ratio: where auto's choice is not the optimum, "
             "the two timed against each other (45 frames each, interleaved in 5 rounds). Decision "
             "CPU: the sidecar's (`render --mode auto --no-cache` in a child process); plain render: "
             "the CPU of a whole `render --mode phong` process; cache: the same command run again.", "",
             "| scene | size | budget | auto (mode, level) | auto ms | auto ꟻLIP | auto worst tile "
             "| optimum (mode, level) | optimum ms | ratio, head to head | Phong full ms | saving "
             "(table, predicted) | decision CPU s | plain render CPU s | CPU ratio | cache hit: wall s "
             "(plain s) | ꟻLIP, tile after orbit | probes |",
             "|---|---|---:|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(_row(r))
    lines += ["", "## The local bound on the lecture's failure cases", "", *meta["failures"]["table"]]
    if meta.get("spread"):
        lines += ["", "## The viewer: one decision spread over frames", "",
                  "Per frame from `A` to the choice drawn: what `update()` adds to the frame (GL units "
                  "of work on the drawing thread; ꟻLIP, statistics and ray casts run on the worker "
                  "thread meanwhile), the whole frame, and the frame rate against the same view "
                  "without auto.", "", *spread_lines(meta["spread"])]
    return "\n".join(lines) + "\n"


def _fit_text(cm: dict) -> str:
    if "fit" not in cm:
        return ""
    q = cm["fit"]["predicted_over_measured"]
    return (f", fitted to {cm['fit']['frames']} frames (predicted over measured CPU ms: 5 % "
            f"{q['p5']:.2f}, median {q['median']:.2f}, 95 % {q['p95']:.2f}); calibration.json")


def _row(r: dict) -> str:
    a, o, p = r["auto"], r["optimum"], r["phong_full"]
    opt = f"{o['mode']}, {o['lod']} | {o['ms']:.2f}" if o else "none | –"
    ratio = f"{r['cost_ratio']:.2f}" if r["cost_ratio"] else "–"
    hit = r["cache_run"]
    cache = (f"{'yes' if hit['hit'] and hit['same'] else 'NO'}: {hit['wall_s']:.1f} "
             f"({r['plain_run']['wall_s']:.1f})")
    cpu_ratio = r["decision_cpu_s"] / r["plain_run"]["cpu_s"]
    return (f"| {r['scene']} | {r['width']}x{r['height']} | {r['budget']:g} | {a['mode']}, {a['lod']} "
            f"| {a['ms']:.2f} | {a['error']:.4f} | {a['local']:.3f} | {opt} | {ratio} | {p['ms']:.2f} "
            f"| {p['ms'] / a['ms']:.1f}x, {r['predicted_saving']:.1f}x | {r['decision_cpu_s']:.2f} "
            f"| {r['plain_run']['cpu_s']:.2f} | {cpu_ratio:.2f} | {cache} "
            f"| {r['orbit_error']:.4f}, {r['orbit_local']:.3f} | {r['probes']} |")


def plot(rows: list[dict], path: Path) -> Path:
    """Auto's frame time against the optimum's (and Phong-full's), one point per case."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(5.5, 4.5), layout="constrained")
    ax = fig.subplots()
    done = [r for r in rows if r["optimum"]]
    ax.scatter([r["optimum"]["ms"] for r in done], [r["auto"]["ms"] for r in done], s=14,
               label="auto", color="#d62728")
    ax.scatter([r["optimum"]["ms"] for r in done], [r["phong_full"]["ms"] for r in done], s=14,
               label="always Phong, full detail", color="0.5", marker="x")
    lo = min([r["optimum"]["ms"] for r in done] or [1.0])
    hi = max([max(r["auto"]["ms"], r["phong_full"]["ms"]) for r in done] or [10.0])
    ax.plot([lo, hi], [lo, hi], "k-", linewidth=0.8, label="= optimum")
    ax.plot([lo, hi], [1.1 * lo, 1.1 * hi], "k--", linewidth=0.6, label="1.1x optimum")
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_minor_formatter(NullFormatter())  # log minor labels overlap on a short range
    ax.set_xlabel("exhaustive optimum's frame (ms)")
    ax.set_ylabel("frame (ms)")
    ax.legend(fontsize=8, loc="upper left")
    fig.savefig(path, dpi=110)
    return path
