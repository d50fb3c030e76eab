"""The HUD's status text names the active program key (issue 6), on a real GL context.

The viewer draws in a headless window (app/platforms/headless_window.py), as in
tests/viewer/test_viewer.py; the text is the HUD's own (app/viewer/status.py),
before Pillow draws it.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.platforms.headless import HeadlessContext
from app.scene.contract import MODES
from app.viewer import commands as cmd
from app.viewer.options import ViewerOptions
from app.viewer.status import program_key_line, status_lines
from tests.support.viewer import HeadlessViewer, write_scene

SIZE = (96, 72)


@pytest.fixture
def viewer(gl_headless: HeadlessContext, tmp_path: Path):
    """The viewer on the low-poly sphere (one point light, specular), and a draw that
    returns the status lines of the frame it drew."""
    v = HeadlessViewer(gl_headless, write_scene(tmp_path), SIZE,
                       ViewerOptions(screenshot_dir=tmp_path))
    c = v.controller

    def draw() -> list[str]:
        assert v.frame()
        return status_lines(c.hud_input(v.now))

    yield c, draw
    v.close()


def keys_of(c) -> str:
    """The HUD's program key line for the frame last drawn."""
    return program_key_line(c.hud_input(0.0))


def key_line(lines: list[str]) -> str:
    """The status line naming the program keys (the compile counts follow them)."""
    found = [line for line in lines if line.startswith("program key")]
    assert len(found) == 1, lines
    return found[0]


def test_the_hud_shows_the_key_of_the_program_that_drew(viewer):
    c, draw = viewer
    for mode in MODES:
        c.perform(cmd.SetMode(mode))
        lines = draw()
        active = c.renderer.active_keys  # what the renderer really drew with
        assert [k.mode for k in active] == [mode]
        assert key_line(lines).startswith(f"program key (specialised): {active[0].label}   (")
    assert keys_of(c) == "program key (specialised): phong 0d 1p 0s spec 2-sided float32"


def test_the_key_follows_a_structure_change(viewer):
    c, draw = viewer
    c.perform(cmd.SetMode("gouraud"))
    assert "gouraud 0d 1p 0s spec 2-sided float32" in keys_of(c)
    c.perform(cmd.ToggleLight())  # the only light off: no light code at all
    lines = draw()
    assert c.renderer.active_keys[0].label == "gouraud 0d 0p 0s 2-sided float32"
    assert key_line(lines).startswith("program key (specialised): gouraud 0d 0p 0s 2-sided float32 ")


def test_split_and_difference_views_list_every_program_on_screen(viewer):
    c, draw = viewer
    c.perform(cmd.ToggleView("split"))
    draw()
    # the three keys differ only in mode (flat reads no normals): one label for all
    assert keys_of(c) == ("program keys (specialised): flat/gouraud/phong "
                                   "0d 1p 0s spec 2-sided, normals float32")
    assert c.renderer.active_keys[0].label == "phong 0d 1p 0s spec 2-sided float32"  # last panel

    c.perform(cmd.ToggleLight())  # the structure changes for every panel
    draw()
    assert keys_of(c) == ("program keys (specialised): flat/gouraud/phong "
                                   "0d 0p 0s 2-sided, normals float32")
    c.perform(cmd.ToggleLight())

    c.perform(cmd.ToggleView("split"))
    c.perform(cmd.SetMode("flat"))
    c.perform(cmd.ToggleView("difference"))
    draw()
    assert keys_of(c) == ("program keys (specialised): flat/phong 0d 1p 0s spec 2-sided, "
                                   "normals float32")


def test_objects_of_different_structure_get_a_label_each(viewer):
    c, draw = viewer
    shiny = c.renderer.scene.objects[0]
    matte = replace(shiny, translate=shiny.translate + 1.0,
                    material=replace(shiny.material, specular=np.zeros(3)))
    c.renderer.scene.objects.append(matte)
    c.renderer.load(c.renderer.scene)
    c.perform(cmd.SetMode("phong"))
    draw()
    assert [k.label for k in c.renderer.active_keys] == ["phong 0d 1p 0s spec 2-sided float32",
                                                         "phong 0d 1p 0s 2-sided float32"]
    assert keys_of(c) == ("program keys (specialised): phong 0d 1p 0s spec 2-sided float32 | "
                                   "phong 0d 1p 0s 2-sided float32")
    c.perform(cmd.ToggleView("split"))
    draw()
    assert keys_of(c) == (
        "program keys (specialised): flat/gouraud/phong 0d 1p 0s spec 2-sided, normals float32 | "
        "flat/gouraud/phong 0d 1p 0s 2-sided, normals float32")


# The structure write_scene's scene has, read off it by hand: no directional, one point
# and no spot light, specular on, two-sided; flat's program has no normal attribute.
EXPECTED_KEYS = {
    ("specialised", "flat"): "flat 0d 1p 0s spec 2-sided",
    ("specialised", "gouraud"): "gouraud 0d 1p 0s spec 2-sided float32",
    ("specialised", "phong"): "phong 0d 1p 0s spec 2-sided float32",
    ("uber", "flat"): "flat uber",
    ("uber", "gouraud"): "gouraud uber float32",
    ("uber", "phong"): "phong uber float32",
}


def test_the_hud_names_the_program_the_scene_structure_calls_for(viewer):
    c, draw = viewer
    for shaders in ("specialised", "uber"):
        c.renderer.options = replace(c.renderer.options, shaders=shaders)
        for mode in MODES:
            c.perform(cmd.SetMode(mode))
            line = key_line(draw())
            assert line.startswith(f"program key ({shaders}): {EXPECTED_KEYS[shaders, mode]}   ("), line


def normals_line(lines: list[str]) -> str:
    found = [line for line in lines if line.startswith("normals (C): ")]
    assert len(found) == 1, lines
    return found[0].removeprefix("normals (C): ")


def test_c_names_its_three_states_and_the_angle_in_use(viewer):
    c, draw = viewer
    assert normals_line(draw()).startswith("the file's normals   ")
    seen = []
    for _ in range(3):
        c.on_key("C")
        seen.append(normals_line(draw()))
    assert seen[0].startswith("split at 30 degrees ")
    assert seen[1].startswith("smooth, no split ")
    assert seen[2].startswith("the file's normals ")
    c.on_key("RIGHT_BRACKET")  # an angle key splits at the new angle
    assert normals_line(draw()).startswith("split at 35 degrees ")


def test_c_shows_the_crease_angle_a_scene_sets(gl_headless: HeadlessContext, tmp_path: Path):
    scene = write_scene(tmp_path)
    scene.write_text(scene.read_text().replace('mesh = "sphere"',
                                               'mesh = "sphere"\nnormals = "computed"\n'
                                               'crease_angle = 42.5'))
    v = HeadlessViewer(gl_headless, scene, SIZE, ViewerOptions(screenshot_dir=tmp_path))
    try:
        assert v.frame()
        c = v.controller
        assert normals_line(status_lines(c.hud_input(v.now))).startswith(
            "the file's normals (computed ones split at 42.5 degrees) ")
        c.on_key("C")  # the override starts at the scene's own angle
        assert v.frame()
        assert normals_line(status_lines(c.hud_input(v.now))).startswith("split at 42.5 degrees ")
    finally:
        v.close()


def test_an_stls_computed_normals_are_not_called_the_files(gl_headless: HeadlessContext, tmp_path: Path):
    """Issue 24: an STL has per-face normals only; its vertex normals are computed, and the
    HUD says so with the crease its load note names."""
    from tests.support.meshes import MESH_DIR

    v = HeadlessViewer(gl_headless, MESH_DIR / "teapot.stl", SIZE, ViewerOptions(screenshot_dir=tmp_path))
    try:
        assert v.frame()
        line = normals_line(status_lines(v.controller.hud_input(v.now)))
        assert line.startswith("computed, split at 52.5 degrees (the file has none)"), line
        assert v.controller.status.message == ("note: teapot.stl: Z-up (STL convention); "
                                               "--up y to override")
    finally:
        v.close()


def test_the_full_panel_says_the_fragments_per_visible_sample_per_mode(viewer):
    """The low-poly sphere is closed and seen from outside: culled, one fragment a visible
    sample in every mode of the split view (issue #22: the HUD shows the overdraw per mode)."""
    c, draw = viewer
    c.perform(cmd.ToggleView("split"))
    lines = draw()
    line = next(x for x in lines if x.startswith("fragments per visible sample: "))
    for mode in ("flat", "Gouraud", "Phong"):
        assert f"{mode} 1.00" in line, line
    assert "culled 1," in line
