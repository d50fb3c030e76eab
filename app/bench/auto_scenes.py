"""The scenes `bench auto` decides on: built-ins at several distances and shininesses,
real meshes, and the lecture's failure cases the local bound must reject."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from app.resources import bundled_meshes
from app.scene.contract import Scene
from app.scene.parse import load_scene, parse_scene

MESHES = ("bunny.ply", "fandisk.obj", "suzanne.ply", "teapot.stl")
QUICK = {"distances": (3.0, 8.0), "shininess": (8.0, 256.0), "meshes": ("bunny.ply", "suzanne.ply"),
         "sizes": ((128, 96),), "spread_size": (320, 240)}
DEFAULT = {"distances": (2.5, 5.0, 10.0), "shininess": (8.0, 64.0, 512.0), "meshes": MESHES,
           "sizes": ((320, 240),), "spread_size": (640, 480)}


def scene_data(mesh: str, distance: float, shininess: float, base: Path | None = None) -> dict:
    """The TOML data of `auto_scene` (a file `shadelab render` reads is written from it; a
    mesh file named from `base`, where given)."""
    name = str(base / mesh) if base is not None and "." in mesh else mesh
    data = {
        "render": {"samples": 0},  # single-sampled, as every measurement
        "light": [{"type": "point", "position": [3.0, 4.0, 5.0]}],
        "object": [{"mesh": name, "rotate": [20.0, 30.0, 0.0],
                    "material": {"specular": [0.8, 0.8, 0.8], "shininess": shininess}}],
    }
    if "." not in mesh:
        data["camera"] = {"eye": [0.0, 0.3 * distance, distance], "target": [0.0, 0.0, 0.0],
                          "fov_y": 40.0, "near": 0.1, "far": 4.0 * distance}
    return data


def auto_scene(mesh: str, distance: float, shininess: float, base: Path) -> Scene:
    """One object lit by a point light with the given shininess: a built-in seen from
    `distance`, a mesh file framed by the renderer's framing camera (files differ in size)."""
    where = f"d={distance:g} " if "." not in mesh else ""
    return parse_scene(scene_data(mesh, distance, shininess), source=f"<{mesh} {where}n={shininess:g}>",
                       base_dir=base)


def auto_scenes(preset: dict, specs: bool = False) -> list:
    """Built-ins at every distance and shininess, then the preset's real meshes; with
    `specs`, ((mesh, distance, shininess), scene) pairs."""
    base = bundled_meshes()
    cases = [(shape, d, n) for shape in ("sphere", "torus") for d in preset["distances"]
             for n in preset["shininess"]]
    cases += [(m, 0.0, n) for m in preset["meshes"] for n in preset["shininess"]]
    scenes = [auto_scene(*case, base) for case in cases]
    return list(zip(cases, scenes, strict=True)) if specs else scenes


def lecture_scene(stem: str) -> Scene:
    return load_scene(bundled_meshes().parent / "scenes" / "lecture" / f"{stem}.toml")


def shinier(scene: Scene, shininess: float) -> Scene:
    """`scene` with its first object's shininess replaced."""
    obj = scene.objects[0]
    return replace(scene, objects=[replace(obj, material=replace(obj.material, shininess=shininess)),
                                   *scene.objects[1:]], source=f"{scene.source} n={shininess:g}")
