"""The HUD's text: what a frame's `HudInput` says, as the compact lines or the full panel.

The controller builds one frozen `HudInput` per frame (`ViewerController.hud_input`);
everything here is a pure function of it, so the text can be tested without a window.
"""

from dataclasses import dataclass, replace

from app.geometry.normals import NO_SPLIT
from app.render.request import DrawStats
from app.render.variants import ProgramKey
from app.scene.contract import Scene
from app.viewer import keymap
from app.viewer.auto_text import AutoText
from app.viewer.edits import ObjectNormals
from app.viewer.hud import count, vec
from app.viewer.layout import HudLayout
from app.viewer.overlays import DIFFERENCE_GAIN, info_rect, split_rects
from app.viewer.state import MODE_NAMES, ViewState
from app.viewer.text import ERROR_PREFIX

MESSAGE_SECONDS = 5.0  # how long the compact HUD keeps the last message (errors: until gone)
PHONG_DIFFERENCE = ("|Phong - Phong| is 0 everywhere (black): press 1 (flat) or 2 (Gouraud) "
                    "to see where that mode differs from Phong")


@dataclass(frozen=True)
class HudInput:
    """Everything the HUD shows in one frame, copied or computed by the controller.

    `state` is a copy of the view state; `scene` is the scene drawn (read only);
    `program_keys` are those of the modes on screen; `samples` is the multisampling the
    view was drawn with; `auto` is auto quality's text (app/viewer/auto.py), None when off;
    `message_age` how long `message` has been what it is.
    """

    state: ViewState
    message: str
    shader_error: str
    scene_error: str
    panels: tuple[DrawStats, ...]
    scene: Scene
    source_name: str
    size: tuple[int, int]
    frame_ms: float
    fps: float
    faces: int
    vertices: int
    own_normals: tuple[ObjectNormals, ...]
    program_keys: tuple[ProgramKey, ...]
    shaders: str
    programs_live: int
    compiled: int
    samples: int
    auto: AutoText | None = None
    message_age: float = 0.0  # seconds since `message` last changed


def hud_layout(h: HudInput, help_rows: list[str] | None = None) -> HudLayout:
    """Everything the HUD shows this frame; app/viewer/layout.py places it."""
    state = h.state
    brief = compact_lines(h)
    full = state.hud == "full"
    layout = HudLayout(status=status_lines(h) if full else brief, brief=brief, compact=not full,
                       help=help_rows if state.help else None, help_page=state.help)
    if state.view == "split" and not state.help:  # each panel's mode; the rest in the 4th cell
        layout.labels = [(MODE_NAMES[s.mode], r) for s, r in zip(h.panels, split_rects(*h.size),
                                                                 strict=False)]
        layout.status_area = info_rect(*h.size)
        layout.split_summary = [_panel_line(s, _about(h)) for s in h.panels]
    if state.view == "difference":
        layout.legend_text = (f"|{MODE_NAMES[state.mode]} - Phong| per pixel: "
                              f"0 .. {1 / DIFFERENCE_GAIN:g}+   (1 / 2 / 3 pick the mode)")
        if state.mode == "phong":
            layout.notice = PHONG_DIFFERENCE
    return layout


def help_rows() -> list[str]:
    """The key list the help overlay pages through."""
    return keymap.help_lines()


def _panel_line(stats: DrawStats, about: str = "") -> str:
    about = about if stats.per == "fragment" else ""
    return (f"{MODE_NAMES[stats.mode]}: {about}{count(stats.evaluations)} lighting evaluations, "
            f"one per {stats.per}")


def mode_title(h: HudInput) -> str:
    """PHONG, AUTO, ... and the view when it is not the single one."""
    state = h.state
    mode = "AUTO" if state.auto and state.view == "single" else MODE_NAMES[state.mode].upper()
    return mode if state.view == "single" else f"{mode} {state.view}"


def compact_lines(h: HudInput) -> list[str]:
    """The default HUD: the mode and frame time, and one line of what happened last (an
    error first, then auto's state while it is on, then the last change or message for
    MESSAGE_SECONDS; an error message stays)."""
    aa = f"   {h.samples}x AA" if h.samples else ""
    first = f"{mode_title(h)}   {h.frame_ms:.1f} ms  {h.fps:.0f} fps{aa}   H keys   U more"
    second = _second_line(h)
    return [first, second] if second else [first]


def _second_line(h: HudInput) -> str:
    if h.shader_error:
        return f"{ERROR_PREFIX}shader error (last good kept): {h.shader_error}"
    if h.scene_error:
        return f"{ERROR_PREFIX}scene error (last good kept): {h.scene_error}"
    if h.state.view == "difference" and h.state.mode == "phong":
        return "difference against Phong: 1 / 2 pick flat or Gouraud"
    if h.auto is not None:
        return h.auto.summary[-1] if h.auto.summary[-1].startswith(ERROR_PREFIX) \
            else h.auto.summary[0]
    fresh = h.message_age < MESSAGE_SECONDS or h.message.startswith("error")
    return message_lines(h)[0] if h.message and fresh else ""


def status_lines(h: HudInput) -> list[str]:
    """The full panel (U): mode, timing, auto, geometry, lighting cost, light, material,
    normals, programs, messages."""
    state = h.state
    aa = _anti_aliasing(h)
    lines = [
        f"{mode_title(h)} ({state.view} view)   {h.frame_ms:.1f} ms/frame (median 1 s)"
        f"   {h.fps:.0f} fps   vsync {_on(state.vsync)}   anti-aliasing {aa} (X)   H: keys",
        *auto_lines(h),
        _geometry_line(h),
        _lighting_cost_line(list(h.panels), _about(h)),
        *[line for line in [overdraw_line(list(h.panels))] if line],
        _light_line(h),
        *_material_lines(h.scene),
        _normals_line(h),
        f"{program_key_line(h)}   ({h.programs_live} programs live, "
        f"{h.compiled} compiled; mode switches compile nothing)",
    ]
    return lines + message_lines(h)


def auto_lines(h: HudInput) -> list[str]:
    """With A on: auto's summary (two lines at most) and a line per object's choice."""
    if h.auto is None:
        return []
    return [*h.auto.summary, *h.auto.details]


def message_lines(h: HudInput) -> list[str]:
    """The last message and any shader or scene error (kept when room is short)."""
    lines = []
    if h.message:
        lines.append((ERROR_PREFIX if h.message.startswith("error") else "") + h.message)
    if h.shader_error:
        lines.append(f"{ERROR_PREFIX}shader error (last good program kept): {h.shader_error}")
    if h.scene_error:
        lines.append(f"{ERROR_PREFIX}scene error (last good scene kept): {h.scene_error}")
    return lines


def program_key_line(h: HudInput) -> str:
    """The cache key (app/render/variants.py) of each program the view draws with, named
    for what it models: `phong 1d 1p 0s att spec 2-sided float32`."""
    keys = list(h.program_keys)
    if len(keys) == 1:
        return f"program key ({h.shaders}): {keys[0].label}"
    return f"program keys ({h.shaders}): " + " | ".join(_grouped_labels(keys))


def screen_modes(state: ViewState, panels: tuple[DrawStats, ...]) -> list[str]:
    """The modes on screen: the current one, all three in the split view, the current one
    and Phong in the difference view (an auto draw's stats name its modes "flat,phong")."""
    modes = list(dict.fromkeys(m for s in panels for m in s.mode.split(","))) or [state.mode]
    if state.view == "difference" and "phong" not in modes:
        modes.append("phong")
    return modes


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


def _anti_aliasing(h: HudInput) -> str:
    """The multisampling the view was drawn with, and why it is off when the state has it."""
    if h.samples or not h.state.samples:
        return f"{h.samples}x" if h.samples else "off"
    if h.state.auto and h.state.view == "single":
        return "off in auto (single-sampled)"
    if h.state.view == "difference":
        return "off in the difference view"
    return f"{h.state.samples}x once the camera is still"


def _about(h: HudInput) -> str:
    """"~" before fragment counts a multisampled view's samples estimate (per_pixel)."""
    return "~" if h.samples else ""


def _geometry_line(h: HudInput) -> str:
    fragments = max((s.fragments for s in h.panels), default=0)
    covered = f", {_about(h)}{count(fragments)} covered fragments" if fragments else ""
    return (f"{h.source_name}: {len(h.scene.objects)} objects, {count(h.faces)} faces, "
            f"{count(h.vertices)} vertices{covered}")


def _lighting_cost_line(panels: list[DrawStats], about: str = "") -> str:
    """Lighting evaluations per frame (per light loop): what each mode pays for; `about`
    ("~") marks counts of fragments estimated from a multisampled view's samples."""
    def n(s: DrawStats) -> str:
        return f"{about if s.per == 'fragment' else ''}{count(s.evaluations)}"

    if len(panels) == 1 and panels[0].per == "mixed":  # auto: each object in its own mode
        return f"lighting evaluations/frame: {count(panels[0].evaluations)} (per object's mode)"
    if len(panels) == 1:
        return f"lighting evaluations/frame: {n(panels[0])} (one per {panels[0].per})"
    return "lighting evaluations/frame: " + ",  ".join(
        f"{MODE_NAMES[s.mode]} {n(s)}/{s.per}" for s in panels)


def overdraw_line(panels: list[DrawStats]) -> str:
    """Fragments shaded per visible sample, per mode on screen, and how many objects were
    culled or pre-passed (docs/performance.md#culling-draw-order-and-the-depth-pre-pass);
    "" where nothing was counted."""
    counted = [s for s in panels if s.overdraw is not None]
    if not counted:
        return ""
    per = ",  ".join(f"{MODE_NAMES.get(s.mode, s.mode)} {s.overdraw:.2f}" for s in counted)
    s = counted[0]
    return (f"fragments per visible sample: {per}  (culled {s.culled}, "
            f"pre-pass {s.prepassed} of the objects)")


def _light_line(h: HudInput) -> str:
    lights = h.scene.lights
    if not lights:
        return "light: headlight (the scene has none)"
    i = h.state.light % len(lights)
    light = lights[i]
    where = (f"dir {vec(light.direction)}" if light.type == "directional"
             else f"at {vec(light.position, 1)}")
    return (f"light {i + 1}/{len(lights)} (L): {light.type} {_on(light.enabled)}, {where} "
            f"({light.space}), diffuse {vec(light.diffuse)}")


def _material_lines(scene: Scene) -> list[str]:
    first = scene.objects[0]
    m = first.material
    shininess = " ".join(f"{o.material.shininess:.0f}" for o in scene.objects[:8])
    more = " ..." if len(scene.objects) > 8 else ""
    return [f"material ({first.mesh.split('/')[-1]}): ka {vec(m.ambient)} kd {vec(m.diffuse)} "
            f"ks {vec(m.specular)}",
            f"shininess n (+/-): {shininess}{more}"]


def _normals_line(h: HudInput) -> str:
    state = h.state
    return (f"normals (C): {crease_text(state.crease, state.crease_angle, list(h.own_normals))}"
            f"   show normals: {state.normals} (N)   wireframe: {_on(state.wireframe)} (W)")


def crease_text(crease: bool | None, angle: float, own: list[ObjectNormals]) -> str:
    """The three states of C in plain words, with the angle in use. With the scene's own
    options, normals a file does not have are named as computed, not as the file's."""
    if crease is None:
        computed = [o for o in own if o.computed]
        if not computed:
            return "the file's normals"
        angles = sorted({o.crease_angle for o in computed})
        split = "smooth" if angles == [NO_SPLIT] else "split at " + "/".join(
            f"{a:g}" for a in angles) + " degrees"
        if len(computed) == len(own) and not any(o.normals == "computed" for o in own):
            return f"computed, {split} (the file has none)"
        return f"the file's normals (computed ones {split})"
    if crease:
        return f"split at {angle:g} degrees ([ ] change it)"
    return "smooth, no split"


def per_pixel(stats: DrawStats, samples: int) -> DrawStats:
    """A draw's stats with its occlusion query's samples as fragments: a multisampled view
    counts every covered sample, `samples` to a pixel (about the fragments: an edge pixel
    shaded for two triangles counts once for each share of it)."""
    if samples <= 1 or not stats.fragments:
        return stats
    fragments = round(stats.fragments / samples)
    evaluations = fragments if stats.per == "fragment" else stats.evaluations
    return replace(stats, fragments=fragments, evaluations=evaluations,
                   visible=round(stats.visible / samples))


def short_paths(note: str, scene: Scene) -> str:
    """A note with the scene's mesh paths as their file names (the HUD has little room;
    stderr keeps the whole note)."""
    for obj in scene.objects:
        path = obj.mesh_path()
        if path is not None:
            note = note.replace(f"{path}:", f"{path.name}:")
    return note
