"""The drawing kit every figure uses: one renderer on one context, at the gallery's size.

Besides the normal renderer it draws the gallery's *demonstration* programs
(shaders/lecture/: deliberately wrong variants that #include the one lighting
equation) and measures what figures quote: errors against the analytic
ray caster and frame times.
"""

import time
from dataclasses import dataclass

import moderngl
import numpy as np

from app.lecture.live import analytic_key
from app.reference.raycast import Reference, raycast
from app.render.programs import program_spec
from app.render.renderer import Renderer
from app.render.request import TARGETS, DrawRequest, DrawStats, Rendered
from app.render.targets import OffscreenTarget
from app.render.uniforms import set_lights, set_material, set_object
from app.render.variants import group_lights, object_keys
from app.scene.contract import DEFAULT_SAMPLES, Scene
from app.viewer.glstate import GLRegistry
from app.viewer.overlays import NORMAL_LENGTH, MeshOverlays, OverlayPrograms

PICTURE_SAMPLES = DEFAULT_SAMPLES  # the pictures' multisampling, whatever a scene file says
TIMED_FRAMES = 9   # median of this many draws after WARM_FRAMES
WARM_FRAMES = 2
# Frame times the page quotes are taken at this size: large enough that the fragments, not
# the per-draw overhead, decide them (at 320x240 on llvmpipe reruns reverse the order).
FRAGMENT_BOUND = (1280, 960)


@dataclass
class Spread:
    """A frame time's median and its spread (quartiles, extremes) over TIMED_FRAMES draws, ms."""

    median: float
    low: float   # first quartile
    high: float  # third quartile
    least: float
    most: float

    def text(self) -> str:
        return f"{self.median:.2f} ms (quartiles {self.low:.2f}–{self.high:.2f}, {TIMED_FRAMES} draws)"


@dataclass
class ImageError:
    """|image − reference| in 8-bit levels (largest channel) over pixels both cover."""

    mean: float
    max: float
    pixels: int

    def text(self) -> str:
        return f"mean {self.mean:.2f}, max {self.max:.0f} levels ({self.pixels} px)"


def erode(mask: np.ndarray, steps: int = 1) -> np.ndarray:
    """Pixels whose 4-neighbours are all in `mask` (silhouette pixels are partly covered)."""
    m = mask.copy()
    for _ in range(steps):
        inner = m.copy()
        inner[1:] &= m[:-1]
        inner[:-1] &= m[1:]
        inner[:, 1:] &= m[:, :-1]
        inner[:, :-1] &= m[:, 1:]
        inner[[0, -1], :] = False
        inner[:, [0, -1]] = False
        m = inner
    return m


def image_error(color: np.ndarray, covered: np.ndarray, ref: Reference) -> ImageError:
    """Error of a render (its colour and coverage) against the ray-cast reference."""
    mask = erode(covered & ref.covered)
    diff = np.abs(color.astype(np.int32) - ref.color.astype(np.int32)).max(axis=-1)[mask]
    if diff.size == 0:
        return ImageError(0.0, 0.0, 0)
    return ImageError(float(diff.mean()), float(diff.max()), int(diff.size))


class Gallery:
    """Renders scenes at `size` = (W, H) on `ctx`, in the normal modes or a demonstration program."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int]) -> None:
        self.ctx, self.size = ctx, tuple(size)
        self.renderer = Renderer(ctx)
        self._target = OffscreenTarget(ctx, self.size, 0, floats=True)
        self._references: dict[str, Reference] = {}

    def render(self, scene: Scene, mode: str) -> np.ndarray:
        """The normal renderer's image of `scene` in `mode`, single-sampled: a measurement (its
        stats count the fragments). `picture` is the anti-aliased image for show."""
        self.renderer.load(scene)
        return self.renderer.render(DrawRequest(mode, self.size, count_fragments=True)).color

    def picture(self, scene: Scene, mode: str) -> np.ndarray:
        """`scene` in `mode` multisampled (PICTURE_SAMPLES), as `shadelab render` draws it: for
        panels only shown, never measured (result.SINGLE_SAMPLED says why)."""
        self.renderer.load(scene)
        return self.renderer.render(DrawRequest(mode, self.size, samples=PICTURE_SAMPLES)).color

    def targets(self, scene: Scene, mode: str) -> Rendered:
        """Colour plus the eye-space position and normal the equation used."""
        self.renderer.load(scene)
        return self.renderer.render(DrawRequest(mode, self.size, outputs={TARGETS},
                                                count_fragments=True))

    @property
    def stats(self) -> DrawStats:
        """What the last normal draw cost (faces, vertices, fragments, evaluations)."""
        return self.renderer.stats

    def reference(self, scene: Scene) -> Reference:
        """The analytic ray-cast image of `scene` (analytic shapes only), kept until `forget`:
        a figure and its live view ask for the same ones."""
        key = analytic_key(scene)
        if key is None or key not in self._references:
            ref = raycast(scene, self.size)
            if key is None:
                return ref
            self._references[key] = ref
        return self._references[key]

    def forget(self) -> None:
        """Drop the kept ray casts (each is a few MB)."""
        self._references.clear()

    def error(self, scene: Scene, mode: str, ref: Reference | None = None) -> ImageError:
        t = self.targets(scene, mode)
        return image_error(t.color, t.covered, ref or self.reference(scene))

    def frame_ms(self, scene: Scene, mode: str) -> float:
        """Median milliseconds of one draw + glFinish (the renderer's programs, this size)."""
        self.renderer.load(scene)
        w, h = self.size
        times = []
        for i in range(WARM_FRAMES + TIMED_FRAMES):
            self._target.clear(scene.render.background)
            start = time.perf_counter()
            self.renderer.draw(DrawRequest(mode, (w, h)))
            self.ctx.finish()
            if i >= WARM_FRAMES:
                times.append(time.perf_counter() - start)
        return float(np.median(times) * 1e3)

    def frame_spread(self, scene: Scene, mode: str, size: tuple[int, int] = FRAGMENT_BOUND) -> Spread:
        """Milliseconds of one draw + glFinish at `size`: median and spread of TIMED_FRAMES."""
        self.renderer.load(scene)
        target = OffscreenTarget(self.ctx, size, 0)
        try:
            times = []
            for i in range(WARM_FRAMES + TIMED_FRAMES):
                target.clear(scene.render.background)
                start = time.perf_counter()
                self.renderer.draw(DrawRequest(mode, size))
                self.ctx.finish()
                if i >= WARM_FRAMES:
                    times.append((time.perf_counter() - start) * 1e3)
        finally:
            target.release()
        q = np.percentile(times, [50, 25, 75, 0, 100])
        return Spread(*(float(v) for v in q))

    def with_normals(self, scene: Scene, mode: str, normals: str = "face") -> np.ndarray:
        """`mode`'s image with the viewer's normal lines ("face", "vertex" or "both") over it."""
        r = self.renderer
        r.load(scene)
        w, h = self.size
        registry = GLRegistry()
        overlays = MeshOverlays(self.ctx, OverlayPrograms(r.programs), registry)
        try:
            self._target.clear(scene.render.background)
            r.draw(DrawRequest(mode, (w, h)))
            lo, hi = r.world_bounds()
            frame = r.frame(None, w / h)
            length = NORMAL_LENGTH * 2.5 * float(np.linalg.norm(hi - lo)) * frame.eye_scale
            overlays.draw(r, frame, wireframe=False, normals=normals, length=length)
            return self._target.read_color()
        finally:
            overlays.release()
            registry.release_all()

    def demonstration(self, scene: Scene, stages: dict[str, str],
                      defines: dict[str, object] | None = None) -> Rendered:
        """Draw `scene` with a demonstration program: the Phong program's lighting
        defines (and `defines`, the demonstration's own switches), but these stage
        files (under shaders/)."""
        r = self.renderer
        r.load(scene)
        w, h = self.size
        self._target.clear(scene.render.background)
        ctx = self.ctx
        ctx.viewport = (0, 0, w, h)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<="
        ctx.disable(moderngl.CULL_FACE)
        frame = r.frame(None, w / h)
        lights = group_lights(frame.lights)
        # diagnostic: the demonstration reads its position target back (the covered pixels)
        keys = object_keys(scene, lights, "phong", diagnostic=True)
        for obj, of, gpu, (_, key) in zip(scene.objects, frame.objects, r.gpu_meshes, keys, strict=True):
            spec = program_spec(stages, {**key.defines(), **(defines or {})}, name=f"lecture-{key.slug}",
                                about=f"lecture demonstration {stages}", kind="lecture")
            program = r.programs.get(spec)
            set_lights(program, lights)
            set_object(program, of)
            set_material(program, obj.material, lights)
            ctx.front_face = "cw" if of.mirrored else "ccw"
            gpu.vao(program, key.layout).render(moderngl.TRIANGLES)
        ctx.front_face = "ccw"
        return Rendered(self._target.read_color(), DrawStats(), position=self._target.read_float(1),
                        normal=self._target.read_float(2))

    def release(self) -> None:
        self._target.release()
        self.renderer.release()
