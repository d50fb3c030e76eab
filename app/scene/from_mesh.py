"""A mesh file on its own as a scene: framed tightly, a key and a fill light, a neutral material.

`shadelab render MESH`, `view MESH` and `init MESH` all start from `mesh_scene`,
and `scene_toml` writes the same scene as a TOML file that loads back to it
exactly (floats are written as their shortest round-trip repr). Without `--up`, the
file's format names its up axis (`file_up`); the normals follow the mesh's own
dihedral angles (`mesh_normals`, app/geometry/creases.py): smooth for a scan, split at
the gap before its feature edges for a CAD part. docs/meshes.md shows both.
"""

import os
from pathlib import Path

import numpy as np

from app.errors import ShadelabError
from app.files import SCENE_LIMIT, read_input
from app.geometry.creases import CreaseChoice, choose_crease, dihedral_angles, smoothed_features
from app.geometry.mesh import Mesh
from app.geometry.mesh_io import load_mesh_file
from app.resources import default_scene_path
from app.scene.budget import check_mesh_file
from app.scene.contract import (
    UP_AXES,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from app.scene.frame import box_corners, framing_camera
from app.scene.object_mesh import reoriented

# Each format's up axis when the user gives none: glTF is +Y by its specification; STL,
# the format of CAD and 3D printing, is +Z by their convention; the others (scans, DCC
# exports) are +Y.
UP_CONVENTIONS = {".stl": ("z", "STL convention"), ".gltf": ("y", "glTF specification"),
                  ".glb": ("y", "glTF specification")}
# A file's own normals are replaced by computed ones when at least this share of the
# feature edges its dihedral angles show are smoothed over by them (shared vertices).
SMOOTHED_FEATURES = 0.5


def file_up(path: str | Path) -> tuple[str, str]:
    """A mesh file's up axis by its format's convention, and why (empty for the default +Y)."""
    return UP_CONVENTIONS.get(Path(path).suffix.lower(), ("y", ""))


def mesh_normals(mesh: Mesh) -> tuple[str, CreaseChoice, str]:
    """The normals option, crease choice and a note (or "") for a mesh file on its own: the
    file's normals unless they smooth over most of its feature edges; computed ones split
    at the crease its dihedral angles call for (app/geometry/creases.py)."""
    choice = choose_crease(dihedral_angles(mesh.positions, mesh.faces))
    if mesh.normals is None:  # said when the file had normals of another kind (STL's)
        how = "smooth (no feature edges: a scan or a smooth surface)" if choice.smooth else \
            f"{choice.features} feature edges over {choice.angle:g}° kept sharp"
        note = f"per-face normals only: vertex normals computed, {how}" \
            if "per-face normals" in mesh.unused else ""
        return "auto", choice, note
    if choice.smooth:
        return "auto", choice, ""
    shared = smoothed_features(mesh.positions, mesh.faces, choice.angle)
    if shared < SMOOTHED_FEATURES * choice.features:
        return "auto", choice, ""
    return "computed", choice, (f"its normals smooth {shared} of {choice.features} feature edges "
                                f"over {choice.angle:g}°: normals computed, split there "
                                f"(normals = \"file\" in a scene keeps the file's)")


def _unit(v: list[float]) -> np.ndarray:
    return np.array(v) / np.linalg.norm(v)


def mesh_lights() -> list[Light]:
    """A warm key light from the upper left and a dim cool fill from the right, both in camera
    space (they travel with the camera, so an orbit in the viewer keeps the object lit)."""
    key = Light(type="directional", space="camera", direction=_unit([0.5, -0.6, -0.62]),
                ambient=np.full(3, 0.12), diffuse=np.array([0.95, 0.9, 0.82]),
                specular=np.array([0.9, 0.9, 0.85]))
    fill = Light(type="directional", space="camera", direction=_unit([-0.8, 0.1, -0.45]),
                 ambient=np.full(3, 0.03), diffuse=np.array([0.25, 0.3, 0.4]),
                 specular=np.full(3, 0.1))
    return [key, fill]


def mesh_material() -> Material:
    """A light grey clay: shows shape, with a soft highlight."""
    return Material(ambient=np.full(3, 0.7), diffuse=np.array([0.74, 0.72, 0.69]),
                    specular=np.full(3, 0.35), shininess=48.0)


def mesh_scene(path: str | Path, up: str | None = None, size: tuple[int, int] | None = None,
               max_memory: int | None = None, images: int = 1, strip: bool = False) -> Scene:
    """The default scene for one mesh file, for an image of `size` (default: the contract's),
    with `up` its up axis (None: the format's, `file_up`). Raises MeshError for a bad file.
    The file is framed from its vertices, so it is loaded here: first its memory estimate,
    with the `images` the command keeps at once (`strip`: joined), must fit `max_memory`
    (app/scene/budget.py; default half the available memory), as a scene's must."""
    path = Path(path)
    render = RenderSettings() if size is None else RenderSettings(size=size)
    axis, why = (up, "") if up is not None else file_up(path)
    base_dir = Path(path.absolute().parent)
    check_mesh_file(SceneObject(mesh=path.name, base_dir=base_dir), render, max_memory,
                    str(path), images, strip)
    raw = load_mesh_file(path)
    normals, choice, normals_note = mesh_normals(raw)
    obj = SceneObject(mesh=path.name, base_dir=base_dir, up=axis,
                      normals=normals, crease_angle=choice.angle, material=mesh_material())
    mesh = reoriented(raw, axis)
    scene = Scene(objects=[obj])  # the object alone, untransformed: its own box's corners
    camera = framing_camera(mesh.positions, render.size[0] / render.size[1],
                            box_corners(scene, [mesh.positions]))
    up_note = [f"{path.name}: {axis.upper()}-up ({why}); --up y to override"] if why and axis != "y" \
        else []
    return Scene(objects=[obj], lights=mesh_lights(), camera=camera, render=render,
                 source=str(path),
                 notes=[*mesh.notes, *up_note, *_notes(path.name, mesh.unused, normals_note)])


def _notes(name: str, unused: tuple[str, ...], normals: str) -> list[str]:
    """One line for what the file has that the picture will not show, and how its normals
    were chosen when that is not simply the file's."""
    parts = [f"{what} ignored" for what in unused if what in ("texture", "colours")]
    if "material" in unused:
        parts.append("material from the scene")
    if normals:
        parts.append(normals)
    return [f"{name}: {'; '.join(parts)}"] if parts else []


def scene_toml(mesh: Path | None, out: Path, up: str | None = None) -> str:
    """The text of `shadelab init`: `mesh`'s default scene as commented TOML, with the mesh
    path relative to `out`'s folder; without a mesh, the bundled scene's file as it is.
    `up`: the mesh's up axis (None: its format's)."""
    if mesh is None:
        if up is not None:
            raise ShadelabError("init: --up needs a mesh file")
        return read_input(default_scene_path(), SCENE_LIMIT, "scene file").decode()
    ref = os.path.relpath(Path(mesh).absolute(), Path(out).absolute().parent)
    if ref.startswith(".."):  # not beside or below the scene: a path that survives moving it
        ref = str(Path(mesh).absolute())
    mesh_key = toml_string(ref, "the mesh's path")  # before the work: a name TOML cannot hold
    scene = mesh_scene(mesh, up)
    cam, r, obj, m = scene.camera, scene.render, scene.objects[0], scene.objects[0].material
    key, fill = scene.lights
    text = "\n".join([
        f"# A scene for {_comment(Path(mesh).name)}, written by `shadelab init`: edit it, then",
        f"# `shadelab render {_comment(out.name)}` or `shadelab view {_comment(out.name)}`. Every key but",
        "# [[object]] mesh is optional (docs/scene-format.md lists them all).",
        "",
        "# Framed from the front (+z) and a little above (about 17 degrees), at the nearest",
        "# distance where every vertex is inside the image with a 6 % rim (docs/meshes.md).",
        "[camera]",
        f"eye = {_vec(cam.eye)}",
        f"target = {_vec(cam.target)}",
        f"up = {_vec(cam.up)}",
        f"fov_y = {cam.fov_y!r}  # vertical field of view, degrees",
        f"near = {cam.near!r}",
        f"far = {cam.far!r}",
        "",
        "[render]",
        f'mode = "{r.mode}"  # flat | gouraud | phong',
        f"size = [{r.size[0]}, {r.size[1]}]",
        f"samples = {r.samples}  # multisampling (anti-aliasing); 0: one sample per pixel",
        f"background = {_vec(r.background)}",
        f"two_sided = {str(r.two_sided).lower()}  # light back faces too (open meshes, soups)",
        "",
        "# Key light: warm, from the upper left. In camera space (x right, y up, z towards",
        "# the viewer), so it moves with the camera when you orbit in the viewer.",
        *_light_lines(key),
        "",
        "# Fill light: dim and cool, from the right, so the side away from the key keeps its shape.",
        *_light_lines(fill),
        "",
        "[[object]]",
        f"mesh = {mesh_key}",
        f'up = "{obj.up}"  # the file\'s up axis: {", ".join(UP_AXES)} ({_up_comment(mesh, up)})',
        f'normals = "{obj.normals}"  # auto: the file\'s vertex normals if it has them, else computed',
        f"crease_angle = {obj.crease_angle!r}  # computed normals keep edges sharper than this "
        "(180: smooth); chosen from the mesh's dihedral angles",
        "[object.material]",
        f"ambient = {_vec(m.ambient)}",
        f"diffuse = {_vec(m.diffuse)}",
        f"specular = {_vec(m.specular)}",
        f"shininess = {m.shininess!r}",
        "",
    ])
    _check_round_trip(text, ref)
    return text


def toml_string(text: str, what: str) -> str:
    """`text` as a TOML basic string: quotes, backslashes and control characters escaped.
    A name that is not UTF-8 (undecodable bytes arrive as lone surrogates) has no TOML
    spelling at all: a one-line error, not a scene file that does not parse."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ShadelabError(f"{what} {text.encode('utf-8', 'backslashreplace').decode()!s} is not "
                            f"valid UTF-8 (at character {exc.start}), which a TOML scene cannot name; "
                            "rename the file") from None
    escaped = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n",
               "\f": "\\f", "\r": "\\r"}
    return '"' + "".join(escaped.get(c) or (f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F
                                              else c) for c in text) + '"'


def _comment(text: str) -> str:
    """`text` safe inside a TOML comment (one line, no control characters)."""
    return "".join(c if c.isprintable() else "?" for c in text)


def _check_round_trip(text: str, ref: str) -> None:
    """The scene file parses, and names the mesh it was written for (belt and braces)."""
    import tomllib

    try:
        mesh = tomllib.loads(text)["object"][0]["mesh"]
    except (tomllib.TOMLDecodeError, KeyError, IndexError) as exc:
        raise ShadelabError(f"init: the scene for {_comment(ref)} would not be valid TOML "
                            f"({exc})") from None
    if mesh != ref:
        raise ShadelabError(f"init: the scene would name {_comment(mesh)}, not {_comment(ref)}")


def _up_comment(mesh: Path, up: str | None) -> str:
    if up is not None:
        return "given with --up"
    axis, why = file_up(mesh)
    return f"the {why}" if why else "the default for this format"


def _light_lines(light: Light) -> list[str]:
    return ["[[light]]", f'type = "{light.type}"', f'space = "{light.space}"',
            f"direction = {_vec(light.direction)}  # where the light travels",
            *(f"{k} = {_vec(getattr(light, k))}" for k in ("ambient", "diffuse", "specular"))]


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"
