"""The viewer's scene written back as TOML: the orbit camera, the edited lights and
materials, the crease choice, so `shadelab render FILE` draws the same view headless.

Written next to the screenshots under a new name (app/outputs.py write_new: never
over a file). Every number is written as Python's shortest round-trip repr, so
the file parses back to exactly the viewer's floats.
"""

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.outputs import write_new
from app.scene.contract import Camera, Light, Scene, SceneObject

_CAMERA_KEYS = ("eye", "target", "up", "fov_y", "near", "far")
_LIGHT_KEYS = ("type", "position", "direction", "ambient", "diffuse", "specular", "attenuation",
               "cutoff", "beam_width", "space", "enabled")
_MATERIAL_KEYS = ("ambient", "diffuse", "specular", "emission", "shininess")
_OBJECT_KEYS = ("normals", "weighting", "crease_angle", "translate", "rotate", "scale")


def scene_name(stem: str) -> str:
    return f"shadelab-{stem}-view.toml"


@dataclass
class Notes:
    """Comments the file carries: after its header, and above each object (auto's choices)."""

    header: list[str] = field(default_factory=list)
    objects: list[list[str]] = field(default_factory=list)  # one list per object, in order


def save_scene(folder: Path, stem: str, scene: Scene, camera: Camera, mode: str,
               size: tuple[int, int], notes: Notes | None = None) -> Path:
    """Write the scene as drawn to a new file in `folder`; its path (ShadelabError if not)."""
    text = scene_toml(scene, camera, mode, size, notes)
    return write_new(Path(folder) / scene_name(stem), lambda f: f.write(text.encode("utf-8")))


def scene_toml(scene: Scene, camera: Camera, mode: str, size: tuple[int, int],
               notes: Notes | None = None) -> str:
    """The TOML of `scene` seen through `camera`, rendered in `mode` at `size` pixels."""
    r = scene.render
    notes = notes or Notes()
    lines = [f"# Written by shadelab view from {scene.source}.",
             "# `shadelab render THIS_FILE` renders the view the viewer showed.",
             *[f"# {line}" for line in notes.header], "",
             "[camera]", *_pairs(camera, _CAMERA_KEYS), "",
             "[render]", f"mode = {_value(mode)}", f"size = {_value(list(size))}",
             f"background = {_value(r.background)}", f"two_sided = {_value(r.two_sided)}",
             f"samples = {_value(r.samples)}", f"normal_encoding = {_value(r.normal_encoding)}"]
    for light in scene.lights:
        lines += ["", "[[light]]", *_pairs(light, _LIGHT_KEYS)]
    for i, obj in enumerate(scene.objects):
        above = notes.objects[i] if i < len(notes.objects) else []
        lines += ["", *[f"# {line}" for line in above], *_object_lines(obj)]
    return "\n".join(lines) + "\n"


def _object_lines(obj: SceneObject) -> list[str]:
    path = obj.mesh_path()
    mesh = obj.mesh if path is None else str(path.resolve())
    return ["[[object]]", f"mesh = {_value(mesh)}",
            *[f"{k} = {_value(v)}" for k, v in obj.params.items()],
            *_pairs(obj, _OBJECT_KEYS),
            "[object.material]", *_pairs(obj.material, _MATERIAL_KEYS)]


def _pairs(thing: Camera | Light | object, keys: Iterable[str]) -> list[str]:
    return [f"{k} = {_value(getattr(thing, k))}" for k in keys]


def _value(v: object) -> str:
    """A TOML value: booleans, integers, floats (round-trip repr), strings, arrays."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):  # a JSON string is a TOML basic string, DEL aside
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"no TOML for {type(v).__name__}")
