"""What the HUD says of auto quality (key A): the two summary lines (`status_text`), and a
line per object for the full panel (`auto_text`), written here only (the HUD places them,
never rewords them)."""

from __future__ import annotations

from dataclasses import dataclass

from app.viewer.auto import AutoQuality

SHORT = {"flat": "flat", "gouraud": "Gour", "phong": "Phong"}
LINE_ROOM = 110  # characters of the per-object line (the HUD's other lines are as long)


def status_text(auto: AutoQuality, single_view: bool = True) -> list[str]:
    """The HUD's auto lines (at most two): the budget in force, what the drawn choice
    saves against always-Phong at full detail and the work in progress; then each object's
    mode, faces and predicted mean ꟻLIP (objects past the line's room are counted)."""
    if not single_view:
        return ["auto (A): paused (single view only)"]
    budget = (f"frame {auto.frame_budget:g} ms (moving)" if auto.moving
              else f"FLIP {auto.budget:g}, tile {auto.local_budget:g} (still)")
    d = auto.decision
    head = f"auto (A): {budget}"
    if d is not None:
        last = ", last view's" if auto.deciding else ""
        head += (f"; {d.budget['kind']} choice{last} {d.predicted_frame_ms:.1f} ms, "
                 f"{d.saving:.1f}x vs Phong full")
    else:
        head += "; no choice yet"
    if auto.deciding:
        head += f"; deciding {len(auto.steps)}" + (" (worker)" if auto.waiting else "")
    if auto.message:
        return [head, auto.message]
    if d is None:
        return [head]
    parts = [f"{c.object} {c.mesh.split('/')[-1]} {SHORT[c.mode]} {_faces(c.faces)} "
             f"{c.predicted_error:.3f}{'' if c.within_budget else '!'}" for c in d.choices]
    line, shown = "  ", 0
    for p in parts:
        if len(line) + len(p) > LINE_ROOM and shown:
            break
        line, shown = line + ("  " if shown else "") + p, shown + 1
    if shown < len(parts):
        line += f"  +{len(parts) - shown} more"
    return [head, line]


def _faces(n: int) -> str:
    return f"{n / 1000:.1f}k" if n >= 1000 else str(n)


@dataclass(frozen=True)
class AutoText:
    """What the HUD says of auto quality: `summary`, at most two lines (`status_text`: the
    budget in force, the choice drawn and what it saves, the work in progress; a failure,
    marked for the HUD's error style), and `details`, a line per object (the full panel)."""

    summary: tuple[str, ...]
    details: tuple[str, ...] = ()


def auto_text(auto: AutoQuality, single_view: bool) -> AutoText:
    """The HUD's auto lines, written here only (the HUD places them, never rewords them)."""
    lines = status_text(auto, single_view)
    if auto.message and len(lines) > 1:
        lines = [lines[0], "!" + lines[1]]  # the HUD's error prefix (app/viewer/text.py)
    d = auto.decision if single_view else None
    details = [_choice_line(c) for c in d.choices[:AUTO_OBJECTS]] if d else []
    if d is not None and len(d.choices) > AUTO_OBJECTS:
        details.append(f"  ... {len(d.choices) - AUTO_OBJECTS} more objects")
    return AutoText(tuple(lines), tuple(details))


AUTO_OBJECTS = 4  # per-object lines of the full panel; more objects are counted


def _choice_line(c) -> str:
    names = {"flat": "flat", "gouraud": "Gouraud", "phong": "Phong"}
    over = "" if c.within_budget else " over budget"
    return (f"  {c.object} {c.mesh.split('/')[-1]}: {names[c.mode]}, {c.lod}, {c.faces:,} f, "
            f"FLIP {c.predicted_error:.3f}, tile {c.predicted_local:.3f}, {c.predicted_ms:.1f} ms, "
            f"{c.saving:.1f}x vs Phong full{over}")
