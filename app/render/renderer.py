"""The shading renderer: draws a loaded scene as a DrawRequest asks, into a given context.

It never creates a context (the platforms do), so the same drawing code runs in CI and
in a window. Its public surface is small: `load(scene)`, then `draw(request)` into the
bound framebuffer or `render(request)` offscreen (app/render/request.py says what a
request holds), `frame(camera, aspect)` for the matrices a draw uses, `keys(request)`
for the programs it would use, `max_size()` and `release()`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import moderngl
import numpy as np

from app.errors import ShadelabError
from app.geometry.mesh import Mesh
from app.render.clip import EyeDraw
from app.render.gpu_mesh import GpuMesh
from app.render.passes import ObjectDraw, Passes
from app.render.programs import ProgramCache
from app.render.request import (
    COVERAGE,
    DrawRequest,
    DrawStats,
    Rendered,
    RenderOptions,
    object_modes,
)
from app.render.targets import OffscreenTarget
from app.render.uniforms import set_lights, set_material, set_object, set_values
from app.render.variants import (
    ProgramKey,
    Structure,
    fast_normalizations,
    group_lights,
    object_keys,
    uber_uniforms,
)
from app.scene.budget import Estimate, check_budget, default_limit, estimate, image_bytes
from app.scene.contract import Camera, Material, Scene
from app.scene.frame import (
    EyeLight,
    Frame,
    ObjectFrame,
    box_corners,
    framing_camera,
    prepare_frame,
    world_points,
)
from app.scene.object_mesh import object_mesh, scene_notes

# A fitted depth range (Renderer._frame) reaches this share beyond the visible depths.
DEPTH_MARGIN = 1e-4
# What one draw of an object needs: its structure, program key and program.
Draw = tuple[Structure, ProgramKey, moderngl.Program]


def _set_object_uniforms(program: moderngl.Program, s: Structure, of: ObjectFrame,
                         material: Material, lights: list[EyeLight]) -> None:
    set_values(program, uber_uniforms(s))  # absent from specialised programs
    set_object(program, of)
    set_material(program, material, lights)  # with the light x material products


class Renderer:
    """Flat, Gouraud and Phong programs over the same GPU meshes.

    `options` (RenderOptions: the shader kind, the flat path, the memory budget) may be
    replaced between draws. After a draw, `stats` is what it cost, `active_keys` its
    program keys (object order, no repeats) and `lights` its eye-space lights (for a HUD).
    `programs` is the context's shared program cache for `shader_dir`
    (app/render/programs.py), held until `release()`; a viewer compiles its overlays there.
    """

    def __init__(self, ctx: moderngl.Context, shader_dir=None,
                 options: RenderOptions | None = None) -> None:
        self.ctx = ctx
        self.options = options or RenderOptions()
        self.active_keys: list[ProgramKey] = []
        self.lights: list[EyeLight] = []  # the last draw's eye-space lights, in upload order
        self.programs = ProgramCache.shared(ctx, shader_dir)
        self._holding = True
        self._generation = self.programs.generation  # the programs our vertex arrays are for
        self.scene: Scene | None = None
        self.scene_camera: Camera | None = None  # the scene's camera, or its framing (load)
        self.meshes: list[Mesh] = []
        self.notes: list[str] = []  # the last load's (app.scene.object_mesh.scene_notes), for the user
        self.gpu_meshes: list[GpuMesh] = []
        self._borrowed = False  # gpu_meshes are another renderer's (load's `borrow`)
        self.stats = DrawStats()
        self._mesh_bytes = 0
        self._target: OffscreenTarget | None = None
        # objects the float32 pipeline cannot carry this frame (narrow views): app/render/clip.py
        self.eye_draw = EyeDraw(ctx, self.programs)
        self.passes = Passes(ctx, self.programs)  # culling, pre-pass, counts: app/render/passes.py

    @property
    def max_memory(self) -> int | None:
        """Bytes a scene and its images may need: the options', or half of what is free now."""
        return default_limit() if self.options.max_memory is None else self.options.max_memory

    # ------------------------------------------------------------ scene

    def load(self, scene: Scene, borrow: list[GpuMesh] | None = None) -> None:
        """Build the meshes of `scene` (CPU, then GPU at first draw) and its camera. With
        `borrow`, draw those, already built for the scene's objects (another renderer's,
        which keeps them: releasing this one leaves them), and build nothing. Raises
        ShadelabError (memory budget, meshes), SceneError or MeshError; on error the
        previous scene stays loaded."""
        check_budget(estimate(scene), self.max_memory, scene.source)  # before building anything
        if borrow is not None and len(borrow) != len(scene.objects):
            raise ValueError(f"borrow {len(borrow)} meshes for {len(scene.objects)} objects")
        meshes = [g.mesh for g in borrow] if borrow is not None else [
            object_mesh(obj, scene.source, f"object[{i}].mesh") for i, obj in enumerate(scene.objects)]
        self._release_meshes()
        self.scene, self.meshes, self._mesh_bytes = scene, meshes, estimate(scene).meshes
        self.notes = scene_notes(scene, meshes)
        # GpuMesh uploads on first draw, so loading costs no GPU memory until then.
        self.gpu_meshes = list(borrow) if borrow is not None else [
            GpuMesh(self.ctx, m, scene.render.normal_encoding) for m in meshes]
        self._borrowed = borrow is not None
        w, h = scene.render.size
        positions = [m.positions for m in meshes]
        self.scene_camera = scene.camera or framing_camera(
            self.world_points(), w / h, box_corners(scene, positions))

    def world_points(self) -> np.ndarray:
        """Every vertex of the loaded scene in world space."""
        return world_points(self.scene, [m.positions for m in self.meshes])

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds of all objects (finite vertices)."""
        p = self.world_points()
        p = p[np.isfinite(p).all(axis=1)]
        return p.min(axis=0), p.max(axis=0)

    def frame(self, camera: Camera | None, aspect: float) -> Frame:
        """Matrices and eye-space lights for `camera` (None: `scene_camera`) at `aspect`."""
        return prepare_frame(self.scene, camera or self.scene_camera, aspect)

    # ------------------------------------------------------------ drawing

    def draw(self, request: DrawRequest) -> DrawStats:
        """Draw the scene as `request` asks into the bound framebuffer, in the viewport at its
        origin of its size; the caller binds and clears. Returns (and keeps in `stats`) what
        it cost. Raises ValueError for modes that do not fit the scene."""
        size = self._size(request)
        if size[0] < 1 or size[1] < 1:
            raise ValueError(f"viewport must be at least 1x1, got {size[0]}x{size[1]}")
        ctx = self.ctx
        ctx.viewport = (*request.origin, *size)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<="  # equal depths (a tiny near rounds far ones to 1.0) draw in order
        ctx.disable(moderngl.CULL_FACE)
        ctx.provoking_vertex = moderngl.LAST_VERTEX_CONVENTION  # the flat layout's own vertex
        frame = self._frame(request.camera, size)
        modes = object_modes(self._modes(request), len(self.scene.objects))
        draws = self._programs(request, frame, modes)
        drawn = self._draw_objects(draws, frame, request)
        ctx.front_face = "ccw"
        self.stats = self._stats(modes, drawn, request.count_fragments)
        return self.stats

    def keys(self, request: DrawRequest) -> list[ProgramKey]:
        """Per object, the program key a draw of `request` would use now (nothing is drawn
        or compiled): what a caller preparing a draw ahead compiles and uploads for."""
        size = self._size(request)
        frame = self._frame(request.camera, size)
        modes = object_modes(self._modes(request), len(self.scene.objects))
        samples = self.scene.render.samples if request.samples is None else request.samples
        return [key for _, key in self._keys(request, frame, modes, samples > 0)]

    def render(self, request: DrawRequest) -> Rendered | None:
        """Render offscreen as `request` asks and read back colour, plus coverage or the float
        targets if asked (single-sampled, as is a render that counts fragments). With a part
        (k, n), part 0 clears, each part draws its run, the last reads back and the others
        return None: n calls in a row give the whole render. Raises ShadelabError for a size
        or memory the driver or the budget cannot take."""
        size = self._size(request)
        # measurements are single-sampled: a multisampled query counts every covered sample
        single = request.diagnostic or COVERAGE in request.outputs or request.count_fragments
        samples = 0 if single else (self.scene.render.samples if request.samples is None
                                    else request.samples)
        target = self._offscreen(size, samples, floats=request.diagnostic)
        if request.part[0] == 0:
            target.clear(self.scene.render.background)
        else:
            target.fbo.use()
        stats = self.draw(request)
        if request.part[0] != request.part[1] - 1:
            return None
        if request.diagnostic:
            return Rendered(target.read_color(), stats, position=target.read_float(1),
                            normal=target.read_float(2))
        if COVERAGE in request.outputs:  # every program writes alpha 1, the clear 0
            rgba = target.read_rgba()
            return Rendered(rgba[..., :3].copy(), stats, coverage=rgba[..., 3] > 0)
        return Rendered(target.read_color(), stats)

    def _frame(self, camera: Camera | None, size: tuple[int, int]) -> Frame:
        """The frame a draw uses: `frame`'s, with near and far fitted to the visible geometry
        where the view takes the exact CPU path (EyeDraw.depth_range says why)."""
        camera = camera or self.scene_camera
        frame = prepare_frame(self.scene, camera, size[0] / size[1])
        span = self.eye_draw.depth_range(self.gpu_meshes, frame, size)
        if span is None:
            return frame
        k = frame.eye_scale
        near = max(camera.near, span[0] / k * (1 - DEPTH_MARGIN))
        far = min(camera.far, span[1] / k * (1 + DEPTH_MARGIN))
        if not near < far:
            return frame
        return self.frame(replace(camera, near=near, far=far), size[0] / size[1])

    def _size(self, request: DrawRequest) -> tuple[int, int]:
        if self.scene is None:
            raise RuntimeError("Renderer.load(scene) must be called before drawing")
        return tuple(int(v) for v in (request.size or self.scene.render.size))

    def _modes(self, request: DrawRequest):
        return request.modes or self.scene.render.mode

    def _programs(self, request: DrawRequest, frame: Frame, modes: list[str]) -> list[Draw]:
        """Each object's structure, key and program (compiled the first time its key is seen)."""
        if self._generation != self.programs.generation:  # reloaded, maybe by another holder
            for gpu in self.gpu_meshes:
                gpu.forget_all()
            self._generation = self.programs.generation
        pairs = self._keys(request, frame, modes, self._bound_multisampled())
        self.lights = group_lights(frame.lights)  # the order the programs' light loops expect
        self.active_keys = list(dict.fromkeys(key for _, key in pairs))
        return [(s, key, self.programs.get(key.spec)) for s, key in pairs]

    def _keys(self, request: DrawRequest, frame: Frame, modes: list[str], multisampled: bool
              ) -> list[tuple[Structure, ProgramKey]]:
        """Each object's structure and program key in its mode, this frame (`multisampled`:
        into a multisampled target), normalising branch-free what the frame proves in range
        (fast_normalizations)."""
        lights, o = group_lights(frame.lights), self.options
        by_mode = {m: object_keys(self.scene, lights, m, o.shaders, request.diagnostic,
                                  o.flat_path, self._fast(m, frame, multisampled))
                   for m in dict.fromkeys(modes)}
        return [by_mode[m][i] for i, m in enumerate(modes)]

    def _fast(self, mode: str, frame: Frame, multisampled: bool) -> list[frozenset[str]]:
        """Per object, the vectors its `mode` program may normalise branch-free this frame."""
        return [fast_normalizations(mode, self.options.flat_path, frame.view_range, of.normal_floor,
                                    gpu.interpolation_floor if mode == "phong" else 1.0,
                                    multisampled)
                for of, gpu in zip(frame.objects, self.gpu_meshes, strict=True)]

    def _bound_multisampled(self) -> bool:
        """Whether the bound framebuffer has a multisampled attachment (a window's default
        framebuffer lists none, not even an empty tuple: the viewer's windows are single-sampled)."""
        fbo = self.ctx.fbo
        attachments = [*(getattr(fbo, "color_attachments", None) or ()),
                       getattr(fbo, "depth_attachment", None)]
        return any(getattr(a, "samples", 0) > 0 for a in attachments if a is not None)

    def _draw_objects(self, draws: list[Draw], frame: Frame, request: DrawRequest
                      ) -> list[ObjectDraw]:
        """Draw every object (app/render/passes.py: nearest first, culled where proven, a
        depth pre-pass where it pays); each object's draw, in object order."""
        lit: set[int] = set()
        objects = []
        for obj, of, gpu, (s, key, program) in zip(self.scene.objects, frame.objects,
                                                   self.gpu_meshes, draws, strict=True):
            if program.glo not in lit:  # lights are per frame: once per program
                set_lights(program, self.lights)
                lit.add(program.glo)
            uniforms = (s, obj.material, self.lights)
            exact = self.eye_draw.needed(gpu, of)
            objects.append(ObjectDraw(
                gpu, of, key.layout, key.mode == "phong",
                self._shader(gpu, of, frame, (key, program), uniforms, request.part, exact),
                exact=exact))
        o = self.options
        planned = self.passes.plan(objects, frame, o.cull, o.prepass, request.part)
        for o in self.passes.shading(planned, request.part, request.count_fragments):
            o.shade()
        return objects

    def _shader(self, gpu: GpuMesh, of: ObjectFrame, frame: Frame,
                program: tuple[ProgramKey, moderngl.Program], uniforms: tuple,
                part: tuple[int, int], exact: bool) -> Callable[[], None]:
        """What shades one object: its uniforms, its winding, then its faces: its own
        buffers (`part`'s run of them), or where float32 cannot carry this view (`exact`: a
        narrow fov_y, a huge triangle across a small near), float64 eye space clipped on the
        CPU (all of it, in part 0)."""
        s, material, lights = uniforms
        key, prog = program
        k, n = part

        def configure(p: moderngl.Program) -> None:
            set_lights(p, lights)
            _set_object_uniforms(p, s, of, material, lights)

        def shade() -> None:
            _set_object_uniforms(prog, s, of, material, lights)
            self.ctx.front_face = "cw" if of.mirrored else "ccw"
            if not exact:
                gpu.draw(prog, key.layout, (k * gpu.face_count // n,
                                            (k + 1) * gpu.face_count // n))
            elif k == 0:
                self.eye_draw.draw(gpu, of, frame.projection, key, prog, configure)

        return shade

    def _stats(self, modes: list[str], drawn: list[ObjectDraw], counted: bool) -> DrawStats:
        """What the draw cost; fragments and visible samples where they were asked for (a
        draw that measured an object's overdraw for its own use reports none)."""
        fragments = [o.fragments if counted else 0 for o in drawn]
        faces = sum(g.face_count for g in self.gpu_meshes)
        vertices = sum(g.vertex_count for g in self.gpu_meshes)
        sides = 2 if self.scene.render.two_sided else 1
        per = {"flat": "face", "gouraud": "vertex", "phong": "fragment"}
        evaluations = sum({"flat": g.face_count, "gouraud": g.vertex_count * sides, "phong": f}[m]
                          for m, g, f in zip(modes, self.gpu_meshes, fragments, strict=True))
        one = len(set(modes)) == 1
        return DrawStats(mode=modes[0] if one else ",".join(modes), faces=faces, vertices=vertices,
                         fragments=sum(fragments), evaluations=evaluations,
                         per=per[modes[0]] if one else "mixed",
                         visible=sum(o.visible for o in drawn) if counted else 0,
                         culled=sum(o.cull is not None for o in drawn),
                         prepassed=sum(o.prepass for o in drawn))

    # ------------------------------------------------------------ offscreen

    def max_size(self) -> tuple[int, int]:
        """The largest (width, height) this context renders offscreen (renderbuffer and viewport)."""
        info = self.ctx.info
        limit = int(info["GL_MAX_RENDERBUFFER_SIZE"])
        viewport = info["GL_MAX_VIEWPORT_DIMS"]
        return min(limit, int(viewport[0])), min(limit, int(viewport[1]))

    def _offscreen(self, size: tuple[int, int], samples: int, floats: bool) -> OffscreenTarget:
        w, h = (int(v) for v in size)
        max_w, max_h = self.max_size()
        if not (1 <= w <= max_w and 1 <= h <= max_h):
            raise ShadelabError(f"image size {w}x{h} is outside what this OpenGL driver renders "
                                f"(1x1 to {max_w}x{max_h})")
        t = self._target
        if t is None or not t.matches(size, samples, floats):
            need = Estimate(self._mesh_bytes, image_bytes((w, h), samples) * (4 if floats else 1))
            check_budget(need, self.max_memory, f"{self.scene.source} at {w}x{h}")
            if t is not None:
                t.release()
            try:
                t = self._target = OffscreenTarget(self.ctx, size, samples, floats)
            except ShadelabError as exc:  # the driver's limits: say which scene asked
                self._target = None
                raise ShadelabError(f"{self.scene.source}: {exc}") from None
        return t

    # ------------------------------------------------------------ lifetime

    def _release_meshes(self) -> None:
        for gpu in self.gpu_meshes:
            self.passes.forget(gpu)
            if not self._borrowed:
                gpu.release()
        self.gpu_meshes, self._borrowed = [], False

    def release(self) -> None:
        """Release every GL object this renderer allocated."""
        self._release_meshes()
        if self._target is not None:
            self._target.release()
            self._target = None
        if self._holding:  # shared: the last renderer to let go releases the programs
            self._holding = False
            self.programs.let_go()
        # moderngl 5.x Query objects have no release(); the context frees them

