"""A mesh file on its own as a scene: framed tightly, a key and a fill light, a neutral material.

`shadelab render MESH`, `view MESH` and `init MESH` all start from `mesh_scene`,
and `scene_toml` writes the same scene as a TOML file that loads back to it
exactly (floats are written as their shortest round-trip repr).
"""

import os
from pathlib import Path

import numpy as np

from app.errors import ShadelabError
from app.files import SCENE_LIMIT, read_input
from app.geometry.mesh_io import load_mesh_file
from app.resources import default_scene_path
from app.scene.budget import check_mesh_file
from app.scene.contract import (
    UP_AXES,
    Camera,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from app.scene.object_mesh import reoriented

# Computed normals keep edges sharper than this (the auto-smooth default of DCC tools),
# so CAD parts keep their edges and scanned or subdivided surfaces stay smooth.
MESH_CREASE_ANGLE = 30.0
# The part of each half of the image left empty around the mesh, so it never touches the border.
FRAME_RIM = 0.06
# The view is from the front (+Z) and a little above: the top shows, as in a product shot.
VIEW_DIRECTION = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])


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


def framing_camera(positions: np.ndarray, size: tuple[int, int]) -> Camera:
    """The nearest camera, looking along VIEW_DIRECTION at the bounding box's centre, that has
    every vertex inside the image of this size, a FRAME_RIM from the border.

    Fitting the vertices rather than their bounding sphere keeps a cube or a long
    part as large as it can be (a sphere would leave a box at two thirds of the frame).
    """
    camera = Camera()
    p = positions[np.isfinite(positions).all(axis=1)]
    centre = (p.min(axis=0) + p.max(axis=0)) / 2
    radius = float(np.linalg.norm(p - centre, axis=1).max())
    if not radius > 0:  # a single point: any small distance
        radius = max(1e-6, 1e-12 * float(np.abs(centre).max()))
    right = np.cross(-VIEW_DIRECTION, camera.up)
    right /= np.linalg.norm(right)
    basis = np.stack([right, np.cross(right, -VIEW_DIRECTION), VIEW_DIRECTION])
    tan = np.tan(np.radians(camera.fov_y) / 2) * np.array([size[0] / size[1], 1.0]) * (1 - FRAME_RIM)
    for _ in range(3):  # fit, then move the target to the middle of the projected extent
        x, y, z = ((p - centre) @ basis.T).T
        # vertex i is inside when |x_i| <= (D - z_i) tan_x, and the same for y; and before the eye
        distance = float(max((z + np.abs(x) / tan[0]).max(), (z + np.abs(y) / tan[1]).max(),
                             z.max() + 0.1 * radius))
        seen = np.stack([x, y], axis=1) / (distance - z)[:, None]  # tangents of the view angles
        centre = centre + (seen.max(axis=0) + seen.min(axis=0)) / 2 * distance @ basis[:2]
    camera.target = centre
    camera.eye = centre + VIEW_DIRECTION * distance
    camera.near = (distance - float(z.max())) * 0.9
    camera.far = (distance - float(z.min())) * 1.1
    return camera


def mesh_scene(path: str | Path, up: str = "y", size: tuple[int, int] | None = None,
               max_memory: int | None = None) -> Scene:
    """The default scene for one mesh file, for an image of `size` (default: the contract's).
    The file is framed from its vertices, so it is loaded here: first its memory estimate
    must fit `max_memory` (app/scene/budget.py; default half the available memory)."""
    path = Path(path)
    render = RenderSettings() if size is None else RenderSettings(size=size)
    obj = SceneObject(mesh=path.name, base_dir=Path(path.absolute().parent), up=up,
                      crease_angle=MESH_CREASE_ANGLE, material=mesh_material())
    check_mesh_file(obj, max_memory, str(path))
    mesh = reoriented(load_mesh_file(path), up)
    camera = framing_camera(mesh.positions, render.size)
    return Scene(objects=[obj], lights=mesh_lights(), camera=camera, render=render,
                 source=str(path),
                 notes=[*mesh.notes, *_notes(path.name, mesh.unused, mesh.normals is None)])


def _notes(name: str, unused: tuple[str, ...], computed: bool) -> list[str]:
    """One line for what the file has that the picture will not show."""
    parts = [f"{what} ignored" for what in unused if what in ("texture", "colours")]
    if "material" in unused:
        parts.append("material from the scene")
    if "per-face normals" in unused and computed:
        parts.append(f"per-face normals only: vertex normals computed, edges over "
                     f"{MESH_CREASE_ANGLE:g}° kept sharp")
    return [f"{name}: {'; '.join(parts)}"] if parts else []


def scene_toml(mesh: Path | None, out: Path, up: str = "y") -> str:
    """The text of `shadelab init`: `mesh`'s default scene as commented TOML, with the mesh
    path relative to `out`'s folder; without a mesh, the bundled scene's file as it is."""
    if mesh is None:
        if up != "y":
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
        "# Framed from the front (+z) and a little above, at the distance where the mesh's",
        "# bounding sphere just fits the image.",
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
        f'up = "{obj.up}"  # the file\'s up axis: {", ".join(UP_AXES)}',
        f'normals = "{obj.normals}"  # auto: the file\'s vertex normals if it has them, else computed',
        f"crease_angle = {obj.crease_angle!r}  # computed normals keep edges sharper than this",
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


def _light_lines(light: Light) -> list[str]:
    return ["[[light]]", f'type = "{light.type}"', f'space = "{light.space}"',
            f"direction = {_vec(light.direction)}  # where the light travels",
            *(f"{k} = {_vec(getattr(light, k))}" for k in ("ambient", "diffuse", "specular"))]


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"
