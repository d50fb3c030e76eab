"""A mesh file on its own as a scene: framed tightly, a key and a fill light, a neutral material.

`shadelab render MESH`, `view MESH` and `init MESH` all start from `mesh_scene`,
and `scene_toml` writes the same scene as a TOML file that loads back to it
exactly (floats are written as their shortest round-trip repr).
"""

import json
import os
from pathlib import Path

import numpy as np

from app.errors import ShadelabError
from app.files import SCENE_LIMIT, read_input
from app.geometry.mesh_io import load_mesh_file
from app.resources import default_scene_path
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

# Computed normals keep edges sharper than this (the auto-smooth default of DCC tools),
# so CAD parts keep their edges and scanned or subdivided surfaces stay smooth.
MESH_CREASE_ANGLE = 30.0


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


def mesh_scene(path: str | Path, up: str = "y", size: tuple[int, int] | None = None) -> Scene:
    """The default scene for one mesh file, for an image of `size` (default: the contract's)."""
    path = Path(path)
    render = RenderSettings() if size is None else RenderSettings(size=size)
    obj = SceneObject(mesh=path.name, base_dir=Path(path.absolute().parent), up=up,
                      crease_angle=MESH_CREASE_ANGLE, material=mesh_material())
    mesh = reoriented(load_mesh_file(path), up)
    scene = Scene(objects=[obj])  # the object alone, untransformed: its own box's corners
    camera = framing_camera(mesh.positions, render.size[0] / render.size[1],
                            box_corners(scene, [mesh.positions]))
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
    scene = mesh_scene(mesh, up)
    ref = os.path.relpath(Path(mesh).absolute(), Path(out).absolute().parent)
    if ref.startswith(".."):  # not beside or below the scene: a path that survives moving it
        ref = str(Path(mesh).absolute())
    cam, r, obj, m = scene.camera, scene.render, scene.objects[0], scene.objects[0].material
    key, fill = scene.lights
    return "\n".join([
        f"# A scene for {Path(mesh).name}, written by `shadelab init`: edit it, then",
        f"# `shadelab render {out.name}` or `shadelab view {out.name}`. Every key but",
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
        f"mesh = {json.dumps(ref)}",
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


def _light_lines(light: Light) -> list[str]:
    return ["[[light]]", f'type = "{light.type}"', f'space = "{light.space}"',
            f"direction = {_vec(light.direction)}  # where the light travels",
            *(f"{k} = {_vec(getattr(light, k))}" for k in ("ambient", "diffuse", "specular"))]


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"
