"""Headless contexts: both backends for real (EGL and OSMesa, in one process), no mocks.

CI installs libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri and libosmesa6, so nothing here is skipped.

Readback convention: row 0 of an array read from a framebuffer is GL's window
row y = 0, the BOTTOM row, and pixel (0, 0) is the bottom-left one, whose
centre is at gl_FragCoord (0.5, 0.5). The project's PNGs are top-left; the
renderer flips at readback, nothing here does.
"""

import gc
import os
import re
import weakref

import moderngl
import numpy as np
import pytest

from app.errors import BackendError
from app.platforms.headless import BACKENDS, HeadlessContext, create_context
from app.platforms.info import gl_info

REAL_BACKENDS = [b for b in BACKENDS if b != "auto"]

# --- one tiny self-contained drawing -------------------------------------

W, H = 64, 48
BACKGROUND = (0.2, 0.4, 0.6, 0.0)  # 0.2 * 255 etc. are whole numbers: (51, 102, 153, 0)

# Lower-left half of the viewport: red at window (0, 0), green at (W, 0),
# blue at (0, H). At a pixel centre (x, y) the colour is therefore
# (1 - x/W - y/H, x/W, y/H), and the pixel is covered iff x/W + y/H < 1
# (no pixel centre lies exactly on the hypotenuse for 64 x 48: 3x + 4y = 192
# has no solution with x, y both half-integers).
TRIANGLE = np.array(
    [
        # x, y, r, g, b
        [-1.0, -1.0, 1.0, 0.0, 0.0],
        [1.0, -1.0, 0.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0, 0.0, 1.0],
    ],
    dtype="f4",
)

VERTEX_SHADER = """
#version 330 core
in vec2 in_position;
in vec3 in_color;
out vec3 v_color;
void main() {
    v_color = in_color;
    gl_Position = vec4(in_position, 0.0, 1.0);
}
"""

FRAGMENT_SHADER = """
#version 330 core
in vec3 v_color;
layout(location = 0) out vec4 out_color;  // RGBA8 attachment
layout(location = 1) out vec4 out_data;   // RGBA32F attachment
void main() {
    out_color = vec4(v_color, 1.0);
    out_data = vec4(gl_FragCoord.xy, v_color.gb);
}
"""


def render_triangle(ctx: moderngl.Context) -> tuple[np.ndarray, np.ndarray]:
    """Draw TRIANGLE into an RGBA8 + RGBA32F FBO; return both as (H, W, 4), row 0 = bottom."""
    ctx.enable_only(moderngl.NOTHING)
    color = ctx.renderbuffer((W, H), 4)
    data = ctx.renderbuffer((W, H), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[color, data])
    program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
    vbo = ctx.buffer(TRIANGLE.tobytes())
    vao = ctx.vertex_array(program, [(vbo, "2f 3f", "in_position", "in_color")])
    fbo.use()
    ctx.clear(*BACKGROUND)
    vao.render(moderngl.TRIANGLES)
    rgba8 = np.frombuffer(fbo.read(components=4, attachment=0), np.uint8).reshape(H, W, 4)
    rgba32f = np.frombuffer(fbo.read(components=4, attachment=1, dtype="f4"), "f4")
    for obj in (vao, vbo, program, fbo, color, data):
        obj.release()
    return rgba8.copy(), rgba32f.reshape(H, W, 4).copy()


def expected_triangle() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(covered mask, colour at each pixel centre, gl_FragCoord.xy), indexed [y, x]."""
    fx, fy = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    u, v = fx / W, fy / H
    covered = u + v < 1.0
    colour = np.stack([1.0 - u - v, u, v], axis=-1)
    return covered, colour, np.stack([fx, fy], axis=-1)


@pytest.fixture(scope="module")
def drawings() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The triangle from each backend, both contexts alive at once and used in turn."""
    with create_context("egl") as egl, create_context("osmesa") as osmesa:
        egl.make_current()
        first = render_triangle(egl.ctx)
        osmesa.make_current()
        from_osmesa = render_triangle(osmesa.ctx)
        egl.make_current()
        again = render_triangle(egl.ctx)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    return {"egl": first, "osmesa": from_osmesa}


# --- creation -------------------------------------------------------------


@pytest.mark.parametrize("backend", REAL_BACKENDS)
def test_backend_gives_core_context_of_at_least_3_3(backend: str) -> None:
    with create_context(backend) as hc:
        assert hc.backend == backend
        assert hc.ctx.version_code >= 330
        assert hc.ctx.info["GL_CONTEXT_PROFILE_MASK"] == 1  # core profile
        info = gl_info(hc)
        assert set(info) == {
            "GL_VENDOR",
            "GL_RENDERER",
            "GL_VERSION",
            "GL_SHADING_LANGUAGE_VERSION",
            "GL_MAX_TEXTURE_SIZE",
            "GL_MAX_RENDERBUFFER_SIZE",
            "GL_MAX_SAMPLES",
        }
        assert info["GL_RENDERER"].strip()
        assert re.match(r"\d\.\d\d", info["GL_SHADING_LANGUAGE_VERSION"])
        assert int(info["GL_MAX_TEXTURE_SIZE"]) >= 1024  # GL 3.3's minimum
        assert int(info["GL_MAX_SAMPLES"]) >= 4  # idem


def test_auto_picks_egl_here() -> None:
    with create_context("auto") as hc:
        assert hc.backend == "egl"


def test_gl_info_takes_a_bare_moderngl_context(gl_ctx: moderngl.Context) -> None:
    info = gl_info(gl_ctx)
    assert info["GL_VERSION"].startswith(f"{gl_ctx.version_code // 100}.")
    # GLSL's version equals GL's from 3.3 on: "4.5 (Core ...)" -> "4.50".
    major, minor = info["GL_VERSION"].split()[0].split(".")[:2]
    assert info["GL_SHADING_LANGUAGE_VERSION"].startswith(f"{major}.{minor}0")


def test_unknown_backend_is_a_backend_error() -> None:
    with pytest.raises(BackendError, match="unknown OpenGL backend 'vulkan'.*auto, egl, osmesa"):
        create_context("vulkan")


@pytest.mark.parametrize("backend", BACKENDS)
def test_require_above_the_driver_is_a_backend_error(
    gl_ctx: moderngl.Context, backend: str
) -> None:
    # One minor version above what this driver gives (4.5 -> 4.6 on llvmpipe).
    too_high = gl_ctx.version_code + 10
    with pytest.raises(BackendError) as caught:
        create_context(backend, require=too_high)
    message = str(caught.value)
    assert "\n" not in message
    assert f"OpenGL {too_high // 100}.{too_high // 10 % 10}+" in message
    if backend == "auto":
        assert "EGL:" in message and "OSMesa:" in message
    else:
        assert message.startswith({"egl": "EGL backend", "osmesa": "OSMesa backend"}[backend])


@pytest.mark.parametrize("variable", ["GLCONTEXT_LINUX_LIBEGL", "GLCONTEXT_LINUX_LIBGL"])
def test_egl_without_libegl_or_libgl_names_the_packages(
    monkeypatch: pytest.MonkeyPatch, variable: str
) -> None:
    # glcontext reads these to find libEGL.so.1 and libGL.so.1; it needs both.
    monkeypatch.setenv(variable, "/nonexistent/lib.so.1")
    with pytest.raises(BackendError, match=r"^EGL backend.*/nonexistent/lib.so.1.*libgl1 "):
        create_context("egl")


def test_missing_libraries_say_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    # Real load failures: point both libraries at files that do not exist.
    monkeypatch.setenv("GLCONTEXT_LINUX_LIBEGL", "/nonexistent/libEGL.so.1")
    monkeypatch.setenv("SHADELAB_OSMESA_LIBRARY", "/nonexistent/libOSMesa.so.8")
    with pytest.raises(
        BackendError, match=r"^EGL backend.*libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri"
    ):
        create_context("egl")
    with pytest.raises(BackendError, match=r"^OSMesa backend.*apt-get install libosmesa6"):
        create_context("osmesa")
    with pytest.raises(BackendError) as caught:
        create_context("auto")
    message = str(caught.value)
    assert message.startswith("no headless OpenGL 3.3+")
    assert "apt-get install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri" in message
    assert "apt-get install libosmesa6" in message
    assert "\n" not in message


# --- the same pixels from both backends -----------------------------------


def test_backends_draw_identical_bytes(drawings: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
    egl_rgba8, egl_float = drawings["egl"]
    osmesa_rgba8, osmesa_float = drawings["osmesa"]
    assert egl_rgba8.tobytes() == osmesa_rgba8.tobytes()
    assert egl_float.tobytes() == osmesa_float.tobytes()


@pytest.mark.parametrize("backend", REAL_BACKENDS)
def test_drawing_matches_the_analytic_triangle(
    drawings: dict[str, tuple[np.ndarray, np.ndarray]], backend: str
) -> None:
    rgba8, data = drawings[backend]
    covered, colour, frag_xy = expected_triangle()
    assert covered.sum() == 1536  # half of 64 x 48: the hypotenuse splits it evenly

    background8 = np.round(np.array(BACKGROUND) * 255).astype(np.uint8)
    assert (rgba8[~covered] == background8).all()
    assert (rgba8[covered][:, 3] == 255).all()
    diff = np.abs(rgba8[covered][:, :3].astype(int) - np.round(colour[covered] * 255))
    assert diff.max() <= 1  # float -> 8-bit rounding may differ by one

    background = np.array(BACKGROUND, dtype="f4")
    assert (data[~covered] == background).all()
    np.testing.assert_array_equal(data[covered][:, :2], frag_xy[covered])  # exact
    np.testing.assert_allclose(data[covered][:, 2:], colour[covered][:, 1:], atol=1e-5)


@pytest.mark.parametrize("backend", REAL_BACKENDS)
def test_known_pixels(drawings: dict[str, tuple[np.ndarray, np.ndarray]], backend: str) -> None:
    rgba8, data = drawings[backend]
    # [y, x]; (0, 0) is bottom-left, next to the red vertex, centre (0.5, 0.5).
    assert tuple(data[0, 0, :2]) == (0.5, 0.5)
    assert tuple(rgba8[0, 0]) == (250, 2, 3, 255)  # 255 * (0.982, 0.0078, 0.0104)
    assert tuple(rgba8[12, 16]) == (123, 66, 66, 255)  # 255 * (0.482, 0.258, 0.260)
    assert rgba8[0, 62, 3] == 255  # 62.5/64 + 0.5/48 < 1: covered
    assert tuple(rgba8[0, 63]) == (51, 102, 153, 0)  # 63.5/64 + 0.5/48 > 1: background
    assert rgba8[47, 0, 3] == 255  # top-left corner pixel: covered
    assert tuple(rgba8[47, 63]) == (51, 102, 153, 0)  # top-right: background
    assert tuple(data[47, 63]) == tuple(np.array(BACKGROUND, dtype="f4"))


# --- contexts side by side, and their lifetimes ---------------------------


def test_released_context_hands_back_the_previous_one(gl_ctx: moderngl.Context) -> None:
    texels = bytes(range(16))
    keep = gl_ctx.texture((2, 2), 4, texels)
    with create_context("osmesa") as other:
        assert other.backend == "osmesa"
        render_triangle(other.ctx)
    # No make_current() here: releasing `other` made the session context current again.
    assert keep.read() == texels
    assert render_triangle(gl_ctx)[0][0, 0, 3] == 255
    keep.release()


def test_egl_rebinds_after_osmesa_was_bound_behind_its_back() -> None:
    # moderngl's own `with ctx:` binds OSMesa without app.platforms.headless knowing, so
    # glvnd still believes EGL is current and would skip a plain eglMakeCurrent.
    with create_context("egl") as egl, create_context("osmesa") as osmesa:
        egl.make_current()
        with osmesa.ctx:
            assert render_triangle(osmesa.ctx)[0][0, 0, 3] == 255
        egl.make_current()
        assert render_triangle(egl.ctx)[0][0, 0, 3] == 255


@pytest.mark.parametrize("backend", REAL_BACKENDS)
def test_objects_dropped_under_another_context_do_not_hit_it(backend: str) -> None:
    texels = bytes(range(16))
    with create_context("egl") as owner:
        keep = owner.ctx.texture((2, 2), 4, texels)
        with create_context(backend) as other:
            # Make `other` hold a texture with the same GL name as `keep`.
            dropped = [other.ctx.texture((1, 1), 4) for _ in range(keep.glo)]
            assert dropped[-1].glo == keep.glo
            owner.make_current()
            del dropped  # dropped while `owner` is current: gc_mode "auto" would delete `keep`
            gc.collect()
        # Leaving the block released `other`, deleting its queued textures in `other`.
        assert keep.read() == texels


@pytest.mark.parametrize("backend", BACKENDS)
def test_twenty_create_release_cycles_leave_nothing_behind(
    gl_ctx: moderngl.Context, backend: str
) -> None:
    fds_before = len(os.listdir("/proc/self/fd"))
    contexts: list[weakref.ref[HeadlessContext]] = []
    for _ in range(20):
        with create_context(backend) as hc:
            render_triangle(hc.ctx)
            hc.ctx.texture((8, 8), 4)  # dropped on purpose: release() must delete it
            contexts.append(weakref.ref(hc))
        assert hc.released
        assert isinstance(hc.ctx.mglo, moderngl.InvalidObject)
        assert not hc.ctx.objects  # the dropped texture was deleted, not left queued
        hc.release()  # idempotent
        with pytest.raises(BackendError, match="already released"):
            hc.make_current()
    del hc
    gc.collect()
    assert all(ref() is None for ref in contexts)  # app.platforms.headless keeps no references
    assert len(os.listdir("/proc/self/fd")) == fds_before
    assert render_triangle(gl_ctx)[0][0, 0, 3] == 255  # the session context still works


# --- the headless window ---------------------------------------------------


class _HalfRed:
    """WindowCallbacks that record events and paint the lower half red, the upper blue."""

    def __init__(self) -> None:
        self.events: list[tuple] = []
        self.size = (0, 0)

    def on_key(self, key: str, shift: bool = False, repeat: bool = False) -> None:
        self.events.append(("key", key, shift, repeat))

    def on_drag(self, button: str, dx: float, dy: float, window_height: float) -> None:
        self.events.append(("drag", button, dx, dy, window_height))

    def on_scroll(self, dy: float) -> None:
        self.events.append(("scroll", dy))

    def on_resize(self, width: int, height: int) -> None:
        self.size = (width, height)
        self.events.append(("resize", width, height))

    def on_scale(self, scale: float) -> None:
        self.events.append(("scale", scale))

    def on_drop(self, paths: list[str]) -> None:
        self.events.append(("drop", paths))

    def tick(self, now: float) -> None:
        pass

    def on_render(self, screen: moderngl.Framebuffer, now: float) -> bool:
        w, h = self.size
        if not (w and h):
            return False
        screen.use()
        screen.clear(0.0, 0.0, 1.0, 1.0, viewport=(0, 0, w, h))
        screen.clear(1.0, 0.0, 0.0, 1.0, viewport=(0, 0, w, h // 2))  # GL's y = 0 is the bottom
        return True


def test_headless_window_routes_events_and_reads_back_top_row_first(gl_headless) -> None:
    from app.platforms.headless_window import HeadlessWindow

    window, callbacks = HeadlessWindow((8, 6), context=gl_headless), _HalfRed()
    try:
        window.attach(callbacks)
        window.key("shift+S")
        window.key("M", repeat=True)
        window.drag("left", 3, -2)
        window.scroll(1)
        window.drop("a.obj")
        assert callbacks.events == [("scale", 1.0), ("resize", 8, 6), ("key", "S", True, False),
                                    ("key", "M", False, True), ("drag", "left", 3.0, -2.0, 6.0),
                                    ("scroll", 1.0), ("drop", ["a.obj"])]
        assert window.frame() is True
        image = window.read()
        assert image.shape == (6, 8, 3)
        assert (image[:3] == [0, 0, 255]).all() and (image[3:] == [255, 0, 0]).all()
        window.resize(0, 0)  # minimised: nothing is drawn
        assert window.frame() is False and window.frames == 1
        window.resize(5, 4)
        assert window.frame() is True and window.read().shape == (4, 5, 3)
        window.close()
        assert window.closed
    finally:
        window.release()
    assert not gl_headless.released  # a borrowed context stays


def test_headless_window_owns_a_context_it_created(gl_headless) -> None:
    from app.platforms.headless_window import HeadlessWindow

    window = HeadlessWindow((4, 4))
    assert window.context is not gl_headless and window.context.backend == "egl"
    window.attach(_HalfRed())
    assert window.frame()
    own = window.context
    window.release()
    assert own.released and not gl_headless.released
    assert gl_headless.ctx.info["GL_RENDERER"]  # the session context is current and works
