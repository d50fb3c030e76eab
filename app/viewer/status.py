"""The HUD's text: mode, timing, geometry, lighting cost, light, material, messages."""

from dataclasses import replace
from typing import Any, Protocol

from app.geometry.normals import NO_SPLIT
from app.render.renderer import DrawStats
from app.render.variants import ProgramKey, scene_keys
from app.viewer import keymap
from app.viewer.auto import status_text
from app.viewer.edits import ObjectNormals
from app.viewer.hud import count, vec
from app.viewer.layout import HudLayout
from app.viewer.overlays import DIFFERENCE_GAIN, split_rects
from app.viewer.text import ERROR_PREFIX


class HudSource(Protocol):
    """What the HUD reads from the viewer (the controller), without importing it."""

    state: Any
    status: Any
    renderer: Any
    hud: Any
    timer: Any
    source: Any
    own_normals: list[ObjectNormals]
    size: tuple[int, int]
    auto: Any

MODE_NAMES = {"flat": "flat", "gouraud": "Gouraud", "phong": "Phong"}


def hud_layout(c: HudSource, now: float) -> HudLayout:
    """Everything the HUD shows this frame; app/viewer/layout.py places it."""
    status = status_lines(c, now)
    brief = [status[0], *auto_lines(c), *message_lines(c.status)]
    layout = HudLayout(status=status, brief=brief,
                       help=keymap.help_lines() if c.state.help else None)
    if c.state.view == "split":
        layout.labels = [(_panel_label(s), r) for s, r in zip(c.status.panels, split_rects(*c.size),
                                                              strict=False)]
    if c.state.view == "difference":
        layout.legend_text = f"|{c.state.mode} - Phong|: 0 .. {1 / DIFFERENCE_GAIN:g}+"
    return layout


def _panel_label(stats: DrawStats) -> str:
    return f"{MODE_NAMES[stats.mode]}: {count(stats.evaluations)} per {stats.per}"


def status_lines(c: HudSource, now: float) -> list[str]:
    state, status = c.state, c.status
    ms, fps = c.timer.snapshot(now)
    mode = "AUTO" if state.auto and state.view == "single" else MODE_NAMES[state.mode].upper()
    lines = [
        f"{mode} ({state.view} view)   {ms:.1f} ms/frame (median 1 s)"
        f"   {fps:.0f} fps   vsync {_on(state.vsync)}   H: keys",
        *auto_lines(c),
        _geometry_line(c),
        _lighting_cost_line(status.panels),
        _light_line(c),
        *_material_lines(c.renderer.scene),
        _normals_line(c),
        f"{program_key_line(c)}   ({len(c.renderer.programs.programs)} programs live, "
        f"{c.renderer.programs.compile_count} compiled; mode switches compile nothing)",
    ]
    return lines + message_lines(status)


def auto_lines(c: HudSource) -> list[str]:
    """With A on: auto's two lines (app/viewer/auto.py `status_text`)."""
    return status_text(c.auto, c.state.view == "single") if c.state.auto else []


def message_lines(status: Any) -> list[str]:
    """The last message and any shader or scene error (kept when room is short)."""
    lines = []
    if status.message:
        lines.append((ERROR_PREFIX if status.message.startswith("error") else "") + status.message)
    if status.shader_error:
        lines.append(f"{ERROR_PREFIX}shader error (last good program kept): {status.shader_error}")
    if status.scene_error:
        lines.append(f"{ERROR_PREFIX}scene error (last good scene kept): {status.scene_error}")
    return lines


def program_key_line(c: HudSource) -> str:
    """The cache key (app/render/variants.py) of each program the view draws with.

    Keys are those of the modes on screen: the current one, all three in the
    split view, the current one and Phong in the difference view. The label
    names what the program models: `phong 1d 1p 0s att spec 2-sided float32`.
    """
    renderer = c.renderer
    modes = list(dict.fromkeys(m for s in c.status.panels for m in s.mode.split(","))) \
        or [c.state.mode]  # an auto draw's stats name its modes "flat,phong"
    if c.state.view == "difference" and "phong" not in modes:
        modes.append("phong")
    keys = [key for mode in modes for key in scene_keys(renderer.scene, renderer.lights, mode,
                                                          renderer.options.shaders)]
    if len(keys) == 1:
        return f"program key ({renderer.options.shaders}): {keys[0].label}"
    return f"program keys ({renderer.options.shaders}): " + " | ".join(_grouped_labels(keys))


def _grouped_labels(keys: list[ProgramKey]) -> list[str]:
    """Keys that differ only in mode (and in whether they read normals) as one label:
    `flat/gouraud/phong 0d 1p 0s spec 2-sided, normals float32`, to fit on a line."""
    groups: dict[tuple, list[ProgramKey]] = {}
    for key in keys:
        groups.setdefault((key.uber, key.structure), []).append(key)
    labels = []
    for group in groups.values():
        if len(group) == 1:
            labels.append(group[0].label)
            continue
        first = group[0]
        common = replace(first, mode="", normal_encoding=None).label.strip()
        encodings = sorted({k.normal_encoding for k in group if k.normal_encoding is not None})
        normals = f", normals {'/'.join(encodings)}" if encodings else ""
        labels.append(f"{'/'.join(k.mode for k in group)} {common}{normals}")
    return labels


def _on(flag: bool) -> str:
    return "on" if flag else "off"


def _geometry_line(c: HudSource) -> str:
    faces = sum(g.face_count for g in c.renderer.gpu_meshes)
    vertices = sum(g.vertex_count for g in c.renderer.gpu_meshes)
    fragments = max((s.fragments for s in c.status.panels), default=0)
    covered = f", {count(fragments)} covered fragments" if fragments else ""
    return (f"{c.source.path.name}: {len(c.renderer.gpu_meshes)} objects, {count(faces)} faces, "
            f"{count(vertices)} vertices{covered}")


def _lighting_cost_line(panels: list[DrawStats]) -> str:
    """Lighting evaluations per frame (per light loop): what each mode pays for."""
    if len(panels) == 1 and panels[0].per == "mixed":  # auto: each object in its own mode
        return f"lighting evaluations/frame: {count(panels[0].evaluations)} (per object's mode)"
    if len(panels) == 1:
        return f"lighting evaluations/frame: {count(panels[0].evaluations)} " \
               f"(one per {panels[0].per})"
    return "lighting evaluations/frame: " + ",  ".join(
        f"{MODE_NAMES[s.mode]} {count(s.evaluations)}/{s.per}" for s in panels)


def _light_line(c: HudSource) -> str:
    lights = c.renderer.scene.lights
    if not lights:
        return "light: headlight (the scene has none)"
    i = c.state.light % len(lights)
    light = lights[i]
    where = (f"dir {vec(light.direction)}" if light.type == "directional"
             else f"at {vec(light.position, 1)}")
    return (f"light {i + 1}/{len(lights)} (L): {light.type} {_on(light.enabled)}, {where} "
            f"({light.space}), diffuse {vec(light.diffuse)}")


def _material_lines(scene) -> list[str]:
    first = scene.objects[0]
    m = first.material
    shininess = " ".join(f"{o.material.shininess:.0f}" for o in scene.objects[:8])
    more = " ..." if len(scene.objects) > 8 else ""
    return [f"material ({first.mesh.split('/')[-1]}): ka {vec(m.ambient)} kd {vec(m.diffuse)} "
            f"ks {vec(m.specular)}",
            f"shininess n (+/-): {shininess}{more}"]


def _normals_line(c: HudSource) -> str:
    state = c.state
    return (f"normals (C): {crease_text(state.crease, state.crease_angle, c.own_normals)}   "
            f"show normals: {state.normals} (N)   wireframe: {_on(state.wireframe)} (W)")


def crease_text(crease: bool | None, angle: float, own: list[ObjectNormals]) -> str:
    """The three states of C in plain words, with the angle in use."""
    if crease is None:
        angles = sorted({o.crease_angle for o in own if o.normals == "computed"})
        if not angles:
            return "the file's normals"
        split = "smooth" if angles == [NO_SPLIT] else "split at " + "/".join(
            f"{a:g}" for a in angles) + " degrees"
        return f"the file's normals (computed ones {split})"
    if crease:
        return f"split at {angle:g} degrees ([ ] change it)"
    return "smooth, no split"
