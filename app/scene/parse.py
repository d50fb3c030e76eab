"""Scene files: TOML read, validated key by key, and built into the contract's dataclasses.

Errors name the file and the dotted key (`light[1].cutoff`) and are raised as
SceneError, which the CLI prints as one line with exit code 2.
"""

import difflib
import math
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import SceneError, ShadelabError
from app.files import SCENE_LIMIT, check_regular, read_input
from app.geometry.mesh import NORMAL_SOURCES
from app.geometry.normal_encoding import NORMAL_ENCODINGS
from app.geometry.normals import CREASE_RANGE, WEIGHTINGS
from app.scene.contract import (
    LIGHT_SPACES,
    LIGHT_TYPES,
    MAX_COORDINATE,
    MAX_INTENSITY,
    MAX_LIGHTS,
    MAX_SIZE,
    MIN_FOV_Y,
    MODES,
    UP_AXES,
    Camera,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)


def load_scene_or_mesh(path: str | Path, up: str | None = None,
                       size: tuple[int, int] | None = None, max_memory: int | None = None,
                       images: int = 1, strip: bool = False) -> Scene:
    """A scene TOML, or a mesh file (any other suffix) in its default scene (app/scene/from_mesh.py).

    `up` (one of UP_AXES; None: the format's convention) and `size` shape a mesh's
    default scene; a scene file sets them itself (`[[object]] up`, `[render] size`), so
    `up` is refused for one. A mesh is loaded to be framed, after its memory estimate (with
    the `images` the command keeps at once, `strip`: joined) is checked against `max_memory`.
    """
    path = Path(path)
    if path.suffix.lower() != ".toml":
        from app.geometry.mesh_io import SUPPORTED_SUFFIXES  # trimesh: only for a mesh
        from app.scene.from_mesh import mesh_scene

        try:  # a device or a folder says so first, whatever its name
            check_regular(path, "scene or mesh file")
        except ShadelabError as exc:
            raise SceneError(str(path), None, str(exc).removeprefix(f"{path}: ")) from None
        if path.suffix.lower() not in SUPPORTED_SUFFIXES:
            raise SceneError(str(path), None, f"neither a scene (.toml) nor a mesh file "
                             f"({', '.join(SUPPORTED_SUFFIXES)})")
        return mesh_scene(path, up, size, max_memory, images, strip)
    if up is not None:
        raise SceneError(str(path), None, "--up applies to a mesh file; a scene sets `up` "
                         "in each [[object]]")
    return load_scene(path)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a TOML scene file."""
    path = Path(path)
    source = str(path)
    try:
        text = read_input(path, SCENE_LIMIT, "scene file").decode("utf-8")
    except ShadelabError as exc:  # names the path already; say it as a scene error
        raise SceneError(source, None, str(exc).removeprefix(f"{source}: ")) from None
    except UnicodeDecodeError as exc:
        raise SceneError(source, None, f"not UTF-8 text (byte {exc.start})") from None
    check_key_parts(text, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(source, None, f"invalid TOML: {exc}") from None
    except RecursionError:
        raise SceneError(source, None, "invalid TOML: nested too deeply") from None
    return parse_scene(data, source, path.resolve().parent)


# tomllib's time grows with the square of a dotted key's parts (each prefix is looked up
# again from the root) and with a table name's parts times the keys under it: a 130 KiB
# file of one 10,000-part table name and 10,000 keys took 50 s, 290 KiB over 6 minutes.
# The deepest key of the scene format has 3 parts (`object.material.ambient`), so 8 is
# generous (a longer key is an unknown key, refused after the read anyway); at 8 the worst
# such file reads at tomllib's speed for plain keys (3.4 MiB of 8-part keys under an
# 8-part name: 6.7 s on a loaded 2-core machine, where 4 MiB of `keyN = 1` took 5.1 s).
MAX_KEY_PARTS = 8
_KEY_PART = r"""(?:(?<![A-Za-z0-9_-])[A-Za-z0-9_-]++|"(?:[^"\\\n]|\\.)*+"|'[^'\n]*+')"""
# Multi-line strings and comments are skipped whole, so a path or text with many dots
# inside a string is not a key; every other run of dot-joined parts is measured.
_KEY_SCAN = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|#[^\n]*+|'
                       rf"(?P<chain>{_KEY_PART}(?:[ \t]*+\.[ \t]*+{_KEY_PART})*+)")
_PARTS = re.compile(_KEY_PART)


def check_key_parts(text: str, source: str) -> None:
    """Refuse, before tomllib reads it, a dotted key or table name of more than
    MAX_KEY_PARTS parts (a linear scan; tomllib would take minutes). A key is on one line:
    the scan runs only where a line has that many dots."""
    if all(line.count(".") < MAX_KEY_PARTS for line in text.split("\n")):
        return
    for m in _KEY_SCAN.finditer(text):
        chain = m.group("chain")
        if chain and chain.count(".") >= MAX_KEY_PARTS and \
                len(_PARTS.findall(chain)) > MAX_KEY_PARTS:
            line = text.count("\n", 0, m.start()) + 1
            raise SceneError(source, None, f"line {line}: a dotted key or table name of "
                             f"{len(_PARTS.findall(chain)):,} parts, over the limit of "
                             f"{MAX_KEY_PARTS} (scene keys have at most 3)")


def parse_scene(data: dict, source: str = "<scene>", base_dir: Path | None = None) -> Scene:
    """Validate a scene given as a dict (the TOML's structure)."""
    r = _Reader(source)
    base_dir = base_dir or Path.cwd()
    r.keys(data, "", {"camera", "render", "light", "object"})
    objects = [_object(r, o, f"object[{i}]", base_dir) for i, o in enumerate(r.tables(data, "object"))]
    if not objects:
        raise SceneError(source, "object", "a scene needs at least one [[object]] with a mesh")
    lights = [_light(r, t, f"light[{i}]") for i, t in enumerate(r.tables(data, "light"))]
    if len(lights) > MAX_LIGHTS:
        raise SceneError(source, "light", f"{len(lights)} lights; at most {MAX_LIGHTS} are supported")
    camera = _camera(r, data["camera"]) if "camera" in data else None
    render = _render(r, data.get("render", {}))
    return Scene(objects=objects, lights=lights, camera=camera, render=render, source=source)


def _camera(r: "_Reader", t: Any) -> Camera:
    r.keys(t, "camera", {"eye", "target", "up", "fov_y", "near", "far"})
    d = Camera()
    cam = Camera(
        eye=r.vec3(t, "camera", "eye", d.eye),
        target=r.vec3(t, "camera", "target", d.target),
        up=r.vec3(t, "camera", "up", d.up),
        fov_y=r.number(t, "camera", "fov_y", d.fov_y, lo=0.0, hi=180.0, open_lo=True, open_hi=True),
        near=r.number(t, "camera", "near", d.near, lo=0.0, hi=MAX_COORDINATE, open_lo=True),
        far=r.number(t, "camera", "far", d.far, lo=0.0, hi=MAX_COORDINATE, open_lo=True),
    )
    if cam.far <= cam.near:
        raise SceneError(r.source, "camera.far", f"must be greater than near ({cam.near:g})")
    if cam.fov_y < MIN_FOV_Y:
        raise SceneError(r.source, "camera.fov_y", f"must be >= {MIN_FOV_Y:g} degrees, the narrowest "
                         f"view drawn exactly (finer pixels than float64 resolves), got {cam.fov_y!r}")
    check_camera(cam, r.source)
    return cam


def check_camera(cam: Camera, source: str) -> None:
    """Reject a camera whose view direction is undefined."""
    view = cam.target - cam.eye
    # equal, or so close that float64 rounding of the coordinates decides the direction
    lost = 8 * np.finfo(np.float64).eps * max(np.abs(cam.eye).max(), np.abs(cam.target).max())
    if not np.any(view):
        raise SceneError(source, "camera.target", "equals camera.eye: the view direction is undefined")
    if np.abs(view).max() <= lost:
        raise SceneError(source, "camera.target", "is within float64 rounding of camera.eye at these "
                         "coordinates: the view direction is undefined")
    if not np.any(cam.up):
        raise SceneError(source, "camera.up", "must not be the zero vector")
    v, u = view / np.abs(view).max(), cam.up / np.abs(cam.up).max()  # no under/overflow
    sin = np.linalg.norm(np.cross(v, u)) / (np.linalg.norm(v) * np.linalg.norm(u))
    if sin < 1e-9:
        raise SceneError(source, "camera.up", "is parallel to the view direction (target - eye)")


def _render(r: "_Reader", t: Any) -> RenderSettings:
    r.keys(t, "render", {"mode", "size", "background", "two_sided", "samples", "normal_encoding"})
    d = RenderSettings()
    return RenderSettings(
        mode=r.choice(t, "render", "mode", d.mode, MODES),
        size=r.size(t, "render", "size", d.size),
        background=r.colour(t, "render", "background", d.background),
        two_sided=r.boolean(t, "render", "two_sided", d.two_sided),
        samples=int(r.integer(t, "render", "samples", d.samples, lo=0, hi=64)),
        normal_encoding=r.choice(t, "render", "normal_encoding", d.normal_encoding, NORMAL_ENCODINGS),
    )


_LIGHT_KEYS = {"type", "position", "direction", "ambient", "diffuse", "specular",
               "attenuation", "cutoff", "beam_width", "space", "enabled"}


def _light(r: "_Reader", t: Any, key: str) -> Light:
    r.keys(t, key, _LIGHT_KEYS)
    d = Light()
    light = Light(
        type=r.choice(t, key, "type", d.type, LIGHT_TYPES),
        position=r.vec3(t, key, "position", d.position),
        direction=r.vec3(t, key, "direction", d.direction),
        ambient=r.colour(t, key, "ambient", d.ambient),
        diffuse=r.colour(t, key, "diffuse", d.diffuse),
        specular=r.colour(t, key, "specular", d.specular),
        attenuation=r.colour(t, key, "attenuation", d.attenuation),
        cutoff=r.number(t, key, "cutoff", d.cutoff, lo=0.0, hi=90.0, open_lo=True),
        beam_width=r.number(t, key, "beam_width", d.beam_width, lo=0.0),
        space=r.choice(t, key, "space", d.space, LIGHT_SPACES),
        enabled=r.boolean(t, key, "enabled", d.enabled),
    )
    if light.type != "point" and not np.any(light.direction):
        raise SceneError(r.source, f"{key}.direction", "must not be the zero vector")
    return light


_OBJECT_KEYS = {"mesh", "normals", "weighting", "crease_angle", "translate", "rotate", "scale",
                "material", "up"}


def _object(r: "_Reader", t: Any, key: str, base_dir: Path) -> SceneObject:
    from app.geometry.shapes import BUILTIN_PARAMS

    if not isinstance(t, dict) or "mesh" not in t:
        raise SceneError(r.source, f"{key}.mesh", "is required (a built-in shape or a mesh file)")
    mesh = t["mesh"]
    if not isinstance(mesh, str) or not mesh:
        raise SceneError(r.source, f"{key}.mesh", "must be a non-empty string")
    shape_params = BUILTIN_PARAMS.get(mesh, {})
    r.keys(t, key, _OBJECT_KEYS | set(shape_params))
    d = SceneObject(mesh=mesh, base_dir=base_dir)
    lo, hi = CREASE_RANGE
    obj = SceneObject(
        mesh=mesh,
        params={p: t[p] for p in shape_params if p in t},
        normals=r.choice(t, key, "normals", d.normals, NORMAL_SOURCES),
        weighting=r.choice(t, key, "weighting", d.weighting, WEIGHTINGS),
        crease_angle=r.number(t, key, "crease_angle", d.crease_angle, lo=lo, hi=hi),
        translate=r.vec3(t, key, "translate", d.translate),
        rotate=r.vec3(t, key, "rotate", d.rotate),
        scale=r.vec3(t, key, "scale", d.scale),
        material=_material(r, t.get("material", {}), f"{key}.material"),
        base_dir=base_dir,
        up=r.choice(t, key, "up", d.up, UP_AXES),
    )
    path = obj.mesh_path()
    if path is None:
        _check_shape_params(r, obj, key)
    elif not os.path.lexists(path):
        raise SceneError(r.source, f"{key}.mesh", f"'{mesh}' is neither a built-in shape "
                         f"({', '.join(BUILTIN_PARAMS)}) nor an existing file ({path})")
    else:
        try:
            check_regular(path, "mesh file")
        except ShadelabError as exc:
            raise SceneError(r.source, f"{key}.mesh", str(exc)) from None
    return obj


def _check_shape_params(r: "_Reader", obj: SceneObject, key: str) -> None:
    from app.geometry.shapes import shape_params

    try:  # check (not build: the memory budget comes first) so a bad parameter fails here
        shape_params(obj.mesh, obj.params)
    except ValueError as exc:
        param = getattr(exc, "param", None)
        raise SceneError(r.source, f"{key}.{param}" if param else f"{key}.mesh", str(exc)) from None


def _material(r: "_Reader", t: Any, key: str) -> Material:
    r.keys(t, key, {"ambient", "diffuse", "specular", "emission", "shininess"})
    d = Material()
    return Material(
        ambient=r.colour(t, key, "ambient", d.ambient),
        diffuse=r.colour(t, key, "diffuse", d.diffuse),
        specular=r.colour(t, key, "specular", d.specular),
        emission=r.colour(t, key, "emission", d.emission),
        shininess=r.number(t, key, "shininess", d.shininess, lo=0.0),
    )


class _Reader:
    """Typed, range-checked access to TOML tables, with errors naming the key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, message: str) -> SceneError:
        return SceneError(self.source, key, message)

    def keys(self, t: Any, where: str, allowed: set[str]) -> None:
        if not isinstance(t, dict):
            raise self.fail(where or "<top>", "must be a table")
        for k in t:
            if k not in allowed:
                near = difflib.get_close_matches(k, sorted(allowed), n=1)
                hint = f" (did you mean '{near[0]}'?)" if near else ""
                raise self.fail(f"{where}.{k}" if where else k, f"unknown key{hint}")

    def tables(self, data: dict, name: str) -> list:
        value = data.get(name, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.fail(name, f"must be an array of tables ([[{name}]])")
        return value

    def number(self, t: dict, where: str, k: str, default: float, lo: float | None = None,
               hi: float | None = None, open_lo: bool = False, open_hi: bool = False) -> float:
        v = t.get(k, default)
        key = f"{where}.{k}"
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(key, f"must be a finite number, got {v!r}")
        v = float(v)
        if lo is not None and (v < lo or (open_lo and v == lo)):
            raise self.fail(key, f"must be {'>' if open_lo else '>='} {lo:g}, got {v:g}")
        if hi is not None and (v > hi or (open_hi and v == hi)):
            raise self.fail(key, f"must be {'<' if open_hi else '<='} {hi:g}, got {v:g}")
        return v

    def integer(self, t: dict, where: str, k: str, default: int, lo: int, hi: int) -> int:
        v = t.get(k, default)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise self.fail(f"{where}.{k}", f"must be an integer in [{lo}, {hi}], got {v!r}")
        return v

    def vec3(self, t: dict, where: str, k: str, default: Any) -> np.ndarray:
        v = t.get(k, default)
        key = f"{where}.{k}"
        if isinstance(v, np.ndarray):
            v = v.tolist()
        ok = isinstance(v, list) and len(v) == 3
        if not ok or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
            raise self.fail(key, f"must be an array of 3 numbers, got {v!r}")
        arr = np.array(v, dtype=np.float64)
        if not np.isfinite(arr).all():
            raise self.fail(key, f"must be finite, got {v!r}")
        if (np.abs(arr) > MAX_COORDINATE).any():
            raise self.fail(key, f"must be at most {MAX_COORDINATE:g} in magnitude, got {v!r}")
        return arr

    def colour(self, t: dict, where: str, k: str, default: Any) -> np.ndarray:
        arr = self.vec3(t, where, k, default)
        if (arr < 0).any():
            raise self.fail(f"{where}.{k}", f"must be >= 0 in every component, got {arr.tolist()}")
        if (arr > MAX_INTENSITY).any():
            raise self.fail(f"{where}.{k}", f"must be <= {MAX_INTENSITY:g} in every component, "
                            f"got {arr.tolist()}")
        return arr

    def choice(self, t: dict, where: str, k: str, default: str, options: tuple[str, ...]) -> str:
        v = t.get(k, default)
        if v not in options:
            raise self.fail(f"{where}.{k}", f"must be one of {', '.join(options)}; got {v!r}")
        return v

    def boolean(self, t: dict, where: str, k: str, default: bool) -> bool:
        v = t.get(k, default)
        if not isinstance(v, bool):
            raise self.fail(f"{where}.{k}", f"must be true or false, got {v!r}")
        return v

    def size(self, t: dict, where: str, k: str, default: tuple[int, int]) -> tuple[int, int]:
        v = t.get(k, list(default))
        ok = isinstance(v, list) and len(v) == 2
        if not ok or not all(isinstance(x, int) and not isinstance(x, bool) for x in v) \
                or not all(1 <= x <= MAX_SIZE for x in v):
            raise self.fail(f"{where}.{k}", f"must be [width, height], integers in 1..{MAX_SIZE}, "
                            f"got {v!r}")
        return int(v[0]), int(v[1])
