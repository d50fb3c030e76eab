"""Extra passes over the renderer's output: wireframe, normals, difference heat map, split layout.

Everything here draws *around* `Renderer.draw`, never instead of it: the
shading itself is always the headless renderer's. GL objects are allocated
through a GLRegistry and released by the class that allocated them; the
overlay programs live in the renderer's program cache, which releases them.
"""

from dataclasses import replace

import moderngl
import numpy as np

from app.render.attributes import floats, vertex_array
from app.render.programs import ProgramCache, ProgramSpec, program_spec
from app.render.renderer import Renderer
from app.render.request import DrawRequest, DrawStats
from app.render.uniforms import set_object, set_uniform
from app.scene.frame import Frame
from app.viewer.glstate import GLRegistry

# Overlay programs and their stages, from the same shader folder as the renderer's.
OVERLAY_STAGES: dict[str, dict[str, str]] = {
    "wire": {"vertex_shader": "overlay_line.vert", "fragment_shader": "overlay_color.frag"},
    "vertex_normals": {"vertex_shader": "overlay_normals.vert",
                       "geometry_shader": "overlay_vertex_normals.geom",
                       "fragment_shader": "overlay_color.frag"},
    "face_normals": {"vertex_shader": "overlay_normals.vert",
                     "geometry_shader": "overlay_face_normals.geom",
                     "fragment_shader": "overlay_color.frag"},
    "text": {"vertex_shader": "overlay_quad.vert", "fragment_shader": "overlay_text.frag"},
    "difference": {"vertex_shader": "overlay_quad.vert",
                   "fragment_shader": "overlay_difference.frag"},
}

NORMALS_MODES = ("off", "vertex", "face", "both")
WIRE_COLOR = (0.92, 0.92, 0.92, 1.0)
VERTEX_NORMAL_COLOR = (1.0, 0.8, 0.2, 1.0)
FACE_NORMAL_COLOR = (0.2, 0.85, 1.0, 1.0)
DEPTH_BIAS = 4e-4        # NDC depth: lines on a surface must pass its depth test
NORMAL_LENGTH = 0.04     # of the scene's bounding-box diagonal
DIFFERENCE_GAIN = 4.0    # a largest-channel difference of 0.25 is full scale
SPLIT_GAP = 2            # pixels between split-view panels

Rect = tuple[int, int, int, int]  # x, y (bottom-left, GL window pixels), width, height


def split_rects(width: int, height: int, gap: int = SPLIT_GAP) -> list[Rect]:
    """The split view's three panels (flat, Gouraud, Phong) in a 2 x 2 grid of the window,
    `gap` pixels apart: flat and Gouraud on top, Phong bottom-left; the fourth cell,
    bottom-right, is the HUD's (`info_rect`). A cell of the window's own shape shows the
    window's view at half its size, larger than a third of the width each would.

    Cells differ by at most one pixel; in a window too small for the gaps they go, and a
    cell can be 0 wide or high (the caller skips it).
    """
    return _grid(width, height, gap)[:3]


def info_rect(width: int, height: int, gap: int = SPLIT_GAP) -> Rect:
    """The split view's fourth cell (bottom-right), where its HUD goes."""
    return _grid(width, height, gap)[3]


def _grid(width: int, height: int, gap: int) -> list[Rect]:
    gx = gap if width - gap >= 2 else 0
    gy = gap if height - gap >= 2 else 0
    left, bottom = (max(width - gx, 0) + 1) // 2, max(height - gy, 0) // 2
    right, top = max(width - gx - left, 0), max(height - gy - bottom, 0)
    upper = bottom + gy  # GL rects: y from the window's bottom
    return [(0, upper, left, top), (left + gx, upper, right, top), (0, 0, left, bottom),
            (left + gx, 0, right, bottom)]


class MultisampleTarget:
    """A multisampled colour + depth framebuffer of the window's size: the 3D view is drawn
    here and resolved into the window, which stays single-sampled (the HUD's text is drawn
    after, pixel-exact). Allocated on first use and when the size or sample count changes."""

    def __init__(self, ctx: moderngl.Context, registry: GLRegistry) -> None:
        self.ctx, self.registry = ctx, registry
        self.key: tuple | None = None
        self._objects: list = []
        self.fbo: moderngl.Framebuffer | None = None

    def bind(self, size: tuple[int, int], samples: int) -> moderngl.Framebuffer:
        if self.key != (tuple(size), samples):
            self.release()
            color = self.registry.track(self.ctx.renderbuffer(size, 4, samples=samples))
            depth = self.registry.track(self.ctx.depth_renderbuffer(size, samples=samples))
            self.fbo = self.registry.track(self.ctx.framebuffer([color], depth))
            self._objects, self.key = [self.fbo, color, depth], (tuple(size), samples)
        self.fbo.use()
        return self.fbo

    def resolve(self, screen: moderngl.Framebuffer) -> None:
        """Average the samples into `screen` (same size) and bind it."""
        self.ctx.copy_framebuffer(screen, self.fbo)
        screen.use()

    def release(self) -> None:
        for obj in self._objects:
            self.registry.release(obj)
        self._objects, self.fbo, self.key = [], None, None


def overlay_spec(name: str) -> ProgramSpec:
    """The program cache's key of overlay program `name` (no defines)."""
    return program_spec(OVERLAY_STAGES[name], name=f"overlay-{name}", about=f"overlay {name}",
                        kind="overlay")


class OverlayPrograms:
    """The overlay programs by name, from the shared program cache.

    All are compiled up front, so a broken overlay shader fails at start-up and
    not at the first key press. The cache's reload swaps them with every other
    program, all or none; `generation` tells vertex-array holders to rebuild.
    """

    def __init__(self, cache: ProgramCache) -> None:
        self.cache = cache
        for name in OVERLAY_STAGES:
            cache.get(overlay_spec(name))

    def __getitem__(self, name: str) -> moderngl.Program:
        return self.cache.get(overlay_spec(name))

    @property
    def programs(self) -> dict[str, moderngl.Program]:
        return {name: self[name] for name in OVERLAY_STAGES}

    @property
    def generation(self) -> int:
        return self.cache.generation

    def release(self) -> None:
        """Nothing of its own: the cache (the renderer's) releases the programs."""


class ScreenQuad:
    """Draws rectangles in window pixels with a quad program (no vertex buffer)."""

    def __init__(self, ctx: moderngl.Context, programs: OverlayPrograms,
                 registry: GLRegistry) -> None:
        self.ctx, self.programs, self.registry = ctx, programs, registry
        self._vaos: dict[str, moderngl.VertexArray] = {}
        self._generation = programs.generation

    def program(self, name: str) -> moderngl.Program:
        return self.programs[name]

    def draw(self, name: str, rect: Rect, viewport: tuple[int, int]) -> None:
        """Draw program `name` over `rect` of a viewport of this size (its uniforms set)."""
        if self._generation != self.programs.generation:
            self.release()
            self._generation = self.programs.generation
        if name not in self._vaos:
            self._vaos[name] = self.registry.track(self.ctx.vertex_array(self.programs[name], []))
        x, y, w, h = rect
        vw, vh = viewport
        ndc = (2 * x / vw - 1, 2 * y / vh - 1, 2 * (x + w) / vw - 1, 2 * (y + h) / vh - 1)
        set_uniform(self.programs[name], "u_rect", ndc)
        self._vaos[name].render(moderngl.TRIANGLE_STRIP, vertices=4)

    def release(self) -> None:
        for vao in self._vaos.values():
            self.registry.release(vao)
        self._vaos.clear()


class MeshOverlays:
    """Wireframe and normal lines over the renderer's meshes.

    Built from the CPU meshes (`renderer.meshes`) into buffers of our own,
    float32 position + normal: the renderer's vertex buffers may store normals
    encoded, and the overlays should not depend on that layout. Allocated only
    while an overlay is on; rebuilt when the renderer loads other meshes.
    """

    def __init__(self, ctx: moderngl.Context, programs: OverlayPrograms,
                 registry: GLRegistry) -> None:
        self.ctx, self.programs, self.registry = ctx, programs, registry
        self._buffers: list[tuple[moderngl.Buffer, moderngl.Buffer]] = []
        self._vaos: dict[tuple[int, str], moderngl.VertexArray] = {}
        self._meshes: list | None = None  # the renderer's list the buffers were built for
        self._generation = -1

    def _sync(self, renderer: Renderer) -> None:
        """Drop buffers of replaced meshes, and vertex arrays of replaced programs."""
        if renderer.meshes is not self._meshes:
            self.release()
            self._meshes = renderer.meshes
            for mesh in renderer.meshes:
                data = np.hstack([mesh.positions, mesh.normals]).astype("f4")
                vbo = self.registry.track(self.ctx.buffer(data.tobytes()))
                ibo = self.registry.track(self.ctx.buffer(mesh.faces.astype("u4").tobytes()))
                self._buffers.append((vbo, ibo))
        if self._generation != self.programs.generation:
            self._release_vaos()
            self._generation = self.programs.generation

    def _vao(self, index: int, kind: str) -> moderngl.VertexArray:
        key = (index, kind)
        if key not in self._vaos:
            vbo, ibo = self._buffers[index]
            indices = None if kind == "vertex_normals" else ibo  # one line per vertex, not corner
            self._vaos[key] = self.registry.track(vertex_array(
                self.ctx, self.programs[kind], vbo, floats("in_position", "in_normal"), indices))
        return self._vaos[key]

    def draw(self, renderer: Renderer, frame: Frame, wireframe: bool, normals: str,
             length: float) -> None:
        """Draw the enabled overlays into the current viewport (depth test on, as left by draw)."""
        if not wireframe and normals == "off":
            return
        self._sync(renderer)
        passes = [("wire", WIRE_COLOR)] if wireframe else []
        if normals in ("vertex", "both"):
            passes.append(("vertex_normals", VERTEX_NORMAL_COLOR))
        if normals in ("face", "both"):
            passes.append(("face_normals", FACE_NORMAL_COLOR))
        for kind, color in passes:
            self._draw_pass(renderer, frame, kind, color, length)

    def _draw_pass(self, renderer: Renderer, frame: Frame, kind: str, color: tuple,
                   length: float) -> None:
        program = self.programs[kind]
        set_uniform(program, "u_color", color)
        set_uniform(program, "u_depth_bias", DEPTH_BIAS)
        set_uniform(program, "u_projection", frame.projection)
        set_uniform(program, "u_length", float(length))
        self.ctx.wireframe = kind == "wire"  # glPolygonMode(GL_LINE): real edges, no geometry
        try:
            for i, (mesh, of) in enumerate(zip(renderer.meshes, frame.objects, strict=True)):
                set_object(program, of)
                vao = self._vao(i, kind)
                if kind == "vertex_normals":
                    vao.render(moderngl.POINTS, vertices=len(mesh.positions))
                else:
                    vao.render(moderngl.TRIANGLES)
        finally:
            self.ctx.wireframe = False

    def _release_vaos(self) -> None:
        for vao in self._vaos.values():
            self.registry.release(vao)
        self._vaos.clear()

    def release(self) -> None:
        self._release_vaos()
        for vbo, ibo in self._buffers:
            self.registry.release(vbo)
            self.registry.release(ibo)
        self._buffers = []
        self._meshes = None


class ColorTarget:
    """An offscreen RGBA8 texture with a depth buffer, to render a mode into and sample."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], registry: GLRegistry) -> None:
        self.size, self.registry = tuple(size), registry
        self.texture = registry.track(ctx.texture(self.size, 4))
        self.depth = registry.track(ctx.depth_renderbuffer(self.size))
        self.fbo = registry.track(ctx.framebuffer([self.texture], self.depth))

    def release(self) -> None:
        for obj in (self.fbo, self.texture, self.depth):
            self.registry.release(obj)


class DifferenceView:
    """|mode - Phong| as a heat map: both rendered offscreen, composited by a quad."""

    def __init__(self, ctx: moderngl.Context, quad: ScreenQuad, registry: GLRegistry) -> None:
        self.ctx, self.quad, self.registry = ctx, quad, registry
        self._targets: list[ColorTarget] = []

    def _ensure(self, size: tuple[int, int]) -> list[ColorTarget]:
        if not self._targets or self._targets[0].size != tuple(size):
            self.release()  # a resize replaces the pair; the old one is released first
            self._targets = [ColorTarget(self.ctx, size, self.registry) for _ in range(2)]
        return self._targets

    def draw(self, renderer: Renderer, request: DrawRequest, screen: moderngl.Framebuffer,
             background: np.ndarray) -> DrawStats:
        """Render `request` and the same in Phong offscreen, then the heat map over all of
        `screen` (at the origin, of the request's size)."""
        (x, y), (w, h) = request.origin, request.size
        current, reference = self._ensure((w, h))
        stats = None
        for target, m in ((current, request.modes), (reference, "phong")):
            target.fbo.use()
            target.fbo.clear(*[float(c) for c in background], 1.0, depth=1.0)
            drawn = renderer.draw(replace(request, modes=m, origin=(0, 0)))
            stats = stats or drawn  # the HUD reports the current mode's draw
        screen.use()
        self.ctx.viewport = (x, y, w, h)
        self.ctx.disable(moderngl.DEPTH_TEST)
        current.texture.use(0)
        reference.texture.use(1)
        program = self.quad.program("difference")
        set_uniform(program, "u_current", 0)
        set_uniform(program, "u_reference", 1)
        set_uniform(program, "u_origin", (x, y))
        set_uniform(program, "u_gain", DIFFERENCE_GAIN)
        set_uniform(program, "u_legend", False)
        self.quad.draw("difference", (0, 0, w, h), (w, h))
        return stats

    def draw_legend(self, rect: Rect, viewport: tuple[int, int]) -> None:
        """The colour scale, 0 at the left to 1/gain at the right, in window pixels."""
        self.ctx.viewport = (0, 0, *viewport)
        set_uniform(self.quad.program("difference"), "u_legend", True)
        self.quad.draw("difference", rect, viewport)

    def release(self) -> None:
        for target in self._targets:
            target.release()
        self._targets = []
