"""A mesh file on its own: its default scene (app/scene/from_mesh.py), `up`, notes, and init's TOML.

Oracles: the mesh file's own extents (analytic geometry), the scene's background colour,
the formats' own conventions (glTF's specification, STL's CAD and printing use), and the
geometric face normal each pixel's triangle has; the images come from the real renderer
on the session's GL context (the `renderer` fixture).
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.errors import SceneError
from app.geometry.mesh import Mesh
from app.geometry.mesh_io import SUPPORTED_SUFFIXES, load_mesh_file
from app.geometry.normals import NO_SPLIT
from app.render.request import TARGETS, DrawRequest
from app.scene.contract import UP_AXES
from app.scene.from_mesh import file_up, mesh_scene, scene_toml
from app.scene.object_mesh import UP_ROTATIONS, reoriented
from app.scene.parse import load_scene, load_scene_or_mesh, parse_scene

SIZE = (160, 120)


def silhouette(renderer, scene, size=SIZE) -> np.ndarray:
    """Pixels that differ from the scene's background: the object's coverage."""
    renderer.load(scene)
    img = renderer.render(DrawRequest(scene.render.mode, size)).color.astype(int)
    return np.abs(img - np.round(scene.render.background * 255)).sum(axis=2) > 6


def box(mask: np.ndarray) -> tuple[int, int]:
    ys, xs = np.nonzero(mask)
    return int(np.ptp(ys)) + 1, int(np.ptp(xs)) + 1


def shared_meshes(mesh_dir: Path) -> list[Path]:
    return sorted(p for p in mesh_dir.iterdir() if p.suffix.lower() in SUPPORTED_SUFFIXES)


def test_every_shared_mesh_fills_most_of_the_frame_and_stays_inside(renderer, mesh_dir):
    meshes = shared_meshes(mesh_dir)
    assert len(meshes) >= 10
    for path in meshes:
        for size in (SIZE, (90, 160)):  # landscape and portrait
            mask = silhouette(renderer, mesh_scene(path, size=size), size)
            h, w = box(mask)
            assert max(h, w) >= 0.7 * min(mask.shape), f"{path.name} {size}: {h}x{w} pixels"
            border = np.concatenate([mask[0], mask[-1], mask[:, 0], mask[:, -1]])
            assert not border.any(), f"{path.name} {size}: cut off at the border"


@pytest.mark.parametrize("up", [None, "z"], ids=["its convention", "--up z"])
def test_teapot_is_seen_from_the_side_right_way_up(renderer, mesh_dir, up):
    path = mesh_dir / "teapot.stl"
    extent = np.ptp(load_mesh_file(path).positions, axis=0)  # Z-up file: x long, z height
    side, top = extent[2] / extent[0], extent[1] / extent[0]
    scene = mesh_scene(path, up, SIZE)
    cam = scene.camera  # level the camera so the silhouette's ratio is the extents' ratio
    cam.eye = cam.target + np.array([0.0, 0.0, np.linalg.norm(cam.eye - cam.target)])
    mask = silhouette(renderer, scene)
    h, w = box(mask)
    assert abs(h / w - side) < 0.1 < abs(h / w - top), (h / w, side, top)
    rows = np.nonzero(mask.any(axis=1))[0]
    top_width, bottom_width = (mask[r].sum() for r in (rows[1], rows[-2]))
    assert top_width < bottom_width / 2  # the lid's knob is at the top, the base at the bottom


@pytest.mark.parametrize("up", UP_AXES)
def test_each_up_axis_is_turned_to_plus_y_without_mirroring(up):
    axis = np.zeros(3)
    axis["xyz".index(up[-1])] = -1.0 if up.startswith("-") else 1.0
    turned = reoriented(Mesh([axis, [0.0, 0.0, 0.0], [0.5, 0.5, 0.5]], [[0, 1, 2]], None), up)
    assert np.array_equal(turned.positions[0], [0.0, 1.0, 0.0])
    assert np.linalg.det(UP_ROTATIONS[up]) == 1.0
    assert set(UP_ROTATIONS) == set(UP_AXES)


# The up axis each format's convention gives (issue 24): glTF's specification says +Y; STL,
# the format of CAD and 3D printing, is +Z there; the others' scans and exports are +Y.
CONVENTIONS = {".stl": "z", ".glb": "y", ".gltf": "y", ".obj": "y", ".ply": "y", ".off": "y"}


def test_without_up_each_format_gets_its_conventional_up_axis(mesh_dir):
    assert set(CONVENTIONS) == {s.lower() for s in SUPPORTED_SUFFIXES}
    for suffix, axis in CONVENTIONS.items():
        assert file_up(Path(f"part{suffix.upper()}"))[0] == axis, suffix
    for path in shared_meshes(mesh_dir):
        assert mesh_scene(path).objects[0].up == CONVENTIONS[path.suffix.lower()], path.name
    teapot = mesh_scene(mesh_dir / "teapot.stl")
    assert teapot.notes[0] == "teapot.stl: Z-up (STL convention); --up y to override"
    assert mesh_scene(mesh_dir / "teapot.stl", "y").objects[0].up == "y"  # --up wins, silently
    assert not any("-up" in n for n in mesh_scene(mesh_dir / "teapot.stl", "y").notes)
    assert not any("-up" in n for n in mesh_scene(mesh_dir / "Duck.glb").notes)


def test_notes_name_what_the_file_has_and_the_picture_does_not(mesh_dir):
    assert mesh_scene(mesh_dir / "Duck.glb").notes == [
        "Duck.glb: texture ignored; material from the scene"]
    _, stl = mesh_scene(mesh_dir / "teapot.stl").notes
    assert stl.startswith("teapot.stl: per-face normals only: vertex normals computed, ")
    assert "feature edges over 52.5° kept sharp" in stl
    # the file's own notes (faces dropped on load) come first, in the same channel
    assert mesh_scene(mesh_dir / "bunny.ply").notes == [
        f"{mesh_dir / 'bunny.ply'}: dropped 87 duplicated faces of 16301 (each surface is drawn once)"]
    (disk,) = mesh_scene(mesh_dir / "fandisk.obj").notes
    assert disk.startswith("fandisk.obj: its normals smooth 456 of 456 feature edges over 57.5°")


def face_normal_agreement(renderer, scene, size=(320, 240)) -> float:
    """The share of covered pixels whose shading normal (Phong's float target) lies within
    5 degrees of their triangle's own geometric normal (flat's): 1 where every face keeps
    its plane, low where normals are averaged across edges."""
    renderer.load(scene)
    phong = renderer.render(DrawRequest("phong", size, outputs={TARGETS}))
    flat = renderer.render(DrawRequest("flat", size, outputs={TARGETS}))
    covered = phong.covered & flat.covered
    n, f = (t.normal[..., :3][covered].astype(np.float64) for t in (phong, flat))
    cosine = np.abs(np.einsum("ij,ij->i", n, f)) / np.linalg.norm(n, axis=1) / np.linalg.norm(f, axis=1)
    return float(np.mean(cosine > np.cos(np.radians(5.0))))


def with_normals(scene, normals: str, crease: float):
    return replace(scene, objects=[replace(scene.objects[0], normals=normals, crease_angle=crease)])


def test_the_scanned_bunny_gets_no_seams(renderer, mesh_dir):
    """Issue 24: at a 30-degree crease the bunny splits along sawtooth seams; by default it is
    drawn exactly as with smooth normals (crease 180)."""
    scene = mesh_scene(mesh_dir / "bunny.ply", size=(320, 240))
    assert (scene.objects[0].normals, scene.objects[0].crease_angle) == ("auto", NO_SPLIT)

    def picture(s) -> np.ndarray:
        renderer.load(s)
        return renderer.render(DrawRequest("phong", (320, 240), samples=0)).color.astype(int)

    default, smooth = picture(scene), picture(with_normals(scene, "computed", NO_SPLIT))
    seams = picture(with_normals(scene, "computed", 30.0))
    assert (np.abs(default - smooth).max(axis=2) > 2).mean() == 0.0
    assert (np.abs(seams - smooth).max(axis=2) > 2).mean() > 0.02  # what the old default did


@pytest.mark.parametrize("name", ["featuretype.STL", "fandisk.obj"])
def test_cad_parts_keep_their_edges(renderer, mesh_dir, name):
    """The CAD parts' faces keep their planes up to the edges: at least 95 % of pixels shade
    within 5 degrees of their face's normal, where smoothing across the edges (crease 180,
    or fandisk's own shared-vertex normals) leaves under 75 %."""
    scene = mesh_scene(mesh_dir / name, size=(320, 240))
    assert face_normal_agreement(renderer, scene) >= 0.95
    assert face_normal_agreement(renderer, with_normals(scene, "computed", NO_SPLIT)) < 0.75
    if name == "fandisk.obj":
        assert scene.objects[0].normals == "computed"  # the file's smooth over the creases
        assert face_normal_agreement(renderer, with_normals(scene, "file", NO_SPLIT)) < 0.75


def test_init_toml_loads_back_to_the_same_scene(mesh_dir, tmp_path):
    out = tmp_path / "scene.toml"
    out.write_text(scene_toml(mesh_dir / "teapot.stl", out, "z"))
    a, b = mesh_scene(mesh_dir / "teapot.stl", "z"), load_scene(out)
    for f in ("eye", "target", "up", "fov_y", "near", "far"):
        assert np.array_equal(getattr(a.camera, f), getattr(b.camera, f)), f
    for la, lb in zip(a.lights, b.lights, strict=True):
        assert all(np.array_equal(getattr(la, f), getattr(lb, f)) for f in vars(la))
    assert b.objects[0].mesh_path().resolve() == (mesh_dir / "teapot.stl").resolve()
    assert b.objects[0].up == "z" and "#" in out.read_text()


def test_up_key_is_validated_and_up_is_refused_for_a_scene_file(tmp_path):
    with pytest.raises(SceneError, match=r"object\[0\]\.up: must be one of"):
        parse_scene({"object": [{"mesh": "sphere", "up": "w"}]})
    assert parse_scene({"object": [{"mesh": "sphere", "up": "-x"}]}).objects[0].up == "-x"
    scene = tmp_path / "s.toml"
    scene.write_text("[[object]]\nmesh = 'sphere'\n")
    with pytest.raises(SceneError, match="--up applies to a mesh file"):
        load_scene_or_mesh(scene, up="z")
    (tmp_path / "notes.txt").write_text("v 0 0 0\n")
    with pytest.raises(SceneError, match=r"notes.txt: neither a scene \(\.toml\) nor a mesh file"):
        load_scene_or_mesh(tmp_path / "notes.txt")
    with pytest.raises(SceneError, match=r"missing.ply: no such scene or mesh file"):
        load_scene_or_mesh(tmp_path / "missing.ply")


def test_the_viewer_takes_up_for_a_mesh_and_leaves_a_scene_file_its_own(mesh_dir):
    from app.viewer.options import build_parser, options_from_args
    from app.viewer.scene_source import SceneSource

    options = options_from_args(build_parser().parse_args([str(mesh_dir / "teapot.stl"), "--up", "z"]))
    assert SceneSource(mesh_dir / "teapot.stl", options.up).load().objects[0].up == "z"
    scene = SceneSource(None, "z").load()  # the bundled scene: --up does not apply to it
    assert all(o.up == "y" for o in scene.objects)


def test_the_viewer_says_what_a_mesh_file_has_that_it_does_not_draw(gl_headless, mesh_dir, capsys):
    from app.viewer.options import ViewerOptions
    from tests.support.viewer import HeadlessViewer

    v = HeadlessViewer(gl_headless, mesh_dir / "Duck.glb", (64, 48), ViewerOptions())
    try:
        assert v.frame()
        assert v.controller.status.message == "note: Duck.glb: texture ignored; material from the scene"
    finally:
        v.close()
    assert "shadelab view: note: Duck.glb: texture ignored" in capsys.readouterr().err


def test_the_viewer_says_a_meshs_dropped_faces_once_per_load_on_the_hud_and_terminal(
        gl_headless, mesh_dir, capsys):
    from app.viewer.options import ViewerOptions
    from tests.support.viewer import HeadlessViewer

    note = f"{mesh_dir / 'bunny.ply'}: dropped 87 duplicated faces of 16301 (each surface is drawn once)"
    v = HeadlessViewer(gl_headless, mesh_dir / "bunny.ply", (64, 48), ViewerOptions())
    try:
        assert v.frame()
        assert v.controller.status.message == f"note: {note.replace(str(mesh_dir) + '/', '')}"
        assert capsys.readouterr().err.count(note) == 1
        v.controller.reload_scene()  # the file is parsed from the cache: the note is said again
        v.settle()
        assert capsys.readouterr().err.count(note) == 1
    finally:
        v.close()


def test_a_renderer_gathers_a_loads_notes_once_and_loading_prints_nothing(gl_ctx, mesh_dir, capfd):
    from app.render.renderer import Renderer
    from app.scene.parse import parse_scene

    bunny = str(mesh_dir / "bunny.ply")
    scene = parse_scene({"object": [{"mesh": bunny}, {"mesh": bunny, "translate": [1, 0, 0]}]})
    r = Renderer(gl_ctx)
    try:
        r.load(scene)
        assert r.notes == [f"{bunny}: dropped 87 duplicated faces of 16301 (each surface is drawn once)"]
        r.load(parse_scene({"object": [{"mesh": "sphere"}]}))
        assert r.notes == []
    finally:
        r.release()
    assert capfd.readouterr().err == ""  # a library load says nothing by itself
