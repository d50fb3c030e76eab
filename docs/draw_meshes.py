"""Draw docs/meshes/*.png, the pictures of docs/meshes.md, and print the figures it quotes.

    .venv/bin/python docs/draw_meshes.py

Every picture is `shadelab render MESH` as a user gets it (the mesh's default scene,
640x480 cut to 320x240 here to keep the page light, the default multisampling), beside
the same scene with one thing changed: the up axis, or the normal rule.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from app.api import render
from app.geometry.creases import BIN, choose_crease, dihedral_angles
from app.geometry.mesh_io import load_mesh_file
from app.geometry.normals import NO_SPLIT
from app.resources import bundled_meshes
from app.scene.from_mesh import mesh_scene

OUT = Path(__file__).resolve().parent / "meshes"
SIZE = (320, 240)
MESHES = bundled_meshes()


def with_normals(scene, normals: str, crease: float):
    return replace(scene, objects=[replace(scene.objects[0], normals=normals, crease_angle=crease)])


def picture(scene) -> np.ndarray:
    return render(scene, mode="phong", size=SIZE)


def pair(left: tuple[str, np.ndarray], right: tuple[str, np.ndarray], name: str) -> None:
    """Two pictures side by side, each captioned above."""
    font = ImageFont.load_default(size=14)
    w, h = SIZE
    canvas = Image.new("RGB", (2 * w + 6, h + 24), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    for i, (caption, image) in enumerate((left, right)):
        canvas.paste(Image.fromarray(image), (i * (w + 6), 24))
        draw.text((i * (w + 6) + 4, 4), caption, font=font, fill=(20, 20, 30))
    OUT.mkdir(exist_ok=True)
    canvas.save(OUT / name, optimize=True)
    print(f"wrote {OUT / name}")


def seams(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """The share of pixels (of `mask`'s, if given) whose colours differ by more than 2 levels."""
    differ = np.abs(a.astype(int) - b.astype(int)).max(axis=2) > 2
    return float(differ.mean() if mask is None else differ[mask].mean())


def up_axis() -> None:
    path = MESHES / "teapot.stl"
    pair(("teapot.stl (Z-up: STL convention)", picture(mesh_scene(path, size=SIZE))),
         ("teapot.stl --up y", picture(mesh_scene(path, "y", SIZE))), "up-axis.png")


def normal_rule() -> None:
    bunny = mesh_scene(MESHES / "bunny.ply", size=SIZE)
    default, old = picture(bunny), picture(with_normals(bunny, "computed", 30.0))
    smooth = picture(with_normals(bunny, "computed", NO_SPLIT))
    covered = np.abs(smooth.astype(int) - np.round(bunny.render.background * 255)).sum(axis=2) > 6
    print(f"bunny.ply at {SIZE[0]}x{SIZE[1]}: pixels > 2 levels from smooth: default "
          f"{seams(default, smooth):.1%}, crease 30 {seams(old, smooth):.1%} of the picture's, "
          f"{seams(old, smooth, covered):.1%} of the bunny's")
    pair(("bunny.ply (default: smooth)", default), ("bunny.ply, crease 30 (seams)", old),
         "bunny.png")
    part = mesh_scene(MESHES / "featuretype.STL", size=SIZE)
    crease = part.objects[0].crease_angle
    pair((f"featuretype.STL (default: {crease:g})", picture(part)),
         ("featuretype.STL, smooth", picture(with_normals(part, "computed", NO_SPLIT))),
         "featuretype.png")
    disk = mesh_scene(MESHES / "fandisk.obj", size=SIZE)
    crease = disk.objects[0].crease_angle
    pair((f"fandisk.obj (default: computed, {crease:g})", picture(disk)),
         ("fandisk.obj, the file's normals", picture(with_normals(disk, "auto", crease))),
         "fandisk.png")


def histograms() -> None:
    """The dihedral angles of three meshes, as the rule reads them (log counts)."""
    from matplotlib.figure import Figure

    names = ("bunny.ply", "featuretype.STL", "fandisk.obj")
    fig = Figure(figsize=(9.0, 2.4), layout="constrained")
    for ax, name in zip(fig.subplots(1, 3, sharey=True), names, strict=True):
        mesh = load_mesh_file(MESHES / name)
        angles = dihedral_angles(mesh.positions, mesh.faces)
        choice = choose_crease(angles)
        ax.hist(angles, bins=np.arange(0, 180 + BIN, BIN), color="#5b7bb0", log=True)
        if not choice.smooth:
            ax.axvline(choice.angle, color="#d62728", linewidth=1.2)
        verdict = "smooth" if choice.smooth else f"crease {choice.angle:g}°, {choice.features} edges"
        ax.set_title(f"{name}: {verdict}", fontsize=9)
        ax.set_xlabel("dihedral angle (degrees)", fontsize=8)
        ax.tick_params(labelsize=7)
        print(f"{name}: {choice}")
    fig.axes[0].set_ylabel("edges", fontsize=8)
    fig.savefig(OUT / "dihedral.png", dpi=100)
    print(f"wrote {OUT / 'dihedral.png'}")


if __name__ == "__main__":
    up_axis()
    normal_rule()
    histograms()
