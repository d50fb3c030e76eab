"""The shading renderer: draws a scene in one mode into a given moderngl context.

It never creates a context (the headless module and the viewer do), so the
same drawing code runs in CI and in a window.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import moderngl
import numpy as np

from app.errors import ShadelabError
from app.geometry.mesh import Mesh
from app.render.clip import EyeDraw
from app.render.gpu_mesh import GpuMesh
from app.render.programs import ProgramCache
from app.render.targets import OffscreenTarget
from app.render.uniforms import set_lights, set_material, set_object, set_values
from app.render.variants import (
    FLAT_PATHS,
    SHADER_KINDS,
    ProgramKey,
    Structure,
    fast_normalizations,
    group_lights,
    object_keys,
    uber_uniforms,
)
from app.scene.budget import Estimate, check_budget, default_limit, estimate, image_bytes
from app.scene.contract import MODES, Camera, Material, Scene
from app.scene.frame import EyeLight, Frame, ObjectFrame, frame_camera, prepare_frame
from app.scene.object_mesh import object_mesh, scene_notes


@dataclass
class RenderTargets:
    """One render read back: the image and the float inputs the equation used."""

    color: np.ndarray     # (H, W, 3) uint8, row 0 at the top
    position: np.ndarray  # (H, W, 4) float32 eye-space position, w = 1 where covered
    normal: np.ndarray    # (H, W, 4) float32 unit normal used, w = face index (flat)

    @property
    def covered(self) -> np.ndarray:
        """Pixels some triangle covers."""
        return self.position[..., 3] > 0


@dataclass
class DrawStats:
    """What the last draw cost, in lighting evaluations and geometry."""

    mode: str = ""
    faces: int = 0
    vertices: int = 0
    fragments: int = 0    # samples that passed the depth test (occlusion query)
    evaluations: int = 0  # of the lighting equation, per light loop
    per: str = ""         # what one evaluation is for: face, vertex or fragment


# One shading mode for every object, or one per object in object order (adaptive quality).
Modes = str | Sequence[str]


def _set_object_uniforms(program: moderngl.Program, s: Structure, of: ObjectFrame,
                         material: Material, lights: list[EyeLight]) -> None:
    set_values(program, uber_uniforms(s))  # absent from specialised programs
    set_object(program, of)
    set_material(program, material, lights)  # with the light x material products


class Renderer:
    """Flat, Gouraud and Phong programs over the same GPU meshes.

    `shaders` is "specialised" (a program generated for each scene structure,
    app/render/variants.py) or "uber" (one program per mode, structure in uniforms);
    it may be changed between draws. `active_keys` are the program keys of the
    last draw, in object order without repeats, and `lights` its eye-space
    lights (for a HUD, which then needs no frame of its own). `programs` is the
    context's shared program cache for `shader_dir` (app/render/programs.py), held
    until `release()`; a viewer compiles its overlay programs in it too.
    """

    def __init__(self, ctx: moderngl.Context, shader_dir=None, shaders: str = "specialised",
                 max_memory: int | None = None, flat_path: str = "vertex") -> None:
        if shaders not in SHADER_KINDS:
            raise ValueError(f"unknown shaders {shaders!r}; expected one of {', '.join(SHADER_KINDS)}")
        self.ctx = ctx
        self.shaders = shaders
        if flat_path not in FLAT_PATHS:
            raise ValueError(f"unknown flat path {flat_path!r}; expected one of {', '.join(FLAT_PATHS)}")
        self.flat_path = flat_path  # FLAT_PATHS (app/render/variants.py): where flat lights a face
        self.active_keys: list[ProgramKey] = []
        self.lights: list[EyeLight] = []  # the last draw's eye-space lights, in upload order
        self.programs = ProgramCache.shared(ctx, shader_dir)
        self._holding = True
        self._generation = self.programs.generation  # the programs our vertex arrays are for
        self.scene: Scene | None = None
        self.camera: Camera | None = None
        self.meshes: list[Mesh] = []
        self.notes: list[str] = []  # the last load's (app.scene.object_mesh.scene_notes), for the user
        self.gpu_meshes: list[GpuMesh] = []
        self._borrowed = False  # gpu_meshes are another renderer's (load's `borrow`)
        self.stats = DrawStats()
        # bytes a scene and its image may need (app/scene/budget.py); None: half of what is free
        self.max_memory = default_limit() if max_memory is None else max_memory
        self._mesh_bytes = 0
        self._target: OffscreenTarget | None = None
        # made on the first counted draw: moderngl cannot release a query, so one per
        # Renderer leaked ~100 B a call of the API, which makes a renderer per call
        self._query: moderngl.Query | None = None
        # objects the float32 pipeline cannot carry this frame (narrow views): app/render/clip.py
        self.eye_draw = EyeDraw(ctx, self.programs)

    # ------------------------------------------------------------ scene

    def load(self, scene: Scene, borrow: list[GpuMesh] | None = None) -> None:
        """Build the meshes of `scene` (CPU then GPU) and choose its camera. With `borrow`,
        draw those, already built for the scene's objects (another renderer's, which keeps
        them: releasing this one leaves them), and build nothing."""
        need = estimate(scene)  # before building anything: refuse what cannot fit
        check_budget(need, self.max_memory, scene.source)
        if borrow is not None and len(borrow) != len(scene.objects):
            raise ValueError(f"borrow {len(borrow)} meshes for {len(scene.objects)} objects")
        meshes = [g.mesh for g in borrow] if borrow is not None else [
            object_mesh(obj, scene.source, f"object[{i}].mesh") for i, obj in enumerate(scene.objects)]
        self._release_meshes()
        self.scene, self.meshes, self._mesh_bytes = scene, meshes, need.meshes
        self.notes = scene_notes(scene, meshes)
        # GpuMesh uploads on first draw, so loading costs no GPU memory until then.
        self.gpu_meshes = list(borrow) if borrow is not None else [
            GpuMesh(self.ctx, m, scene.render.normal_encoding) for m in meshes]
        self._borrowed = borrow is not None
        self.camera = scene.camera or self.framing_camera()

    def framing_camera(self) -> Camera:
        """A camera that frames every object of the loaded scene."""
        lo, hi = self.world_bounds()
        return frame_camera(lo, hi)

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds of all objects."""
        frame = prepare_frame(self.scene, self._any_camera(), 1.0)
        corners = []
        for mesh, of in zip(self.meshes, frame.objects, strict=True):
            p = mesh.positions @ of.model[:3, :3].T + of.model[:3, 3]
            corners += [p.min(axis=0), p.max(axis=0)]
        return np.min(corners, axis=0), np.max(corners, axis=0)

    def _any_camera(self) -> Camera:
        return self.camera or Camera(eye=np.array([0.0, 0.0, 1.0]), target=np.zeros(3),
                                     up=np.array([0.0, 1.0, 0.0]))

    def frame(self, aspect: float) -> Frame:
        """Matrices and eye-space lights for the current camera."""
        return prepare_frame(self.scene, self.camera, aspect)

    # ------------------------------------------------------------ drawing

    def draw(self, mode: Modes, width: int, height: int, count_fragments: bool = False,
             origin: tuple[int, int] = (0, 0), diagnostic: bool = False,
             part: tuple[int, int] = (0, 1)) -> DrawStats:
        """Draw the scene into the bound framebuffer, in the viewport at `origin` of this size.

        `mode` is one mode for all objects or a sequence of one per object. The
        caller binds and clears the framebuffer; the aspect ratio is width / height.
        `count_fragments` runs an occlusion query per object (DrawStats.fragments);
        `diagnostic` draws with the programs that also write the position and normal
        targets (attachments 1 and 2, RenderTargets): both cost time, so only callers
        that read them ask. `part` = (k, n) draws the k-th of n equal runs of each object's
        faces (in index order): n such draws into one framebuffer, cleared once, give one
        whole draw's pixels and work, so a caller can spread a heavy frame over units.
        """
        modes = self._object_modes(mode)
        if not 0 <= part[0] < part[1]:
            raise ValueError(f"part must be (k, n) with 0 <= k < n, got {part}")
        if diagnostic and part != (0, 1):  # gl_PrimitiveID restarts in each draw: face indices
            raise ValueError("a diagnostic draw is drawn whole (its face indices count per draw)")
        if width < 1 or height < 1:
            raise ValueError(f"viewport must be at least 1x1, got {width}x{height}")
        ctx = self.ctx
        ctx.viewport = (*origin, width, height)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<="  # equal depths (a tiny near rounds far ones to 1.0) draw in order
        ctx.disable(moderngl.CULL_FACE)
        ctx.provoking_vertex = moderngl.LAST_VERTEX_CONVENTION  # the flat layout's own vertex
        frame = self.frame(width / height)
        lights = group_lights(frame.lights)  # the order the programs' light loops expect
        self.lights = lights
        draws = self._programs_for(modes, lights, diagnostic, frame)
        fragments = self._draw_objects(draws, frame, lights, count_fragments, part)
        ctx.front_face = "ccw"
        self.stats = self._stats(modes, fragments)
        return self.stats

    def compiled(self, mode: Modes, size: tuple[int, int]) -> bool:
        """Whether every program a draw in `mode` at `size` uses is compiled already."""
        return all(self.programs.has(key.spec) for _, key in self._prepared(mode, size, False))

    def compile(self, mode: Modes, size: tuple[int, int]) -> None:
        """Compile (the first time their keys are seen) the programs a draw in `mode` at `size`
        would use, drawing nothing: a caller spreading work over frames pays the GLSL compile
        apart from the driver's first draw of them (`warm_up`)."""
        self._prepared(mode, size, True)

    def _prepared(self, mode: Modes, size: tuple[int, int], compile: bool) -> list[tuple]:
        """A draw's (structure, key) per object at `size`, or with `compile` its (structure,
        key, program), compiling new programs: what `draw` would use, drawing nothing."""
        frame = self.frame(size[0] / size[1])
        lights, modes = group_lights(frame.lights), self._object_modes(mode)
        if compile:
            return self._programs_for(modes, lights, False, frame)
        return self._keys_for(modes, lights, False, frame)

    def _object_modes(self, mode: Modes) -> list[str]:
        """One mode per object, each checked."""
        count = len(self.scene.objects)
        modes = [mode] * count if isinstance(mode, str) else list(mode)
        if len(modes) != count:
            raise ValueError(f"{len(modes)} modes for {count} objects")
        for m in modes:
            if m not in MODES:
                raise ValueError(f"unknown shading mode {m!r}; expected one of {', '.join(MODES)}")
        return modes

    def _programs_for(self, modes: list[str], lights: list[EyeLight], diagnostic: bool,
                      frame: Frame) -> list[tuple[Structure, ProgramKey, moderngl.Program]]:
        """Each object's structure and program in its mode (compiled the first time its key is
        seen), normalising branch-free what this frame proves in range (fast_normalizations)."""
        if self._generation != self.programs.generation:  # reloaded, maybe by another holder
            for gpu in self.gpu_meshes:
                gpu.forget_all()
            self._generation = self.programs.generation
        pairs = self._keys_for(modes, lights, diagnostic, frame)
        self.active_keys = list(dict.fromkeys(key for _, key in pairs))
        return [(s, key, self.programs.get(key.spec)) for s, key in pairs]

    def _keys_for(self, modes: list[str], lights: list[EyeLight], diagnostic: bool,
                  frame: Frame) -> list[tuple[Structure, ProgramKey]]:
        """Each object's structure and program key in its mode, this frame."""
        by_mode = {m: object_keys(self.scene, lights, m, self.shaders, diagnostic, self.flat_path,
                                  self._fast(m, frame)) for m in dict.fromkeys(modes)}
        return [by_mode[m][i] for i, m in enumerate(modes)]

    def _fast(self, mode: str, frame: Frame) -> list[frozenset[str]]:
        """Per object, the vectors its `mode` program may normalise branch-free this frame."""
        multisampled = self.scene.render.samples > 0 or self._bound_multisampled()
        return [fast_normalizations(mode, self.flat_path, frame.view_range, of.normal_floor,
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

    def _draw_objects(self, draws: list[tuple[Structure, ProgramKey, moderngl.Program]],
                      frame: Frame, lights: list[EyeLight], count_fragments: bool,
                      part: tuple[int, int]) -> list[int]:
        """Draw every object; the samples each passed the depth test with (zeros unless counted)."""
        lit: set[int] = set()
        fragments = []
        for obj, of, gpu, (s, key, program) in zip(self.scene.objects, frame.objects,
                                                   self.gpu_meshes, draws, strict=True):
            if program.glo not in lit:  # lights are per frame: once per program
                set_lights(program, lights)
                lit.add(program.glo)
            _set_object_uniforms(program, s, of, obj.material, lights)
            self.ctx.front_face = "cw" if of.mirrored else "ccw"
            if count_fragments:  # per object: a Phong object's evaluations are its fragments
                self._query = self._query or self.ctx.query(samples=True)
                with self._query:
                    self._draw_object(gpu, of, frame, key, program, (s, obj.material, lights),
                                      part)
                fragments.append(self._query.samples)
            else:
                self._draw_object(gpu, of, frame, key, program, (s, obj.material, lights), part)
                fragments.append(0)
        return fragments

    def _draw_object(self, gpu: GpuMesh, of: ObjectFrame, frame: Frame, key: ProgramKey,
                     program: moderngl.Program, uniforms: tuple, part: tuple[int, int]) -> None:
        """The object's own buffers (`part`'s run of its faces), or where float32 cannot carry
        this view (a narrow fov_y, a huge triangle across a small near), float64 eye space
        clipped on the CPU (all of it, in part 0)."""
        if not self.eye_draw.needed(gpu, of):
            k, n = part
            first, last = k * gpu.face_count // n, (k + 1) * gpu.face_count // n
            if last > first:  # every layout's index buffer holds three indices per face
                gpu.vao(program, key.layout).render(moderngl.TRIANGLES, vertices=3 * (last - first),
                                        first=3 * first)
            return
        if part[0] != 0:
            return
        s, material, lights = uniforms

        def configure(p: moderngl.Program) -> None:
            set_lights(p, lights)
            _set_object_uniforms(p, s, of, material, lights)

        self.eye_draw.draw(gpu, of, frame.projection, key, program, configure)

    def _stats(self, modes: list[str], fragments: list[int]) -> DrawStats:
        faces = sum(g.face_count for g in self.gpu_meshes)
        vertices = sum(g.vertex_count for g in self.gpu_meshes)
        sides = 2 if self.scene.render.two_sided else 1
        per = {"flat": "face", "gouraud": "vertex", "phong": "fragment"}
        evaluations = sum({"flat": g.face_count, "gouraud": g.vertex_count * sides, "phong": f}[m]
                          for m, g, f in zip(modes, self.gpu_meshes, fragments, strict=True))
        one = len(set(modes)) == 1
        return DrawStats(mode=modes[0] if one else ",".join(modes), faces=faces, vertices=vertices,
                         fragments=sum(fragments), evaluations=evaluations,
                         per=per[modes[0]] if one else "mixed")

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

    def render(self, mode: Modes | None = None, size: tuple[int, int] | None = None,
               count_fragments: bool = False) -> np.ndarray:
        """Render offscreen and return an (H, W, 3) uint8 image, row 0 at the top (`mode`: as draw's).

        `count_fragments` fills `stats.fragments` (and Phong's evaluations) by occlusion
        queries; without it they are 0 and no query runs.
        """
        mode, size = self._defaults(mode, size)
        target = self._offscreen(size, self.scene.render.samples, floats=False)
        target.clear(self.scene.render.background)
        self.draw(mode, *size, count_fragments=count_fragments)
        return target.read_color()

    def render_covered(self, mode: Modes | None = None, size: tuple[int, int] | None = None,
                       part: tuple[int, int] = (0, 1)) -> tuple[np.ndarray, np.ndarray] | None:
        """Render without multisampling with the drawing programs: the (H, W, 3) uint8 image
        and the (H, W) pixels some triangle covers (every program writes alpha 1, the clear
        0). One 8-bit readback, where `render_targets` reads two float targets too. With
        `part` (draw's), part 0 clears, each draws its run and the last reads (the others
        return None): n calls in a row give the whole render."""
        mode, size = self._defaults(mode, size)
        target = self._offscreen(size, 0, floats=False)
        if part[0] == 0:
            target.clear(self.scene.render.background)
        else:
            target.fbo.use()
        self.draw(mode, *size, part=part)
        if part[0] != part[1] - 1:
            return None
        rgba = target.read_rgba()
        return rgba[..., :3].copy(), rgba[..., 3] > 0

    def upload(self, mode: Modes, size: tuple[int, int]) -> None:
        """Create every buffer a draw in `mode` at `size` reads (compiling its programs if
        new), drawing nothing: the flat layout costs about 25 ms at 65k faces on llvmpipe's
        host, apart from the first draw's compile (`warm_up`)."""
        draws = self._prepared(mode, size, True)
        for gpu, (_, key, _) in zip(self.gpu_meshes, draws, strict=True):
            gpu.upload_for(key.layout)

    def warm_up(self, mode: Modes, size: tuple[int, int]) -> None:
        """Draw one face of each object, at `size`'s aspect into a 1 x 1 target: llvmpipe
        compiles a program's variants at its first draw (10-40 ms), and this pays that
        apart from a heavy frame, at the cost of one face."""
        target = self._offscreen((1, 1), 0, floats=False)
        target.clear(self.scene.render.background)
        faces = max(1, max(g.face_count for g in self.gpu_meshes))
        self.draw(mode, *size, part=(0, faces))
        self.ctx.finish()

    def render_targets(self, mode: Modes | None = None,
                       size: tuple[int, int] | None = None) -> RenderTargets:
        """Render without multisampling with the diagnostic programs and read back colour,
        position and normal; counts fragments too (tests and benchmarks read both)."""
        mode, size = self._defaults(mode, size)
        target = self._offscreen(size, 0, floats=True)
        target.clear(self.scene.render.background)
        self.draw(mode, *size, count_fragments=True, diagnostic=True)
        return RenderTargets(color=target.read_color(), position=target.read_float(1),
                             normal=target.read_float(2))

    def _defaults(self, mode: Modes | None, size: tuple[int, int] | None) -> tuple[Modes, tuple]:
        if self.scene is None:
            raise RuntimeError("Renderer.load(scene) must be called before rendering")
        return mode or self.scene.render.mode, tuple(size or self.scene.render.size)

    # ------------------------------------------------------------ lifetime

    def _release_meshes(self) -> None:
        if not self._borrowed:
            for gpu in self.gpu_meshes:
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

