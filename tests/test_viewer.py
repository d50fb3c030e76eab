"""The interactive viewer, tested in a real window: Xvfb, real key presses and drags.

The first group drives `python -m app view` with xdotool and reads the window
back with the viewer's own screenshot key; the second exercises the
controller directly on the session's real (EGL) GL context — no GL mocks.
"""

import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import moderngl
import numpy as np
import pytest
from PIL import Image

from app.render.renderer import Renderer
from app.scene.contract import MODES
from app.scene.parse import load_scene
from app.viewer import keymap
from app.viewer.camera import OrbitCamera
from app.viewer.controller import SceneSource, ViewerController, WindowHooks
from app.viewer.glstate import context_loader, probe_gl_objects
from app.viewer.hot_reload import FileWatcher
from app.viewer.hud import FrameTimer
from app.viewer.options import ViewerOptions
from app.viewer.overlays import split_rects
from tests.viewer_harness import REPO, Viewer, XServer, write_scene

SIZE = (320, 240)


# ---------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def xserver():
    x = XServer()
    yield x
    x.stop()


@pytest.fixture
def scene_path(tmp_path: Path) -> Path:
    return write_scene(tmp_path)


@pytest.fixture
def launch(xserver: XServer, tmp_path: Path, scene_path: Path):
    """Start viewers on the low-poly sphere at 320x240; all are closed after the test."""
    viewers: list[Viewer] = []
    shots = tmp_path / "shots"
    shots.mkdir()

    def start(*args: str, scene: Path | None = None) -> Viewer:
        argv = ["view", str(scene or scene_path), "--size", f"{SIZE[0]}x{SIZE[1]}", "--no-vsync",
                "--screenshot-dir", str(shots), "--poll-interval", "0.05", *args]
        viewers.append(Viewer(xserver, argv, cwd=tmp_path))
        return viewers[-1]

    yield start
    for v in viewers:
        v.close()


def headless(gl_ctx: moderngl.Context, scene: Path) -> Renderer:
    renderer = Renderer(gl_ctx)
    renderer.load(load_scene(scene))
    return renderer


def differing(a: np.ndarray, b: np.ndarray, tol: int = 2) -> float:
    """Fraction of pixels where some channel differs by more than `tol`."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > tol).mean())


# ---------------------------------------------------------------- the real window


def test_three_modes_differ_and_flat_has_one_colour_per_face(launch, scene_path, gl_ctx):
    viewer = launch()
    images = {}
    for key, mode in (("1", "flat"), ("2", "gouraud"), ("3", "phong")):
        viewer.key(key)
        path, images[mode] = viewer.screenshot()
        assert mode in path.name and images[mode].shape == (SIZE[1], SIZE[0], 3)
    for a, b in (("flat", "gouraud"), ("flat", "phong"), ("gouraud", "phong")):
        assert differing(images[a], images[b]) > 0.01, f"{a} and {b} look the same"

    renderer = headless(gl_ctx, scene_path)
    try:
        targets = renderer.render_targets("flat", SIZE)
        for mode in MODES:  # the window shows exactly what the headless renderer draws
            assert differing(images[mode], renderer.render(mode, SIZE)) < 0.005
    finally:
        renderer.release()
    face = targets.normal[..., 3].round().astype(int)
    covered = targets.covered
    flat = images["flat"]
    for f in np.unique(face[covered]):
        colours = flat[covered & (face == f)]
        _, counts = np.unique(colours, axis=0, return_counts=True)
        assert counts.max() >= 0.99 * len(colours), f"face {f} has several colours"
    n_faces = len(np.unique(face[covered]))
    assert len(np.unique(flat[covered], axis=0)) <= n_faces
    assert len(np.unique(images["gouraud"][covered], axis=0)) > 5 * n_faces
    viewer.key("Escape")
    assert viewer.wait_exit() == 0


def test_split_view_shows_the_three_modes_side_by_side(launch, scene_path, gl_ctx):
    viewer = launch()
    viewer.key("b")
    path, image = viewer.screenshot()
    assert "split" in path.name
    rects = split_rects(*SIZE)
    renderer = headless(gl_ctx, scene_path)
    try:
        for mode, (x, _y, w, h) in zip(MODES, rects, strict=True):
            expected = renderer.render(mode, (w, h))
            assert differing(image[:, x:x + w], expected) < 0.005, f"{mode} panel"
    finally:
        renderer.release()
    for (x, _, w, _), (nx, _, _, _) in zip(rects, rects[1:], strict=False):
        assert (image[:, x + w:nx] == 0).all()  # the separators between panels
    panels = [image[:, x:x + w] for x, _, w, _ in rects]
    width = min(p.shape[1] for p in panels)
    assert differing(panels[0][:, :width], panels[1][:, :width]) > 0.01
    assert differing(panels[1][:, :width], panels[2][:, :width]) > 0.01


def test_difference_view_is_black_for_phong_and_hot_for_gouraud(launch):
    viewer = launch()
    viewer.key("3", "d")
    _, phong_diff = viewer.screenshot()
    assert phong_diff.max() <= 2  # |Phong - Phong| = 0 everywhere: heat(0) is black
    viewer.key("2")
    path, gouraud_diff = viewer.screenshot()
    assert "diff-gouraud" in path.name
    assert (gouraud_diff.max(axis=2) > 60).sum() > 50  # the missed highlight stands out
    viewer.key("d")
    _, plain = viewer.screenshot()
    assert differing(plain, gouraud_diff) > 0.2


def test_normals_and_wireframe_overlays(launch):
    viewer = launch()
    _, base = viewer.screenshot()
    seen = []
    for key in ("n", "n", "n", "n", "w", "w"):  # vertex, face, both, off; wire on, off
        viewer.key(key)
        seen.append(viewer.screenshot()[1])
    vertex, face, both, off, wire, wire_off = seen
    for img in (vertex, face, both, wire):
        assert differing(img, base) > 0.002
    assert differing(vertex, face) > 0.001
    assert differing(off, base) == 0 and differing(wire_off, base) == 0
    yellow = (vertex[..., 0] > 200) & (vertex[..., 1] > 150) & (vertex[..., 2] < 100)
    assert yellow.sum() > 20  # the vertex-normal lines' colour


def test_resize_and_tiny_sizes_keep_rendering(launch):
    viewer = launch()
    _, first = viewer.screenshot()
    viewer.resize(400, 300)
    assert viewer.screenshot()[1].shape == (300, 400, 3)
    viewer.resize(1, 1)  # X has no 0 x 0 window; the 0 x 0 path is tested below
    assert viewer.screenshot()[1].shape == (1, 1, 3)
    viewer.key("b")  # split view in a 1-pixel window: panels of width 0 are skipped
    assert viewer.screenshot()[1].shape == (1, 1, 3)
    viewer.key("b")
    viewer.x.xdotool("windowunmap", "--sync", viewer.window)
    viewer.x.xdotool("windowmap", "--sync", viewer.window)
    viewer.resize(*SIZE)
    _, again = viewer.screenshot()
    assert differing(first, again) == 0
    viewer.key("q")
    assert viewer.wait_exit() == 0


def test_zero_size_framebuffer_in_a_real_window(launch, tmp_path):
    """GLFW's framebuffer-size callback with 0 x 0 (what minimising reports), in-process."""
    script = tmp_path / "zero.txt"
    script.write_text("frame 2\nresize 0x0\nstats zero\nframe 5\nkey S\nstats still\nrestore\n"
                      "frame 2\nkey S\nframe\nstats back\nquit\n")
    viewer = launch("--script", str(script))
    zero, still = (json.loads(viewer.wait_line(f"stats {k}").split(" ", 2)[2])
                   for k in ("zero", "still"))
    assert zero["size"] == [0, 0] and still["frames"] == zero["frames"]  # nothing drawn
    assert viewer.wait_line("screenshot: ")  # only from the second S
    back = json.loads(viewer.wait_line("stats back").split(" ", 2)[2])
    assert back["size"] == list(SIZE) and back["frames"] > still["frames"]
    assert viewer.wait_exit() == 0
    assert sum("minimised" in line for line in viewer.stderr) == 1
    assert sum(line.startswith("screenshot: ") for line in viewer.stdout) == 1


def test_screenshots_never_overwrite(launch, tmp_path):
    existing = tmp_path / "shots" / "shadelab-sphere-phong.png"
    existing.write_bytes(b"not a png, and must stay so")
    viewer = launch()
    paths = [viewer.screenshot()[0] for _ in range(3)]
    assert len(set(paths)) == 3 and existing not in paths
    assert all(p.is_file() and p.parent == existing.parent for p in paths)
    assert existing.read_bytes() == b"not a png, and must stay so"


@pytest.mark.parametrize("key", ["Escape", "q"])
def test_quit_keys_exit_with_code_0(launch, key):
    viewer = launch()
    viewer.key(key)
    assert viewer.wait_exit() == 0


def test_mouse_orbit_pan_zoom_and_reset(launch):
    viewer = launch()
    _, home = viewer.screenshot()
    for button, delta in ((1, (60, 25)), (3, (40, -20)), (2, (-30, 30))):
        viewer.drag(button, (160, 120), delta)
        _, moved = viewer.screenshot()
        assert differing(moved, home) > 0.01, f"button {button} drag changed nothing"
        viewer.key("r")
        assert differing(viewer.screenshot()[1], home) == 0
    viewer.x.xdotool("mousemove", "--window", viewer.window, "160", "120")
    viewer.x.xdotool("click", "--repeat", "3", "4")  # scroll up: zoom in
    _, zoomed = viewer.screenshot()
    covered = lambda img: (np.abs(img.astype(int) - home[0, 0]).max(axis=2) > 8).mean()  # noqa: E731
    assert covered(zoomed) > covered(home) * 1.2


def test_hud_is_drawn_in_the_window_and_s_leaves_it_out(launch):
    viewer = launch()
    _, view = viewer.screenshot()
    _, with_hud = viewer.screenshot(hud=True)
    assert differing(view[:60, :200], with_hud[:60, :200]) > 0.05  # status, top-left
    viewer.key("h")
    _, with_help = viewer.screenshot(hud=True)
    assert differing(with_hud[:, 200:], with_help[:, 200:]) > 0.05  # the key list
    viewer.key("h", "u")  # help off, HUD off: what is on screen is the 3D view
    _, hidden = viewer.screenshot(hud=True)
    assert differing(hidden, view) == 0


def test_keys_change_light_material_and_normals(launch):
    viewer = launch()
    _, base = viewer.screenshot()
    checks = [("plus", "shininess"), ("Right", "light"), ("c", "crease"), ("o", "light off")]
    for key, what in checks:
        viewer.key(key)
        _, img = viewer.screenshot()
        assert differing(img, base) > 0.002, f"{key} ({what}) changed nothing"
        base = img


def test_shader_hot_reload_keeps_last_good_program(launch, tmp_path):
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    viewer = launch("--shader-dir", str(shaders))
    _, good = viewer.screenshot()
    phong = shaders / "phong.frag"
    original = phong.read_text()
    head, rest = original.split("\n", 1)
    phong.write_text(f"{head}\n#error hot reload test\n{rest}")
    error = viewer.wait_line("shader error: ")
    assert "phong.frag:2" in error
    _, still = viewer.screenshot()
    assert differing(still, good) == 0  # the last good program keeps drawing
    _, hud = viewer.screenshot(hud=True)
    red = (hud[..., 0] > 200) & (hud[..., 1] < 140) & (hud[..., 2] < 140)
    assert red.sum() > 30  # the error line in the HUD
    phong.write_text(original.replace("void main()", "void shade_main()") +
                     "\nvoid main() { shade_main(); f_color = vec4(1.0, 0.0, 0.0, 1.0); }\n")
    viewer.wait_line("shaders reloaded")
    _, red_sphere = viewer.screenshot()
    assert ((red_sphere == [255, 0, 0]).all(axis=2)).sum() > 2000


def test_scene_hot_reload_and_scene_errors(launch, scene_path):
    viewer = launch()
    _, before = viewer.screenshot()
    text = scene_path.read_text()
    time.sleep(0.01)
    scene_path.write_text(text.replace("diffuse = [0.8, 0.3, 0.25]", "diffuse = [0.2, 0.8, 0.3]"))
    viewer.wait_line("scene reloaded")
    _, after = viewer.screenshot()
    assert differing(after, before) > 0.05
    scene_path.write_text(text + "\nthis is = = not toml\n")
    assert "sphere.toml" in viewer.wait_line("scene error: ")
    assert differing(viewer.screenshot()[1], after) == 0  # the last good scene keeps drawing


def test_plain_shadelab_with_a_display_opens_the_viewer(xserver, tmp_path):
    viewer = Viewer(xserver, [], cwd=tmp_path)
    try:
        assert viewer.ready.startswith("ready 800x500")  # the bundled scene's size
        viewer.key("Escape")
        assert viewer.wait_exit() == 0
    finally:
        viewer.close()


def test_bench_viewer_times_every_mode_in_the_window_and_headless(xserver, tmp_path):
    """`shadelab bench viewer` draws through the real window path and headless, per mode."""
    done = subprocess.run([sys.executable, "-m", "app", "bench", "viewer", "--size", "160x120",
                           "--frames", "5", "--warmup", "1", "--json"], env=xserver.env(),
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    assert report["window"]["framebuffer"] == [160, 120]
    for side in ("window", "headless"):
        modes = report[side]["modes"]
        assert set(modes) == set(MODES)
        for stats in modes.values():
            assert stats["frames"] == 5 and 0 < stats["median_ms"] < 10_000
    for stats in report["window"]["modes"].values():  # the same draw offscreen, interleaved
        assert 0 < stats["offscreen_median_ms"] < 10_000


# ---------------------------------------------------------------- the controller, real GL


@pytest.fixture
def controller(gl_ctx: moderngl.Context, scene_path: Path, tmp_path: Path):
    lines: list[str] = []
    hooks = WindowHooks(announce=lines.append, gl_loader=context_loader(gl_ctx))
    c = ViewerController(gl_ctx, SceneSource(scene_path),
                         ViewerOptions(screenshot_dir=tmp_path), hooks)
    c.lines = lines
    yield c
    c.release()


class Screen:
    """An FBO standing in for the window's framebuffer, resized like one."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx, self.fbo, self.parts = ctx, None, []

    def resize(self, size: tuple[int, int]) -> moderngl.Framebuffer:
        self.release()
        self.parts = [self.ctx.renderbuffer(size, 4), self.ctx.depth_renderbuffer(size)]
        self.fbo = self.ctx.framebuffer([self.parts[0]], self.parts[1])
        return self.fbo

    def release(self) -> None:
        for obj in [self.fbo, *self.parts]:
            if obj is not None:
                obj.release()
        self.fbo, self.parts = None, []


def test_controller_survives_zero_size_and_resizes(controller, gl_ctx):
    screen = Screen(gl_ctx)
    try:
        controller.on_resize(0, 0)
        assert controller.on_render(screen.resize((4, 4)), 0.0) is False
        controller.perform("screenshot")
        assert "minimised" in controller.state.message
        for view in ("single", "split", "difference"):
            controller.state.view = view
            for size in ((1, 1), (2, 1), (5, 3), (0, 7), (64, 48)):
                controller.on_resize(*size)
                drawn = controller.on_render(screen.resize((max(size[0], 1), size[1] or 1)), 0.1)
                assert drawn is (size[0] > 0 and size[1] > 0)
    finally:
        screen.release()


def test_mode_switches_compile_nothing_and_allocate_nothing(controller, gl_ctx):
    screen = Screen(gl_ctx)
    fbo = screen.resize(SIZE)
    controller.on_resize(*SIZE)
    try:
        for view in ("single", "split", "difference", "single"):  # warm every path once
            controller.state.view = view
            controller.on_render(fbo, 0.0)
        compiles = controller.renderer.programs.compile_count
        before = probe_gl_objects(controller.hooks.gl_loader)
        for i in range(60):
            controller.perform("cycle_mode")
            if i % 20 == 0:
                controller.perform("split")
            controller.on_render(fbo, i / 60)
        assert controller.renderer.programs.compile_count == compiles
        assert probe_gl_objects(controller.hooks.gl_loader) == before
    finally:
        screen.release()


def test_actions_edit_material_lights_and_normals(controller):
    scene = controller.renderer.scene
    n = scene.objects[0].material.shininess
    controller.on_key("EQUAL", shift=True)
    assert scene.objects[0].material.shininess == pytest.approx(n * 2 ** 0.25)
    controller.on_key("MINUS")
    assert scene.objects[0].material.shininess == pytest.approx(n)

    light = scene.lights[0]
    lo, hi = controller.renderer.world_bounds()
    pivot = (lo + hi) / 2
    distance = np.linalg.norm(light.position - pivot)
    for key in ("LEFT", "UP", "UP", "RIGHT"):
        controller.on_key(key)
    assert np.linalg.norm(light.position - pivot) == pytest.approx(distance)
    controller.on_key("O")
    assert light.enabled is False
    controller.on_key("O", repeat=True)  # toggles ignore auto-repeat
    assert light.enabled is False

    smooth = len(controller.renderer.meshes[0].positions)
    controller.on_key("C")  # crease on at 30 degrees: the sphere's facets split
    split = len(controller.renderer.meshes[0].positions)
    controller.on_key("C")  # off: computed normals, all smooth
    assert split > smooth >= len(controller.renderer.meshes[0].positions)
    for _ in range(40):
        controller.on_key("RIGHT_BRACKET", repeat=True)
    assert controller.state.crease_angle == 180.0 and controller.state.crease is True


def test_orbit_cam_keeps_distance_and_reset_restores(controller):
    cam = controller.renderer.camera
    home_eye = cam.eye.copy()
    distance = np.linalg.norm(cam.eye - cam.target)
    controller.on_drag("left", 40, 15, 240)
    assert np.linalg.norm(cam.eye - cam.target) == pytest.approx(distance)
    assert not np.allclose(cam.eye, home_eye)
    controller.on_drag("right", 10, 0, 240)
    controller.on_scroll(2)
    assert np.linalg.norm(controller.renderer.camera.eye - controller.renderer.camera.target) \
        == pytest.approx(distance * 0.81)
    controller.on_key("R")
    assert np.allclose(controller.renderer.camera.eye, home_eye)


def test_drop_loads_a_mesh_file_and_rejects_a_bad_one(controller, tmp_path):
    obj = tmp_path / "tetra.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    controller.on_drop([str(obj)])
    assert sum(g.face_count for g in controller.renderer.gpu_meshes) == 4
    assert controller.title().startswith("shadelab - tetra.obj")
    bad = tmp_path / "bad.obj"
    bad.write_text("this is not a mesh\n")
    controller.on_drop([str(bad)])
    assert controller.state.message.startswith("error: cannot load bad.obj")
    assert sum(g.face_count for g in controller.renderer.gpu_meshes) == 4


def _draw_every_mode(c: ViewerController, fbo: moderngl.Framebuffer, now: float) -> None:
    for mode in MODES:
        c.perform(f"mode {mode}")
        c.on_render(fbo, now)


def test_shader_reload_error_keeps_programs_and_leaks_nothing(gl_ctx, scene_path, tmp_path):
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    hooks = WindowHooks(announce=lambda line: None, gl_loader=context_loader(gl_ctx))
    c = ViewerController(gl_ctx, SceneSource(scene_path), ViewerOptions(shader_dir=shaders), hooks)
    screen = Screen(gl_ctx)
    try:
        fbo = screen.resize(SIZE)
        c.on_resize(*SIZE)
        c.reload_shaders()  # the driver may keep one deleted program referenced: settle first
        _draw_every_mode(c, fbo, 0.0)
        before = probe_gl_objects(hooks.gl_loader)
        for i in range(3):  # good reloads replace programs one for one
            c.reload_shaders()
            _draw_every_mode(c, fbo, 0.1 * i)
        assert c.state.shader_error == ""
        assert probe_gl_objects(hooks.gl_loader) == before
        programs = dict(c.overlay_programs.programs)
        (shaders / "overlay_text.frag").write_text("#version 330 core\nvoid main() { oops }\n")
        c.reload_shaders()
        assert "overlay_text.frag:2" in c.state.shader_error
        assert c.overlay_programs.programs == programs  # the last good ones, still drawing
        assert c.on_render(fbo, 0.5)
    finally:
        screen.release()
        c.release()


# ---------------------------------------------------------------- pure parts


def test_every_key_binding_is_documented_and_is_a_glfw_key():
    import glfw

    doc = (REPO / "README.md").read_text()
    for binding in keymap.KEYMAP:
        assert f"`{binding.label}`" in doc, f"{binding.label} missing from the README"
        for key in binding.keys:
            assert hasattr(glfw, "KEY_" + key.removeprefix("shift+")), key
    for gesture, _ in keymap.MOUSE_HELP:
        assert gesture in doc
    assert keymap.lookup("S", shift=True).action == "screenshot hud"
    assert keymap.lookup("S").action == "screenshot"
    assert keymap.lookup("TAB").action == keymap.lookup("M").action == "cycle_mode"


def test_split_rects_fill_the_width():
    for width in (1, 2, 3, 7, 8, 320, 1281):
        rects = split_rects(width, 10)
        widths = [w for _, _, w, _ in rects]
        assert max(widths) - min(widths) <= 1
        assert rects[-1][0] + rects[-1][2] == width
        assert all(r[0] + r[2] <= n[0] for r, n in zip(rects, rects[1:], strict=False))


def test_frame_timer_median_over_the_last_second():
    timer = FrameTimer()
    t = 0.0
    for dt in [0.010] * 50 + [0.020] * 60:
        t += dt
        timer.tick(t)
    assert timer.median_ms() == pytest.approx(20.0)  # the 10 ms frames are > 1 s old
    ms, fps = timer.snapshot(t)
    assert ms == pytest.approx(20.0) and fps == pytest.approx(50.0)


def test_orbit_stops_short_of_the_poles():
    from app.scene.contract import Camera

    cam = Camera(eye=np.array([0.0, 0.0, 5.0]), target=np.zeros(3), up=np.array([0.0, 1.0, 0.0]))
    orbit = OrbitCamera(cam)
    orbit.orbit(0, 10_000)
    polar = math.degrees(math.acos(cam.eye[1] / np.linalg.norm(cam.eye)))
    assert 0.5 < polar < 2.0 and np.linalg.norm(cam.eye) == pytest.approx(5.0)
    orbit.zoom(-10)  # zooming out moves the far plane with the eye
    assert cam.far > orbit.home.far


def test_file_watcher_sees_edits_and_new_files(tmp_path):
    a = tmp_path / "a.glsl"
    a.write_text("1")
    watcher = FileWatcher(lambda: sorted(tmp_path.glob("*.glsl")), interval=0.0)
    assert watcher.poll(1.0) == []
    a.write_text("22")
    assert watcher.poll(2.0) == [a]
    b = tmp_path / "b.glsl"
    b.write_text("x")
    assert watcher.poll(3.0) == [b]
    a.unlink()
    assert watcher.poll(4.0) == [a]


def test_screenshot_png_is_what_the_controller_drew(controller, gl_ctx, tmp_path):
    screen = Screen(gl_ctx)
    try:
        fbo = screen.resize(SIZE)
        controller.on_resize(*SIZE)
        controller.perform("screenshot")
        controller.on_render(fbo, 0.0)
        path = Path(controller.lines[-1].removeprefix("screenshot: "))
        shot = np.asarray(Image.open(path))
        drawn = np.frombuffer(fbo.read(components=3), np.uint8).reshape(SIZE[1], SIZE[0], 3)
        assert shot.shape == (SIZE[1], SIZE[0], 3)
        assert (shot != drawn[::-1]).any()  # the HUD was drawn after the shot was taken ...
        hud_free = slice(SIZE[1] - 40, None)  # below the status panel
        assert (shot[hud_free] == drawn[::-1][hud_free]).mean() > 0.99  # ... top-left only
    finally:
        screen.release()
