"""The scene contract: defaults, and errors that name the file and the key."""

from pathlib import Path

import numpy as np
import pytest

from app.errors import SceneError
from app.render.renderer import Renderer
from app.render.request import DrawRequest
from app.scene.frame import prepare_frame, scene_lights
from app.scene.parse import load_scene, parse_scene

MINIMAL = {"object": [{"mesh": "sphere"}]}


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_a_scene_can_be_one_object_and_everything_else_defaults():
    s = parse_scene(MINIMAL)
    assert s.render.mode == "phong" and s.render.size == (640, 480) and s.render.two_sided
    assert s.camera is None
    lights = scene_lights(s)
    assert len(lights) == 1 and lights[0].type == "directional" and lights[0].space == "camera"
    o = s.objects[0]
    assert (o.normals, o.weighting, o.crease_angle) == ("auto", "angle", 180.0)
    np.testing.assert_array_equal(o.scale, [1, 1, 1])


# The defaults docs/scene-format.md lists, key by key: the oracle for an empty table.
DOCUMENTED_DEFAULTS = {
    "camera": {"eye": [0.0, 1.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
               "fov_y": 40.0, "near": 0.1, "far": 50.0},
    "render": {"mode": "phong", "size": (640, 480), "background": [0.1, 0.1, 0.15],
               "two_sided": True, "samples": 4, "normal_encoding": "float32"},
    "light": {"type": "point", "position": [2.0, 4.0, 4.0], "direction": [-0.4, -0.8, -0.8],
              "ambient": [0.0, 0.0, 0.0], "diffuse": [1.0, 1.0, 1.0], "specular": [1.0, 1.0, 1.0],
              "attenuation": [1.0, 0.0, 0.0], "cutoff": 30.0, "beam_width": 20.0, "space": "world",
              "enabled": True},
    "object": {"normals": "auto", "weighting": "angle", "crease_angle": 180.0,
               "translate": [0.0, 0.0, 0.0], "rotate": [0.0, 0.0, 0.0], "scale": [1.0, 1.0, 1.0]},
    "material": {"ambient": [0.2, 0.2, 0.2], "diffuse": [0.8, 0.8, 0.8], "specular": [0.5, 0.5, 0.5],
                 "emission": [0.0, 0.0, 0.0], "shininess": 32.0},
}


def test_empty_tables_parse_to_the_documented_defaults(tmp_path):
    s = parse_scene({"camera": {}, "render": {}, "light": [{}],
                     "object": [{"mesh": "sphere", "material": {}}]}, base_dir=tmp_path)
    parsed = {"camera": s.camera, "render": s.render, "light": s.lights[0], "object": s.objects[0],
              "material": s.objects[0].material}
    for table, defaults in DOCUMENTED_DEFAULTS.items():
        for key, want in defaults.items():
            np.testing.assert_array_equal(getattr(parsed[table], key), want, err_msg=f"{table}.{key}")


def test_the_headlight_follows_the_camera(gl_ctx):
    r = Renderer(gl_ctx)
    r.load(parse_scene(MINIMAL))
    frame = prepare_frame(r.scene, r.scene_camera, 1.0)
    np.testing.assert_allclose(frame.lights[0].direction, [0, 0, -1])
    r.release()


def test_without_a_camera_the_objects_are_framed(gl_ctx):
    r = Renderer(gl_ctx)
    r.load(parse_scene({"render": {"size": [64, 64]},  # framed for the scene's own size
                        "object": [{"mesh": "cube", "translate": [10.0, 0.0, 0.0],
                                    "scale": [3.0, 3.0, 3.0]}]}))
    image = r.render(DrawRequest("phong")).color
    covered = (image != image[0, 0]).any(axis=-1)
    assert 0.1 < covered.mean() < 0.9  # in view, not filling the frame
    ys, xs = np.nonzero(covered)  # inside the frame's rim (6 % of each half), and centred
    assert ys.min() >= 1 and xs.min() >= 1 and ys.max() <= 62 and xs.max() <= 62
    assert abs((xs.min() + xs.max()) / 2 - 31.5) <= 1.5 and abs((ys.min() + ys.max()) / 2 - 31.5) <= 1.5
    r.release()


def test_the_bundled_default_scene_loads():
    from app.resources import default_scene_path

    s = load_scene(default_scene_path())
    assert len(s.objects) >= 3 and {lt.type for lt in s.lights} >= {"spot", "point"}


@pytest.mark.parametrize(("text", "key", "words"), [
    ("[[object]]\nmesh = 'sphere'\nsegmnts = 3\n", "object[0].segmnts", "did you mean 'segments'"),
    ("[[object]]\nmesh = 'teapot.obj'\n", "object[0].mesh", "neither a built-in"),
    ("[[object]]\n", "object[0].mesh", "required"),
    ("[camera]\neye = [0, 0]\n[[object]]\nmesh = 'cube'\n", "camera.eye", "3 numbers"),
    ("[camera]\neye = [0, 0, 0]\ntarget = [0, 0, 0]\n[[object]]\nmesh = 'cube'\n",
     "camera.target", "equals camera.eye"),
    ("[camera]\neye = [0, 0, 4]\nup = [0, 0, -1]\n[[object]]\nmesh = 'cube'\n", "camera.up", "parallel"),
    ("[camera]\nnear = 2.0\nfar = 1.0\n[[object]]\nmesh = 'cube'\n", "camera.far", "greater"),
    ("[render]\nmode = 'toon'\n[[object]]\nmesh = 'cube'\n", "render.mode", "one of"),
    ("[render]\nsize = [0, 10]\n[[object]]\nmesh = 'cube'\n", "render.size", "1..16384"),
    ("[[light]]\ntype = 'spot'\ncutoff = 120.0\n[[object]]\nmesh = 'cube'\n",
     "light[0].cutoff", "<= 90"),
    ("[[light]]\nattenuation = [1.0, -0.5, 0.0]\n[[object]]\nmesh = 'cube'\n",
     "light[0].attenuation", ">= 0"),
    ("[[light]]\ntype = 'directional'\ndirection = [0, 0, 0]\n[[object]]\nmesh = 'cube'\n",
     "light[0].direction", "zero vector"),
    ("[[object]]\nmesh = 'cube'\n[object.material]\nshininess = -1.0\n",
     "object[0].material.shininess", ">= 0"),
    ("[[object]]\nmesh = 'sphere'\nsegments = 2\n", "object[0].segments", "from 3 to"),
    ("[[object]]\nmesh = 'cube'\nscale = [1, 'a', 1]\n", "object[0].scale", "3 numbers"),
    ("[render]\ntwo_sided = 'yes'\n[[object]]\nmesh = 'cube'\n", "render.two_sided", "true or"),
])
def test_bad_values_name_the_file_and_the_key(tmp_path, text, key, words):
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as err:
        load_scene(path)
    message = str(err.value)
    assert message.startswith(f"{path}: {key}"), message
    assert words in message
    assert "\n" not in message


def test_no_object_and_broken_toml(tmp_path):
    with pytest.raises(SceneError, match="at least one"):
        load_scene(write(tmp_path, "[render]\nmode = 'flat'\n"))
    with pytest.raises(SceneError, match="invalid TOML"):
        load_scene(write(tmp_path, "[[object]\nmesh = "))
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(tmp_path / "missing.toml")


def test_mesh_paths_are_relative_to_the_scene_file(tmp_path):
    sub = tmp_path / "meshes"
    sub.mkdir()
    (sub / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    s = load_scene(write(tmp_path, "[[object]]\nmesh = 'meshes/tri.obj'\n"))
    assert s.objects[0].mesh_path() == sub / "tri.obj"


def test_samples_turns_on_multisampling_and_zero_means_none(gl_ctx):
    """Without samples every pixel is background or an exact object colour; with 4 the
    silhouette gets blended in-between values."""
    r = Renderer(gl_ctx)
    base = {"render": {"background": [0.0, 0.0, 0.0]},
            "light": [{"type": "directional", "direction": [0, 0, -1], "specular": [0, 0, 0]}],
            "object": [{"mesh": "cube", "rotate": [0.0, 0.0, 30.0],
                        "material": {"ambient": [0, 0, 0], "diffuse": [1.0, 1.0, 1.0],
                                     "specular": [0, 0, 0]}}],
            "camera": {"eye": [0.0, 0.0, 6.0]}}
    counts = {}
    for samples in (0, 4):
        base["render"]["samples"] = samples
        r.load(parse_scene(base))
        img = r.render(DrawRequest("flat", (64, 64))).color
        counts[samples] = len(np.unique(img[..., 0]))
    r.release()
    assert counts[0] == 2  # background and the one face seen head-on
    assert counts[4] > 3
