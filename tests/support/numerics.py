"""Shared machinery of the numerical-stability tests (test_numerics, test_property).

- `GlslEquation`: evaluates shaders/lighting.glsl's own functions (shade and the
  guards safe_normalize, attenuation, spot_factor, specular_factor) on exact
  float32 inputs, into a float target, so a NaN or Inf is seen as such.
- `render_float`: draws a loaded Renderer into a framebuffer whose colour target
  is RGBA32F too (the renderer's own is RGBA8, where NaN becomes 0), through
  the public `Renderer.draw`.
- References for each mode from the same Frame: Phong from the float targets,
  Gouraud from CPU vertex colours rasterised by a test-only program, flat per
  face through the face index. `flat_faces` is the flat-mode rule (face normal
  at the centroid, flipped for mirrors and for faces seen from behind), written
  once for the whole suite (tests/oracles/test_render_reference.py uses it too). Gouraud
  triangles, flat faces and Phong pixels whose colour sits on a discontinuity of
  the equation (`unstable`) are left out of the comparison.
"""

from dataclasses import dataclass, replace

import moderngl
import numpy as np

from app.reference.lighting import _unit, shade, to_8bit
from app.render.request import TARGETS, DrawRequest
from app.render.shader_source import load_source
from app.render.uniforms import set_lights, set_material, set_uniform, set_values
from app.resources import shader_dir
from app.scene.frame import EyeLight

TOL = 2          # 8-bit levels
SHARE = 0.995    # of covered pixels within TOL


# ------------------------------------------------------------------ the GLSL equation

_HARNESS_VS = """#version 330 core
in vec2 in_xy;
void main() { gl_Position = vec4(in_xy, 0.0, 1.0); }
"""
_HARNESS_FS_HEAD = "#version 330 core\n"
_HARNESS_FS_MAIN = """
uniform sampler2D u_a;
uniform sampler2D u_b;
uniform int u_fn;
out vec4 f_out;
void main() {
    ivec2 ij = ivec2(gl_FragCoord.xy);
    vec4 a = texelFetch(u_a, ij, 0);
    vec4 b = texelFetch(u_b, ij, 0);
    if (u_fn == 0) f_out = vec4(shade(a.xyz, b.xyz), 1.0);
    else if (u_fn == 1) f_out = vec4(safe_normalize(a.xyz), 1.0);
    else if (u_fn == 2) f_out = vec4(attenuation(a.xyz, b.x), 0.0, 0.0, 1.0);
    else if (u_fn == 3) f_out = vec4(spot_factor(a.x, a.y, a.z), 0.0, 0.0, 1.0);
    else if (u_fn == 5) f_out = vec4(fast_normalize(a.xyz), 1.0);
    else f_out = vec4(specular_factor(a.x, a.y, a.z, a.w), 0.0, 0.0, 1.0);
}
"""
FUNCTIONS = {"shade": 0, "safe_normalize": 1, "attenuation": 2, "spot_factor": 3,
             "specular_factor": 4, "fast_normalize": 5}


def f32(x) -> np.ndarray:
    """x rounded to float32 and back: what a uniform or a vertex attribute holds."""
    with np.errstate(over="ignore"):
        return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


def f32_light(light: EyeLight) -> EyeLight:
    """The light as uploaded (float32), for references that must see the GPU's inputs."""
    return replace(light, position=f32(light.position), direction=f32(light.direction),
                   ambient=f32(light.ambient), diffuse=f32(light.diffuse),
                   specular=f32(light.specular), attenuation=f32(light.attenuation),
                   cutoff=float(f32(light.cutoff)), beam_width=float(f32(light.beam_width)))


def f32_material(m):
    return replace(m, ambient=f32(m.ambient), diffuse=f32(m.diffuse), specular=f32(m.specular),
                   emission=f32(m.emission), shininess=float(f32(m.shininess)))


class GlslEquation:
    """lighting.glsl compiled as the uber program (every term on) in a test-only shader."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        lighting = load_source(shader_dir(), "lighting.glsl", {}).text
        self.program = ctx.program(vertex_shader=_HARNESS_VS,
                                   fragment_shader=_HARNESS_FS_HEAD + lighting + _HARNESS_FS_MAIN)
        self.quad = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], "f4").tobytes())
        self.vao = ctx.vertex_array(self.program, [(self.quad, "2f", "in_xy")])

    def release(self) -> None:
        for obj in (self.vao, self.quad, self.program):
            obj.release()

    def _upload_scene(self, lights: list[EyeLight], material) -> None:
        p = self.program
        set_values(p, {"u_num_lights": len(lights), "u_use_attenuation": True,
                       "u_use_specular": True, "u_two_sided": True})
        set_lights(p, lights)
        set_material(p, material, lights)

    def run(self, fn: str, a, b=None, lights=(), material=None) -> np.ndarray:
        """Evaluate `fn` once per row of a (and b): (K, 4) float32 outputs."""
        a = np.asarray(a, dtype=np.float64).reshape(-1, np.shape(a)[-1])
        k = len(a)
        b = np.zeros((k, 4)) if b is None else np.asarray(b, dtype=np.float64).reshape(k, -1)

        def texture(x):
            x4 = np.zeros((k, 4), np.float32)
            with np.errstate(over="ignore"):
                x4[:, :x.shape[1]] = x
            tex = self.ctx.texture((k, 1), 4, x4.tobytes(), dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            return tex

        ta, tb = texture(a), texture(b)
        rb = self.ctx.renderbuffer((k, 1), 4, dtype="f4")
        fbo = self.ctx.framebuffer([rb])
        try:
            if material is not None:
                self._upload_scene(list(lights), material)
            set_uniform(self.program, "u_fn", FUNCTIONS[fn])
            set_uniform(self.program, "u_a", 0)
            set_uniform(self.program, "u_b", 1)
            ta.use(0)
            tb.use(1)
            fbo.use()
            self.ctx.disable(moderngl.DEPTH_TEST)
            self.ctx.viewport = (0, 0, k, 1)
            self.vao.render(moderngl.TRIANGLES)
            return np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(k, 4).copy()
        finally:
            for obj in (fbo, rb, ta, tb):
                obj.release()


# ------------------------------------------------------------------ the pipeline, in floats


@dataclass
class FloatTargets:
    color: np.ndarray     # (H, W, 3) float32: the colour before 8-bit quantisation
    position: np.ndarray  # (H, W, 4) float32
    normal: np.ndarray    # (H, W, 4) float32
    covered: np.ndarray   # (H, W) bool

    def all_finite(self) -> bool:
        return bool(np.isfinite(self.color).all() and np.isfinite(self.position).all()
                    and np.isfinite(self.normal).all())


def render_float(renderer, mode: str, size: tuple[int, int]) -> FloatTargets:
    """Draw the loaded scene into three RGBA32F targets (colour, position, normal)."""
    ctx = renderer.ctx
    colour = [ctx.renderbuffer(size, 4, dtype="f4") for _ in range(3)]
    depth = ctx.depth_renderbuffer(size)
    fbo = ctx.framebuffer(color_attachments=colour, depth_attachment=depth)
    try:
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        renderer.draw(DrawRequest(mode, size, outputs={TARGETS}))  # position and normal too
        w, h = size
        out = [np.frombuffer(fbo.read(components=4, attachment=i, dtype="f4", alignment=1),
                             np.float32).reshape(h, w, 4)[::-1].copy() for i in range(3)]
    finally:
        fbo.release()
        for obj in (*colour, depth):
            obj.release()
    return FloatTargets(color=out[0][..., :3], position=out[1], normal=out[2],
                        covered=out[1][..., 3] > 0)


_ORACLE_VS = """#version 330 core
uniform mat4 u_mvp;
in vec3 in_position;
in vec3 in_front;
in vec3 in_back;
out vec3 v_front;
out vec3 v_back;
void main() {
    v_front = in_front;
    v_back = in_back;
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
"""
_ORACLE_FS = """#version 330 core
in vec3 v_front;
in vec3 v_back;
out vec4 f_color;
void main() { f_color = vec4(gl_FrontFacing ? v_front : v_back, 1.0); }
"""


def rasterise_vertex_colours(ctx, mesh, of, front, back, size, facing_only: bool = False
                             ) -> tuple[np.ndarray, np.ndarray]:
    """GL's interpolation of CPU-computed vertex colours over the same triangles:
    (H, W, 3) float colours and the covered mask; `facing_only`: only the triangles wound
    to face the eye on screen (GL's own facing)."""
    prog = ctx.program(vertex_shader=_ORACLE_VS, fragment_shader=_ORACLE_FS)
    prog["u_mvp"].write(of.mvp.T.astype("f4").tobytes())
    data = np.hstack([mesh.positions, front, back]).astype("f4")
    vbo, ibo = ctx.buffer(data.tobytes()), ctx.buffer(mesh.faces.astype("u4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 3f 3f", "in_position", "in_front", "in_back")],
                           index_buffer=ibo, index_element_size=4)
    rb, depth = ctx.renderbuffer(size, 4, dtype="f4"), ctx.depth_renderbuffer(size)
    fbo = ctx.framebuffer([rb], depth)
    try:
        fbo.use()
        fbo.clear(0, 0, 0, 0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.front_face = "cw" if of.mirrored else "ccw"
        if facing_only:
            ctx.enable(moderngl.CULL_FACE)
            ctx.cull_face = "back"
        ctx.viewport = (0, 0, *size)
        vao.render()
        ctx.disable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        w, h = size
        img = np.frombuffer(fbo.read(components=4, dtype="f4", alignment=1),
                            np.float32).reshape(h, w, 4)[::-1]
    finally:
        for obj in (vao, vbo, ibo, fbo, rb, depth, prog):
            obj.release()
    return img[..., :3].astype(np.float64), img[..., 3] > 0


# Relative size of the input nudges that find a discontinuity of the equation (see `unstable`):
# above float32's rounding of the GPU's inputs (~6e-8), far below any visible change.
UNSTABLE_EPS = 1e-6


def unstable(p: np.ndarray, n: np.ndarray, lights, material, trials: int = 8) -> np.ndarray:
    """Points whose colour jumps by more than TOL/255 when p and n move by UNSTABLE_EPS.

    The equation is discontinuous in a few places (n = 0 at N·L = 0, where S drops from 1
    to 0; a hard-edged spot, beam_width >= cutoff, at α = cutoff), and a vertex or face
    exactly there (a UV sphere's ring on the terminator of an axis-aligned light) takes
    either value, by the sign of a float32 rounding on the GPU and a float64 one here.
    Gouraud spreads that vertex's colour over its triangles and flat over its face, and
    a face whose normals all lie there (a cube's side under an axis-aligned light) does
    so in Phong too, so none of those pixels can be compared.
    """
    rng = np.random.default_rng(0)
    base = to_8bit(shade(p, n, lights, material)).astype(int)
    scale_p = np.abs(p).max(axis=-1, keepdims=True)
    scale_n = np.abs(n).max(axis=-1, keepdims=True)
    out = np.zeros(p.shape[:-1], bool)
    for _ in range(trials):
        dp = rng.uniform(-1, 1, p.shape) * scale_p * UNSTABLE_EPS
        dn = rng.uniform(-1, 1, n.shape) * scale_n * UNSTABLE_EPS
        moved = to_8bit(shade(p + dp, n + dn, lights, material)).astype(int)
        out |= np.abs(moved - base).max(axis=-1) > TOL
    return out


def phong_reference(t: FloatTargets, frame, material) -> np.ndarray:
    """The reference on the exact (float32) inputs each fragment was shaded with."""
    lights = [f32_light(light) for light in frame.lights]
    return shade(t.position[..., :3].astype(np.float64), t.normal[..., :3].astype(np.float64),
                 lights, f32_material(material))


def _inner(mask: np.ndarray) -> np.ndarray:
    """Pixels of `mask` whose four neighbours are all in it."""
    m = np.pad(mask, 1)
    return mask & m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:]


def _closer(image: np.ndarray | None, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pixels where `image` is nearer `a` than `b` (none without an image)."""
    if image is None:
        return np.zeros(a.shape[:2], bool)
    return np.abs(image - a).max(axis=-1) < np.abs(image - b).max(axis=-1)


def gouraud_reference(renderer, frame, size, obj_index: int = 0,
                      rendered: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Vertex colours lit in float64 on the CPU (normal matrix as the shader's), rasterised by
    GL, and the mask of pixels to compare: covered, in no triangle with an `unstable` vertex.
    `rendered`: the image compared, which picks between the two faces a silhouette pixel
    may show."""
    of, mesh = frame.objects[obj_index], renderer.meshes[obj_index]
    material = f32_material(renderer.scene.objects[obj_index].material)
    p = eye_positions(mesh, of)
    n = mesh.normals @ of.normal_matrix.T
    lights = [f32_light(light) for light in frame.lights]
    front = shade(p, n, lights, material)
    flag = unstable(p, n, lights, material)
    two_sided = renderer.scene.render.two_sided
    back = front
    if two_sided:
        back = shade(p, -n, lights, material)
        flag |= unstable(p, -n, lights, material)
    colours, covered = rasterise_vertex_colours(renderer.ctx, mesh, of, front, back, size)
    facing, _ = rasterise_vertex_colours(renderer.ctx, mesh, of, front, back, size,
                                         facing_only=True)
    # On the silhouette, GL's snapped vertices let a face that faces away cover a pixel
    # centre no face contains (the ray misses): without culling it may win the depth test
    # there, culled the facing one does. Either is the nearest face extrapolated, so a
    # silhouette pixel may show the one the facing triangles give (never an inner one).
    edge = covered & ~_inner(covered)
    colours = np.where((edge & _closer(rendered, facing, colours))[..., None], facing, colours)
    if flag.any():
        f3 = np.repeat(flag[:, None].astype(np.float64), 3, axis=1)
        spread, _ = rasterise_vertex_colours(renderer.ctx, mesh, of, f3, f3, size)
        covered &= ~(spread[..., 0] > 0)
    return colours, covered


def flat_faces(positions_eye: np.ndarray, faces: np.ndarray, mirrored: bool,
               two_sided: bool, model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The flat-mode rule: each face's lighting point and unit normal in eye space.

    A face is lit at its centroid with N = normalize((v1-v0)x(v2-v0)); two triangles that
    split one quad (coplanar, sharing the edge that is the longest of both, in the model's
    own `model` positions) are lit as one face: at the pair's area-weighted centroid, with
    the normalised sum of their cross products. N is negated under a mirroring transform
    (det < 0 reverses the winding); two-sided, a face seen from behind (the eye is at the
    origin) is lit with -N.
    """
    v0, v1, v2 = (positions_eye[faces[:, k]] for k in range(3))
    cross = np.cross(v1 - v0, v2 - v0)
    centroid = (v0 + v1 + v2) / 3
    area = np.linalg.norm(cross, axis=1)
    mate = quad_partners(model, faces)
    paired = np.flatnonzero(mate >= 0)
    centroid, cross = centroid.copy(), cross.copy()
    m = mate[paired]
    centroid[paired] = ((area[paired, None] * ((v0 + v1 + v2) / 3)[paired]
                         + area[m, None] * ((v0 + v1 + v2) / 3)[m])
                        / (area[paired] + area[m])[:, None])
    cross[paired] = np.cross(v1 - v0, v2 - v0)[paired] + np.cross(v1 - v0, v2 - v0)[m]
    n = _unit(cross)
    if mirrored:
        n = -n
    if two_sided:
        n = np.where((np.sum(n * -centroid, axis=1) < 0)[:, None], -n, n)
    return centroid, n


def quad_partners(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Each face's quad partner (-1 for none), by the rule's words, one edge at a time: the
    faces whose strictly longest edge is one edge, exactly two of them, running it in
    opposite directions, with unit normals within 1e-9 of parallel; then, of the faces left,
    two across any such edge that are each other's only coplanar neighbour left."""
    by_edge: dict[tuple, list[tuple[int, tuple]]] = {}
    key_of = {}
    for i, f in enumerate(np.asarray(faces).tolist()):
        corners = [tuple(positions[v] + 0.0) for v in f]
        edges = [(corners[k], corners[(k + 1) % 3]) for k in range(3)]
        lengths = [float(np.sum((np.array(b) - np.array(a)) ** 2)) for a, b in edges]
        k = int(np.argmax(lengths))
        if sorted(lengths)[1] * (1 + 1e-9) >= lengths[k]:
            continue  # no strictly longest edge
        a, b = edges[k]
        key_of[i] = (min(a, b), max(a, b))
        by_edge.setdefault(key_of[i], []).append((i, (a, b)))
    mate = np.full(len(faces), -1)
    normal = np.cross(positions[faces[:, 1]] - positions[faces[:, 0]],
                      positions[faces[:, 2]] - positions[faces[:, 0]])
    normal = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
    for pair in by_edge.values():
        if len(pair) != 2:
            continue
        (i, (a, b)), (j, (c, d)) = pair
        if (a, b) == (d, c) and float(normal[i] @ normal[j]) >= 1 - 1e-9:
            mate[i], mate[j] = j, i
    # then a face left alone pairs with its one coplanar alone neighbour, if it is that one's
    halves: dict[tuple, list[tuple[int, tuple]]] = {}
    for i, f in enumerate(np.asarray(faces).tolist()):
        for k in range(3):
            a, b = tuple(positions[f[k]] + 0.0), tuple(positions[f[(k + 1) % 3]] + 0.0)
            halves.setdefault((min(a, b), max(a, b)), []).append((i, (a, b)))
    near: dict[int, list[int]] = {}
    for pair in halves.values():
        if len(pair) == 2:
            (i, (a, b)), (j, (c, d)) = pair
            if i != j and (a, b) == (d, c) and mate[i] < 0 and mate[j] < 0 \
                    and float(normal[i] @ normal[j]) >= 1 - 1e-9:
                near.setdefault(i, []).append(j)
                near.setdefault(j, []).append(i)
    for i, js in near.items():
        if len(js) == 1 and len(near[js[0]]) == 1:
            mate[i] = js[0]
    return mate


def eye_positions(mesh, of) -> np.ndarray:
    """The mesh's vertices in eye space, in float64."""
    mv = of.model_view
    return mesh.positions @ mv[:3, :3].T + mv[:3, 3]


def flat_reference(renderer, frame, t: FloatTargets, obj_index: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Per-face colour by `flat_faces`, looked up per pixel through the face index, and the
    mask of pixels to compare: covered, on no `unstable` face."""
    of, mesh = frame.objects[obj_index], renderer.meshes[obj_index]
    material = renderer.scene.objects[obj_index].material
    centroid, n = flat_faces(eye_positions(mesh, of), mesh.faces, of.mirrored,
                             renderer.scene.render.two_sided, mesh.positions)
    lights = [f32_light(light) for light in frame.lights]
    material = f32_material(material)
    per_face = shade(centroid, n, lights, material)
    face = np.clip(t.normal[..., 3].astype(np.int64), 0, len(per_face) - 1)
    return per_face[face], t.covered & ~unstable(centroid, n, lights, material)[face]


def reference_for(renderer, mode: str, t: FloatTargets, size) -> tuple[np.ndarray, np.ndarray]:
    """(reference colours (H, W, 3), mask of pixels to compare) for a one-object scene."""
    frame = renderer.frame(None, size[0] / size[1])
    material = renderer.scene.objects[0].material
    if mode == "phong":
        p, n = t.position[..., :3].astype(np.float64), t.normal[..., :3].astype(np.float64)
        lights = [f32_light(light) for light in frame.lights]
        steady = ~unstable(p, n, lights, f32_material(material))
        return phong_reference(t, frame, material), t.covered & steady
    if mode == "flat":
        return flat_reference(renderer, frame, t)
    colours, covered = gouraud_reference(renderer, frame, size, rendered=t.color)
    return colours, covered & t.covered


def agreement(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> tuple[float, int]:
    """Share of masked pixels within TOL 8-bit levels, and the largest difference."""
    if not mask.any():
        return 1.0, 0
    diff = np.abs(to_8bit(image).astype(int) - to_8bit(reference).astype(int)).max(axis=-1)[mask]
    return float(np.mean(diff <= TOL)), int(diff.max())


def black_where_lit(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> int:
    """Covered pixels the GPU left black (as a NaN written to RGBA8 would) where the
    reference is clearly not (some channel >= 3/255)."""
    black = to_8bit(image).max(axis=-1) == 0
    lit = to_8bit(reference).max(axis=-1) >= 3
    return int((black & lit & mask).sum())
