"""`render --mode auto`: decide (or read the decision back), draw, measure, describe.

`render_auto` returns the image drawn with each object's choice and the sidecar
describing it: each object's choice, its predicted and measured errors (mean ꟻLIP and
worst tile) and cost against Phong at full detail, the frame's predicted and
measured time and saving, what deciding cost and whether the decision came from the
cache (app/adaptive/decision_cache.py). `summary_lines` is the printout. The caller
writes the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import moderngl
import numpy as np

from app.adaptive import decision_cache
from app.adaptive.choose import DEFAULT_BUDGET, DEFAULT_LOCAL_BUDGET
from app.adaptive.cost import load_model
from app.adaptive.decision import Decision
from app.adaptive.error import error_stats, flip_map, local_error, region_mean, tile_means
from app.adaptive.flip import FlipReference
from app.adaptive.ladder import ladder
from app.adaptive.reference import SUPERSAMPLING, reference, with_camera
from app.adaptive.session import Session, chosen_scene, phong_full_scene
from app.adaptive.timing import TimingLoop, round_robin
from app.render.renderer import Renderer
from app.render.request import COVERAGE, DrawRequest
from app.scene.contract import Scene
from app.scene.visibility import blank_warning

TIMED_FRAMES = 7  # per frame measured (the choice, and Phong at full detail), interleaved


@dataclass
class Auto:
    """What `render_auto` made: the image and its sidecar."""

    image: np.ndarray
    sidecar: dict


def budget_of(budget: float | None, local_budget: float | None, frame_budget: float | None) -> dict:
    """The budget a decision answers, as its sidecar names it (defaults filled in)."""
    if frame_budget is not None:
        return {"kind": "frame", "ms": float(frame_budget)}
    return {"kind": "error", "flip": float(DEFAULT_BUDGET if budget is None else budget),
            "local": float(DEFAULT_LOCAL_BUDGET if local_budget is None else local_budget)}


def render_auto(ctx: moderngl.Context, scene: Scene, size: tuple[int, int], budget: float | None,
                frame_budget: float | None, verify: bool, local_budget: float | None = None,
                use_cache: bool = True) -> Auto:
    """Decide `scene` at `size` (or read the decision back from the cache, unless not
    `use_cache`; a fresh decision is kept either way), draw the choice, time it against
    Phong at full detail and describe it. Raises ShadelabError for budgets no choice can
    meet (the frame budget) or bad scenes."""
    scene = with_camera(ctx, scene)  # a cached decision is drawn through the same camera
    model = load_model(ctx.info["GL_RENDERER"])
    about = budget_of(budget, local_budget, frame_budget)
    key = decision_cache.decision_key(scene, size, about, model.id, ctx.info)
    hit = decision_cache.load(key) if use_cache else None
    if hit is not None:
        decision, extra = hit
        ladders = [ladder(obj) for obj in scene.objects]
    else:
        decision, extra, ladders = _decide(ctx, scene, size, model, about)
    image, frames = _draw_and_time(ctx, scene, ladders, decision, size)
    sidecar = {"scene": scene.source, "size": list(size), **decision.as_dict(),
               "decision_cpu_s": extra["decision_cpu_s"], **frames, "samples": samples_used(scene)}
    for obj, measured in zip(sidecar["objects"], extra["measured"], strict=True):
        obj["measured_error"], obj["measured_local"] = measured["flip"], measured["local"]
    if hit is None:  # a fresh decision is kept, also with --no-cache (it refreshes the entry)
        stored = decision_cache.store(key, decision, extra)
        sidecar["cache"] = {"hit": False, "key": key, "file": str(stored) if stored else None}
    else:
        sidecar["cache"] = {"hit": True, "key": key, "file": str(decision_cache.entry(key))}
    if verify:
        sidecar["verify"] = _verify(ctx, scene, ladders, decision, size, image)
    return Auto(image, sidecar)


def _decide(ctx, scene: Scene, size, model, about: dict) -> tuple[Decision, dict, list]:
    """A fresh decision, what it cost in CPU seconds, and its measured errors."""
    session = Session(ctx, scene, size, model)
    try:
        start = time.process_time()
        if about["kind"] == "frame":
            decision = session.decide(frame_budget=about["ms"])
        else:
            decision = session.decide(about["flip"], about["local"])
        cpu = time.process_time() - start
        # one object: the whole scene's reference is the object's own, made already
        known = ((session.levels.references[0], session.levels.flip_references[0])
                 if len(scene.objects) == 1 else None)
        measured = measure(ctx, scene, session.ladders, decision, size,
                           session.object_regions(decision), known)
        return decision, {"decision_cpu_s": cpu, "measured": measured}, session.ladders
    finally:
        session.release()


def _as_shown(ctx, scene: Scene, modes, size) -> tuple[np.ndarray, np.ndarray]:
    """`scene` drawn in `modes`: the colour the file gets (the scene's multisampling) and the
    pixels it covers."""
    r = Renderer(ctx)
    try:
        r.load(scene)
        covered = r.render(DrawRequest(modes, size, scene.camera, outputs={COVERAGE})).coverage
        return r.render(DrawRequest(modes, size, scene.camera)).color, covered
    finally:
        r.release()


def measure(ctx, scene: Scene, ladders: list, decision: Decision, size, regions: list[np.ndarray],
            known: tuple | None = None) -> list[dict]:
    """Each object's measured figures in the final image against the whole scene's
    reference (`known`: it and its FlipReference, where made already), over its `regions`
    (its pixels drawn alone): mean ꟻLIP and worst tile above always-Phong-at-full-detail's
    image."""
    if known is None:
        ref = reference(ctx, phong_full_scene(scene, ladders), size, SUPERSAMPLING)
        known = ref, FlipReference(ref.color)
    flip = known[1]
    chosen, _ = _as_shown(ctx, chosen_scene(scene, ladders, decision), decision.modes, size)
    full, _ = _as_shown(ctx, phong_full_scene(scene, ladders), "phong", size)
    maps = flip.error_map(chosen), flip.error_map(full)
    return [{"flip": region_mean(maps[0], region),
             "local": local_error(tile_means(maps[0], region), tile_means(maps[1], region))}
            for region in regions]


def _draw_and_time(ctx, scene: Scene, ladders: list, decision: Decision, size
                   ) -> tuple[np.ndarray, dict]:
    """The chosen image, and the chosen frame and always-Phong-at-full-detail's timed
    against each other (interleaved)."""
    renderers = {"chosen": Renderer(ctx), "phong_full": Renderer(ctx)}
    loop = TimingLoop(ctx, size)
    try:
        renderers["chosen"].load(chosen_scene(scene, ladders, decision))
        renderers["phong_full"].load(phong_full_scene(scene, ladders))
        chosen = renderers["chosen"]
        image = chosen.render(DrawRequest(decision.modes, size, scene.camera)).color
        blank = blank_warning(chosen.scene, chosen.meshes, chosen.scene_camera, [image], size)
        modes = {"chosen": decision.modes, "phong_full": "phong"}
        runs = {k: (lambda k=k: loop.frame(modes[k], renderers[k], scene.camera)[0]) for k in renderers}
        ms = {k: float(np.median(v)) for k, v in round_robin(runs, TIMED_FRAMES, 2).items()}
    finally:
        loop.release()
        for r in renderers.values():
            r.release()
    return image, {"warnings": blank,
                   "measured_frame_ms": ms["chosen"], "phong_full_measured_frame_ms": ms["phong_full"],
                   "measured_saving": ms["phong_full"] / ms["chosen"] if ms["chosen"] > 0 else 1.0}


def _verify(ctx, scene: Scene, ladders: list, decision: Decision, size, image: np.ndarray) -> dict:
    """The final image against the whole scene's reference by flip-evaluator itself (an
    implementation independent of the one deciding): per object and for the image."""
    ref = reference(ctx, phong_full_scene(scene, ladders), size, SUPERSAMPLING)
    flip = flip_map(ref.color, image)
    regions = []
    for c in decision.choices:  # each object's pixels, drawn alone (its level and full detail)
        alone = [_as_shown(ctx, _alone(scene, ladders, c.object, lv), c.mode, size)[1]
                 for lv in (c.level, len(ladders[c.object]) - 1)]
        regions.append(alone[0] | alone[1])
    covered = _as_shown(ctx, chosen_scene(scene, ladders, decision), decision.modes, size)[1]
    whole = ref.covered | covered
    stats = error_stats(ref.color, image, whole)
    return {"reference": ref.kind, "objects": [region_mean(flip, r) for r in regions],
            "image": {"flip": region_mean(flip, whole), "mean_abs": stats["mean_abs"],
                      "max_abs": stats["max_abs"], "psnr": stats["psnr"]}}


def _alone(scene: Scene, ladders: list, i: int, level: int) -> Scene:
    return replace(scene, objects=[ladders[i][level].object()])


def samples_used(scene: Scene) -> dict[str, int]:
    """Which multisampling each part of a decision uses: frames are timed single-sampled
    (TimingLoop's target); errors are of the picture as drawn, with the scene's
    render.samples, and so is the picture."""
    s = int(scene.render.samples)
    return {"timing": 0, "errors": s, "picture": s}


def samples_line(samples: dict[str, int]) -> str:
    """The line `render --mode auto` prints about `samples_used`."""
    s = samples["picture"]
    drawn = f"{s}x multisampling (render.samples)" if s else "single-sampled (render.samples 0)"
    return f"auto: frame times measured single-sampled; errors and the picture {drawn}"


def summary_lines(sidecar: dict) -> list[str]:
    """What `render --mode auto` prints: per object its choice, saving and errors (predicted
    and measured), the frame, and where the decision came from."""
    lines = []
    for o in sidecar["objects"]:
        full = o["mode"] == "phong" and o["predicted_ms"] >= o["phong_full_ms"]
        saving = ("Phong at full detail itself" if full else
                  f"{o['predicted_saving']:.1f}x faster than Phong at full detail")
        lines.append(f"object[{o['object']}] {Path(o['mesh']).name}: {o['mode']}, {o['lod']} "
                     f"({o['faces']} faces): {saving}; mean ꟻLIP {o['predicted_error']:.4f} (measured "
                     f"{o['measured_error']:.4f}), worst tile {o['predicted_local']:.3f} (measured "
                     f"{o['measured_local']:.3f})")
    full_ms = sidecar["phong_full_measured_frame_ms"]
    lines.append(f"frame: {sidecar['measured_frame_ms']:.2f} ms measured (predicted "
                 f"{sidecar['predicted_frame_ms']:.2f}) against {full_ms:.2f} ms for Phong at full "
                 f"detail: {sidecar['measured_saving']:.1f}x (predicted {sidecar['predicted_saving']:.1f}x)")
    cache = sidecar["cache"]
    if cache["hit"]:
        lines.append(f"decision: reused from the cache ({cache['file']}; it took "
                     f"{sidecar['decision_cpu_s']:.2f} s of CPU to make; --no-cache decides afresh)")
    else:
        kept = f", kept in {cache['file']}" if cache.get("file") else ""
        lines.append(f"decision: {sidecar['decision_cpu_s']:.2f} s of CPU{kept}")
    return [*lines, samples_line(sidecar["samples"])]
