"""The interactive viewer: its behaviour in a headless window, and what only a real window shows.

Most tests drive the viewer in app/platforms/headless_window.py (an FBO in the
suite's EGL context, input by calls) and read it back with the viewer's own
screenshot key; images are compared with the headless renderer and with
analytic facts (one colour per flat face). Tests marked `window` run
`python -m app view` in Xvfb with real X input from xdotool, for what only a
real window shows: it opens, real keys and mouse, real resizes, quitting.
No GL mocks anywhere.
"""

import json
import math
import shutil
from pathlib import Path

import moderngl
import numpy as np
import pytest
from PIL import Image

from app.platforms.base import IDLE_WAIT
from app.platforms.headless import HeadlessContext
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest
from app.scene.contract import MODES
from app.scene.parse import load_scene
from app.viewer.camera import OrbitCamera
from app.viewer.compose import PANEL_RIM
from app.viewer.glstate import probe_gl_objects
from app.viewer.hot_reload import FileWatcher
from app.viewer.hud import FrameTimer
from app.viewer.options import ViewerOptions
from app.viewer.overlays import info_rect, split_rects
from tests.support.cli import REPO, shadelab
from tests.support.meshes import MESH_DIR
from tests.support.viewer import HeadlessViewer, Viewer, XServer, write_scene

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
    """Start real viewers on the low-poly sphere at 320x240; all are closed after the test."""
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


@pytest.fixture
def open_viewer(gl_headless: HeadlessContext, tmp_path: Path, scene_path: Path):
    """Start headless viewers (the low-poly sphere, 320x240 by default); closed after the test."""
    viewers: list[HeadlessViewer] = []
    shots = tmp_path / "shots"
    shots.mkdir()

    def start(scene: Path | None = None, size: tuple[int, int] = SIZE, **options) -> HeadlessViewer:
        options = ViewerOptions(**{"screenshot_dir": shots, "vsync": False, "poll_interval": 0.05,
                                   **options})
        viewers.append(HeadlessViewer(gl_headless, scene or scene_path, size, options))
        viewers[-1].frame()
        return viewers[-1]

    yield start
    for v in viewers:
        v.close()


@pytest.fixture
def viewer(open_viewer) -> HeadlessViewer:
    return open_viewer()


def headless(gl_ctx: moderngl.Context, scene: Path) -> Renderer:
    renderer = Renderer(gl_ctx)
    renderer.load(load_scene(scene))
    return renderer


def differing(a: np.ndarray, b: np.ndarray, tol: int = 2) -> float:
    """Fraction of pixels where some channel differs by more than `tol`."""
    return float((np.abs(a.astype(int) - b.astype(int)).max(axis=2) > tol).mean())


# ---------------------------------------------------------------- behaviour, headless window


def test_three_modes_differ_and_flat_has_one_colour_per_face(viewer, scene_path, gl_ctx):
    images = {}
    for key, mode in (("1", "flat"), ("2", "gouraud"), ("3", "phong")):
        viewer.key(key)
        path, images[mode] = viewer.screenshot()
        assert mode in path.name and images[mode].shape == (SIZE[1], SIZE[0], 3)
    for a, b in (("flat", "gouraud"), ("flat", "phong"), ("gouraud", "phong")):
        assert differing(images[a], images[b]) > 0.01, f"{a} and {b} look the same"

    renderer = headless(gl_ctx, scene_path)
    try:
        targets = renderer.render(DrawRequest("flat", SIZE, outputs={TARGETS}, count_fragments=True))
        for mode in MODES:  # the viewer shows exactly what the headless renderer draws
            assert differing(images[mode], renderer.render(DrawRequest(mode, SIZE)).color) < 0.005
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


def image_rect(rect: tuple[int, int, int, int], height: int) -> tuple[slice, slice]:
    """A GL rect (y from the bottom) as the rows and columns of a top-first image."""
    x, y, w, h = rect
    return slice(height - (y + h), height - y), slice(x, x + w)


def test_split_view_shows_the_three_modes_in_a_grid(viewer, scene_path, gl_ctx):
    viewer.key("B")
    path, image = viewer.screenshot()
    assert "split" in path.name
    rects = split_rects(*SIZE)
    views = dict(viewer.controller.composer.views(viewer.controller.state, SIZE,
                                                  viewer.controller.orbit.camera))
    renderer = headless(gl_ctx, scene_path)
    try:
        for mode, rect in zip(MODES, rects, strict=True):
            expected = renderer.render(DrawRequest(mode, rect[2:], views[rect])).color
            assert differing(image[image_rect(rect, SIZE[1])], expected) < 0.005, f"{mode} panel"
    finally:
        renderer.release()
    grid = np.zeros(SIZE[::-1], bool)
    for rect in [*rects, info_rect(*SIZE)]:
        grid[image_rect(rect, SIZE[1])] = True
    assert (image[~grid] == 0).all()  # the separators between the cells
    panels = [image[image_rect(r, SIZE[1])] for r in rects]
    height = min(p.shape[0] for p in panels)
    width = min(p.shape[1] for p in panels)
    cut = [p[:height, :width] for p in panels]
    assert differing(cut[0], cut[1]) > 0.01 and differing(cut[1], cut[2]) > 0.01


SMOOTH_SPHERE = """\
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
fov_y = 40.0
[render]
background = [0.0, 0.0, 0.0]
samples = 0
[[light]]
type = "point"
position = [2.0, 2.0, 4.0]
ambient = [0.4, 0.4, 0.4]
[[object]]
mesh = "sphere"
scale = [{r}, {r}, {r}]
"""


@pytest.mark.parametrize("size", [(320, 240), (800, 500)])
def test_split_panels_each_frame_the_whole_sphere_where_geometry_puts_it(open_viewer, tmp_path,
                                                                          size):
    """Each panel is aimed at the sphere from the window's eye and frames its silhouette
    PANEL_RIM from the panel's border: a centred disc of radius (1 - rim) h / 2."""
    scene = tmp_path / "smooth.toml"
    scene.write_text(SMOOTH_SPHERE.format(r=0.9))
    viewer = open_viewer(scene, size=size)
    viewer.key("B")
    _, image = viewer.screenshot()
    for mode, rect in zip(MODES, split_rects(*size), strict=True):
        w, h = rect[2:]
        panel = image[image_rect(rect, size[1])].max(axis=2) > 8
        ys, xs = np.nonzero(panel)
        assert panel[0].sum() == panel[-1].sum() == 0, f"{mode}: cut at the top or bottom"
        assert panel[:, 0].sum() == panel[:, -1].sum() == 0, f"{mode}: cut at the sides"
        radius = (1 - PANEL_RIM) * min(h, w) / 2
        assert (xs.max() + 1 - xs.min()) / 2 == pytest.approx(radius, abs=1.5), mode
        assert (ys.max() + 1 - ys.min()) / 2 == pytest.approx(radius, abs=1.5), mode
        assert xs.mean() + 0.5 == pytest.approx(w / 2, abs=1.0)  # the target: panel centre
        assert ys.mean() + 0.5 == pytest.approx(h / 2, abs=1.0)
        bright = image[image_rect(rect, size[1])].max(axis=2)
        hy, hx = np.unravel_index(np.argmax(bright), bright.shape)
        assert hx > w / 2 and hy < h / 2, f"{mode}: the highlight is up and right of centre"


def test_difference_view_is_black_for_phong_and_hot_for_gouraud(viewer):
    viewer.key("3", "D")
    _, phong_diff = viewer.screenshot()
    assert phong_diff.max() <= 2  # |Phong - Phong| = 0 everywhere: heat(0) is black
    boxes = {b.name: b for b in viewer.controller.hud.boxes}  # ... and the HUD says why
    assert "press 1 (flat) or 2 (Gouraud)" in " ".join(" ".join(boxes["notice"].lines).split())
    assert boxes["status"].lines[1].startswith("difference against P")
    viewer.key("2")
    path, gouraud_diff = viewer.screenshot()
    assert "diff-gouraud" in path.name
    assert (gouraud_diff.max(axis=2) > 60).sum() > 50  # the missed highlight stands out
    viewer.key("D")
    _, plain = viewer.screenshot()
    assert differing(plain, gouraud_diff) > 0.2


def test_normals_and_wireframe_overlays(viewer):
    _, base = viewer.screenshot()
    seen = []
    for key in ("N", "N", "N", "N", "W", "W"):  # vertex, face, both, off; wire on, off
        viewer.key(key)
        seen.append(viewer.screenshot()[1])
    vertex, face, both, off, wire, wire_off = seen
    for img in (vertex, face, both, wire):
        assert differing(img, base) > 0.002
    assert differing(vertex, face) > 0.001
    assert differing(off, base) == 0 and differing(wire_off, base) == 0
    yellow = (vertex[..., 0] > 200) & (vertex[..., 1] > 150) & (vertex[..., 2] < 100)
    assert yellow.sum() > 20  # the vertex-normal lines' colour


@pytest.mark.slow
def test_resize_and_tiny_sizes_keep_rendering(viewer):
    _, first = viewer.screenshot()
    viewer.window.resize(400, 300)
    assert viewer.screenshot()[1].shape == (300, 400, 3)
    viewer.window.resize(1, 1)
    assert viewer.screenshot()[1].shape == (1, 1, 3)
    viewer.key("B")  # split view in a 1-pixel window: panels of width 0 are skipped
    assert viewer.screenshot()[1].shape == (1, 1, 3)
    viewer.key("B")
    viewer.window.resize(*SIZE)
    _, again = viewer.screenshot()
    assert differing(first, again) == 0


def test_zero_size_framebuffer_draws_nothing_and_refuses_screenshots(viewer, capfd):
    viewer.window.resize(0, 0)
    frames = viewer.stats()["frames"]
    assert viewer.frame(5) is False and viewer.stats()["frames"] == frames
    viewer.key("S")
    assert viewer.controller.status.message.startswith("error: screenshot: the window is minimised")
    viewer.window.resize(*SIZE)
    assert viewer.frame() is True
    path, image = viewer.screenshot()
    assert image.shape == (SIZE[1], SIZE[0], 3)
    assert sum(line.startswith("screenshot: ") for line in viewer.lines) == 1
    assert capfd.readouterr().err.count("minimised") == 1


def test_screenshots_never_overwrite(viewer, tmp_path):
    existing = tmp_path / "shots" / "shadelab-sphere-phong.png"
    existing.write_bytes(b"not a png, and must stay so")
    paths = [viewer.screenshot()[0] for _ in range(3)]
    assert len(set(paths)) == 3 and existing not in paths
    assert all(p.is_file() and p.parent == existing.parent for p in paths)
    assert existing.read_bytes() == b"not a png, and must stay so"


@pytest.mark.parametrize("key", ["ESCAPE", "Q"])
def test_quit_keys_close_the_window(viewer, key):
    viewer.key("M")
    assert not viewer.window.closed
    viewer.key(key)
    assert viewer.window.closed


def test_mouse_orbit_pan_zoom_and_reset(viewer):
    _, home = viewer.screenshot()
    for button, delta in (("left", (60, 25)), ("right", (40, -20)), ("middle", (-30, 30))):
        viewer.window.drag(button, *delta)
        _, moved = viewer.screenshot()
        assert differing(moved, home) > 0.01, f"{button} drag changed nothing"
        viewer.key("R")
        assert differing(viewer.screenshot()[1], home) == 0
    viewer.window.scroll(3)  # scroll up: zoom in
    _, zoomed = viewer.screenshot()
    covered = lambda img: (np.abs(img.astype(int) - home[0, 0]).max(axis=2) > 8).mean()  # noqa: E731
    assert covered(zoomed) > covered(home) * 1.2


def test_hud_is_drawn_and_s_leaves_it_out(viewer):
    _, view = viewer.screenshot()
    _, with_hud = viewer.screenshot(hud=True)
    assert differing(view[:60, :200], with_hud[:60, :200]) > 0.05  # status, top-left
    assert differing(viewer.window.read(), with_hud) == 0  # Shift+S is what the window shows
    viewer.key("H")
    _, with_help = viewer.screenshot(hud=True)
    assert differing(with_hud[:, 200:], with_help[:, 200:]) > 0.05  # the key list
    viewer.controller.state.help = 0
    viewer.key("U", "U")  # help off, HUD compact -> full -> off: what is on screen is the 3D view
    _, hidden = viewer.screenshot(hud=True)
    assert differing(hidden, view) == 0


def test_keys_change_light_material_and_normals(viewer):
    _, base = viewer.screenshot()
    checks = [("shift+EQUAL", "shininess"), ("RIGHT", "light"), ("C", "crease"),
              ("O", "light off")]
    for key, what in checks:
        viewer.key(key)
        _, img = viewer.screenshot()
        assert differing(img, base) > 0.002, f"{key} ({what}) changed nothing"
        base = img


def test_f12_prints_one_line_of_pure_json(viewer):
    viewer.key("B", "F12")
    stats = json.loads(viewer.lines[-1])  # the whole line: no prefix, nothing after
    assert stats["view"] == "split" and stats["size"] == list(SIZE)
    assert stats["frames"] >= 1 and stats["gl_total"] >= 0


def test_e_writes_the_view_as_a_scene_that_renders_the_same_headless(viewer, tmp_path,
                                                                       gl_ctx):
    viewer.window.drag("left", 50, -20)  # a view found by orbiting, an edited light, material
    viewer.window.scroll(1)
    viewer.key("RIGHT", "UP", "shift+EQUAL", "C", "2")
    taken = tmp_path / "shots" / "shadelab-sphere-view.toml"
    taken.write_text("# mine\n")
    viewer.key("E")
    path = Path(viewer.lines[-1].removeprefix("saved scene: "))
    assert path.parent == taken.parent and path != taken
    assert taken.read_text() == "# mine\n"  # never overwritten
    _, shown = viewer.screenshot()

    written = load_scene(path)
    c = viewer.controller
    for field in ("eye", "target", "up", "fov_y", "near", "far"):
        assert np.array_equal(getattr(written.camera, field), getattr(c.orbit.camera, field))
    for mine, theirs in zip(c.scene.lights, written.lights, strict=True):
        for field in ("position", "direction", "diffuse", "specular", "cutoff", "enabled"):
            assert np.array_equal(getattr(mine, field), getattr(theirs, field)), field
    assert written.objects[0].material.shininess == c.scene.objects[0].material.shininess
    assert written.render.mode == "gouraud" and tuple(written.render.size) == SIZE
    renderer = Renderer(gl_ctx)
    try:
        renderer.load(written)
        assert differing(renderer.render(DrawRequest()).color, shown) < 0.002  # what `shadelab render` draws
    finally:
        renderer.release()
    viewer.key("E")
    assert Path(viewer.lines[-1].removeprefix("saved scene: ")) not in (path, taken)


def test_title_follows_mode_and_view(viewer):
    assert viewer.window.title == "shadelab - sphere.toml - phong"
    viewer.key("1", "B")
    assert viewer.window.title == "shadelab - sphere.toml - flat (split)"
    viewer.key("B", "D")
    assert viewer.window.title == "shadelab - sphere.toml - flat (difference)"


def test_v_toggles_the_windows_vsync(viewer):
    viewer.key("V")
    assert viewer.window.vsync is True and viewer.controller.state.vsync is True
    viewer.key("V")
    assert viewer.window.vsync is False


def test_shader_hot_reload_keeps_last_good_program(open_viewer, tmp_path):
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    viewer = open_viewer(shader_dir=shaders)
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


def test_scene_hot_reload_and_scene_errors(viewer, scene_path):
    _, before = viewer.screenshot()
    text = scene_path.read_text()
    scene_path.write_text(text.replace("diffuse = [0.8, 0.3, 0.25]", "diffuse = [0.2, 0.8, 0.3]"))
    viewer.wait_line("scene reloaded")
    _, after = viewer.screenshot()
    assert differing(after, before) > 0.05
    scene_path.write_text(text + "\nthis is = = not toml\n")
    assert "sphere.toml" in viewer.wait_line("scene error: ")
    assert differing(viewer.screenshot()[1], after) == 0  # the last good scene keeps drawing


def test_drop_loads_a_mesh_file_and_rejects_a_bad_one(viewer, tmp_path):
    obj = tmp_path / "tetra.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    viewer.window.drop(obj)
    viewer.settle()
    renderer = viewer.controller.renderer
    assert sum(g.face_count for g in renderer.gpu_meshes) == 4
    assert viewer.window.title.startswith("shadelab - tetra.obj")
    assert viewer.lines[-1] == f"loaded: {obj}"
    bad = tmp_path / "bad.obj"
    bad.write_text("this is not a mesh\n")
    viewer.window.drop(bad)
    viewer.settle()
    assert viewer.controller.status.message.startswith("error: cannot load bad.obj")
    assert sum(g.face_count for g in renderer.gpu_meshes) == 4


# ---------------------------------------------------------------- only a real window shows


@pytest.mark.window
def test_the_window_shows_what_the_headless_renderer_draws(launch, scene_path, gl_ctx):
    viewer = launch()
    renderer = headless(gl_ctx, scene_path)
    try:
        for key, mode in (("1", "flat"), ("2", "gouraud"), ("3", "phong")):
            viewer.key(key)
            path, image = viewer.screenshot()
            assert mode in path.name and image.shape == (SIZE[1], SIZE[0], 3)
            assert differing(image, renderer.render(DrawRequest(mode, SIZE)).color) < 0.005
    finally:
        renderer.release()
    viewer.key("Escape")
    assert viewer.wait_exit() == 0


@pytest.mark.window
def test_real_keys_and_mouse_reach_the_viewer(launch):
    """X key events (Shift, keysyms like `plus`) and button + motion events, through GLFW."""
    viewer = launch()
    _, home = viewer.screenshot()
    _, with_hud = viewer.screenshot(hud=True)
    assert differing(home[:60, :200], with_hud[:60, :200]) > 0.05  # Shift+S keeps the HUD
    for button, delta in ((1, (60, 25)), (3, (40, -20))):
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
    viewer.key("r", "plus", "bracketleft")
    assert differing(viewer.screenshot()[1], home) > 0.002  # shininess up, through `plus`


@pytest.mark.window
def test_real_window_resizes_keep_rendering(launch):
    viewer = launch()
    _, first = viewer.screenshot()
    viewer.resize(400, 300)
    assert viewer.screenshot()[1].shape == (300, 400, 3)
    viewer.resize(1, 1)  # X has no 0 x 0 window; the 0 x 0 path is tested below
    assert viewer.screenshot()[1].shape == (1, 1, 3)
    viewer.x.xdotool("windowunmap", "--sync", viewer.window)
    viewer.x.xdotool("windowmap", "--sync", viewer.window)
    viewer.resize(*SIZE)
    _, again = viewer.screenshot()
    assert differing(first, again) == 0
    viewer.key("q")
    assert viewer.wait_exit() == 0


@pytest.mark.window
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


@pytest.mark.window
@pytest.mark.parametrize("key", ["Escape", "q"])
def test_quit_keys_exit_with_code_0(launch, key):
    viewer = launch()
    viewer.key(key)
    assert viewer.wait_exit() == 0


@pytest.mark.window
def test_plain_shadelab_with_a_display_opens_the_viewer(xserver, tmp_path):
    viewer = Viewer(xserver, [], cwd=tmp_path)
    try:
        assert viewer.ready.startswith("ready 800x500")  # the bundled scene's size
        viewer.key("Escape")
        assert viewer.wait_exit() == 0
    finally:
        viewer.close()


@pytest.mark.window
def test_bench_viewer_times_every_mode_in_the_window_and_headless(xserver, tmp_path):
    """`shadelab bench viewer` draws through the real window path and headless, per mode."""
    done = shadelab("bench", "viewer", "--size", "160x120", "--frames", "5", "--warmup", "1",
                    "--json", env=xserver.env(), cwd=tmp_path)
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


# ---------------------------------------------------------------- the controller, headless window


def test_a_minimised_window_waits_instead_of_drawing_and_redraws_on_restore(viewer):
    """The headless window runs the GLFW window's loop pass (WindowBase.step)."""
    window = viewer.window
    frames = window.frames
    window.iconify()
    assert viewer.frame(3) is False and window.frames == frames
    assert window.waits[-3:] == [IDLE_WAIT] * 3  # the loop sleeps on events, never spins
    window.iconify(False)  # the restore reports the size again
    assert viewer.frame() is True and window.frames == frames + 1 and window.waits[-1] == 0.0
    window.resize(0, 0)  # some platforms report a 0 x 0 framebuffer instead
    assert viewer.frame() is False and window.waits[-1] == IDLE_WAIT


def test_controller_survives_zero_size_and_resizes(viewer):
    window, c = viewer.window, viewer.controller
    window.resize(0, 0)
    assert viewer.frame() is False
    for view in ("single", "split", "difference"):
        c.state.view = view
        for size in ((1, 1), (2, 1), (5, 3), (0, 7), (64, 48)):
            window.resize(*size)
            assert viewer.frame() is (size[0] > 0 and size[1] > 0)


def test_mode_switches_compile_nothing_and_allocate_nothing(viewer):
    c = viewer.controller
    for view in ("single", "split", "difference", "single"):  # warm every path once
        c.state.view = view
        viewer.frame()
    compiles = c.renderer.programs.compile_count
    before = probe_gl_objects(viewer.window.gl_loader)
    for i in range(60):
        viewer.key("M")
        if i % 20 == 0:
            viewer.key("B")
    assert c.renderer.programs.compile_count == compiles
    assert probe_gl_objects(viewer.window.gl_loader) == before


def test_actions_edit_material_lights_and_normals(viewer):
    controller = viewer.controller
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


def test_orbit_cam_keeps_distance_and_reset_restores(viewer):
    controller = viewer.controller
    cam = controller.orbit.camera
    home_eye = cam.eye.copy()
    distance = np.linalg.norm(cam.eye - cam.target)
    viewer.window.drag("left", 40, 15)
    assert np.linalg.norm(cam.eye - cam.target) == pytest.approx(distance)
    assert not np.allclose(cam.eye, home_eye)
    viewer.window.drag("right", 10, 0)
    viewer.window.scroll(2)
    assert np.linalg.norm(controller.orbit.camera.eye - controller.orbit.camera.target) \
        == pytest.approx(distance * 0.81)
    viewer.key("R")
    assert np.allclose(controller.orbit.camera.eye, home_eye)


def test_shader_reload_error_keeps_programs_and_leaks_nothing(open_viewer, tmp_path):
    shaders = tmp_path / "shaders"
    shutil.copytree(REPO / "shaders", shaders)
    viewer = open_viewer(shader_dir=shaders, poll_interval=3600.0)
    c, loader = viewer.controller, viewer.window.gl_loader

    def draw_every_mode() -> None:
        for key in ("1", "2", "3"):
            viewer.key(key)

    c.reload_shaders()  # the driver may keep one deleted program referenced: settle first
    draw_every_mode()
    before = probe_gl_objects(loader)
    for _ in range(3):  # good reloads replace programs one for one
        c.reload_shaders()
        draw_every_mode()
    assert c.status.shader_error == ""
    assert probe_gl_objects(loader) == before
    programs = dict(c.overlay_programs.programs)
    (shaders / "overlay_text.frag").write_text("#version 330 core\nvoid main() { oops }\n")
    c.reload_shaders()
    assert "overlay_text.frag:2" in c.status.shader_error
    assert c.overlay_programs.programs == programs  # the last good ones, still drawing
    assert viewer.frame()


def test_screenshot_png_is_what_the_controller_drew(viewer):
    viewer.window.key("S")
    assert viewer.frame()
    path = Path(viewer.lines[-1].removeprefix("screenshot: "))
    shot = np.asarray(Image.open(path))
    drawn = viewer.window.read()
    assert shot.shape == (SIZE[1], SIZE[0], 3)
    assert (shot != drawn).any()  # the HUD was drawn after the shot was taken ...
    hud_free = slice(SIZE[1] - 40, None)  # below the status panel
    assert (shot[hud_free] == drawn[hud_free]).mean() > 0.99  # ... top-left only


# ---------------------------------------------------------------- pure parts


def test_split_cells_tile_the_window_in_a_grid():
    for width, height in ((1, 1), (2, 3), (3, 3), (7, 5), (8, 8), (320, 240), (1281, 721)):
        cells = [*split_rects(width, height), info_rect(width, height)]
        covered = np.zeros((height, width), int)
        for x, y, w, h in cells:
            assert w >= 0 and h >= 0 and x + w <= width and y + h <= height
            covered[y:y + h, x:x + w] += 1
        assert covered.max() <= 1  # no overlaps
        widths = {w for _, _, w, _ in cells}
        heights = {h for _, _, _, h in cells}
        assert max(widths) - min(widths) <= 1 and max(heights) - min(heights) <= 1
        if width >= 8 and height >= 8:  # gaps of SPLIT_GAP between the cells, nothing else
            assert (covered == 0).sum() == 2 * height + 2 * width - 4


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


def test_zoom_out_stops_while_the_scene_still_spans_a_tenth_of_the_view():
    """Issue 24: scrolling on never zooms into a blank view (nor past MAX_COORDINATE)."""
    from app.scene.contract import MAX_COORDINATE, Camera
    from app.viewer.camera import MIN_DISTANCE_FRACTION, MIN_SCENE_SHARE

    cam = Camera(eye=np.array([0.0, 0.0, 5.0]), target=np.zeros(3), fov_y=40.0)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    orbit = OrbitCamera(cam, corners)
    orbit.zoom(-10_000)
    # the bounding sphere (radius sqrt 3) spans MIN_SCENE_SHARE of the half height, exactly
    share = math.sqrt(3) / orbit.distance / math.tan(math.radians(20.0))
    assert share == pytest.approx(MIN_SCENE_SHARE) and cam.far < MAX_COORDINATE
    orbit.zoom(10_000)
    assert orbit.distance == pytest.approx(5.0 * MIN_DISTANCE_FRACTION)
    far = OrbitCamera(Camera(eye=np.array([0.0, 0.0, 500.0])), corners)
    far.zoom(-3)  # a scene's own camera farther than that: zooming out stays where it is
    assert far.distance == pytest.approx(500.0)


def test_scrolling_out_far_on_a_mesh_leaves_it_drawn_in_view_and_split(gl_headless, tmp_path):
    from app.scene.contract import MIN_FOV_Y

    v = HeadlessViewer(gl_headless, MESH_DIR / "bunny.ply", (640, 480),
                       ViewerOptions(screenshot_dir=tmp_path, samples=0))
    try:
        v.frame()
        v.window.scroll(-2000)
        background = np.round(np.array(v.controller.scene.render.background) * 255)
        for key in ("", "B"):
            if key:
                v.key(key)
            _, image = v.screenshot()
            drawn = (np.abs(image.astype(float) - background) > 3).any(axis=2).sum()
            assert drawn > 300, f"{key or 'view'}: {drawn} pixels of the bunny left"
        cameras = [c for _, c in v.controller.composer.views(v.controller.state, (640, 480),
                                                              v.controller.orbit.camera)]
        assert len(cameras) == 3 and min(c.fov_y for c in cameras) > MIN_FOV_Y
    finally:
        v.close()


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
