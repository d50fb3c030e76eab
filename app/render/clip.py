"""Views the float32 pipeline cannot carry (narrow fov_y, huge triangles across the near
plane), drawn exactly from float64 eye-space vertices with CPU clipping.

Where precision is lost: not in the float64 matrices but on the GPU. gl_Position =
u_mvp * in_position sums terms as large as |mvp row| x |model coordinate| in float32;
through a 1e-5° view they are ~1e7 w while the view spans ±w, so vertices land ~0.1
view widths off, and llvmpipe's float32 clipper and triangle setup, cutting triangles
~1e6 view widths across, place a shared edge differently for its two triangles:
cracks, then lost triangles (a cube face from 4 units leaves 192 of 64x64 pixels
uncovered at 1e-5° and 3072 at 1e-7°, EGL and OSMesa alike). A huge triangle cut by a
small `near` meets the same limit through x/w.

Per object and frame, `precise_enough` bounds those terms at the mesh's bounding-box
corners in float64 (the bound is convex, so it holds inside the box): every corner in
front of the near plane with terms under GUARD x w is the common case, and nothing
else runs. Otherwise `EyeDraw` sorts the faces in float64: those wholly outside a
frustum plane are dropped, those whose corners all pass the same test are drawn from
the object's own buffers (an index buffer of just them), and the rest from eye-space
vertices computed in float64 (the GPU then multiplies by the projection alone: no
cancellation), clipped in float64 against the near plane and the guard band |x|, |y|
<= GUARD w. Each new vertex is cut from its edge's two ends in one canonical order,
so triangles sharing an edge get bit-identical vertices; where an eye-space face meets
an ordinary one, their shared corners pass the test, so the two ways of placing them
agree to ~GUARD x 2^-24 of the view.

Attributes stay exact: clipping is linear in clip space, so a new vertex carries its
edge's attributes interpolated at the same parameter, which is what the rasteriser
would do. Phong interpolates eye position and normal; flat sub-triangles carry their
face's centroid and normal (the flat layout's, app/render/gpu_mesh.py); Gouraud's
colours are the vertex stage's own, captured by transform feedback at the mesh's
vertices and interpolated, never relit (shaders/gouraud_eye.vert).
"""

import weakref
from collections.abc import Callable
from dataclasses import replace

import moderngl
import numpy as np

from app.geometry.faces import adjacency
from app.geometry.normal_encoding import decode, encode
from app.render.attributes import Field, floats, vertex_array
from app.render.gpu_mesh import PRIMITIVES, GpuMesh, flat_layout
from app.render.programs import ProgramCache, ProgramSpec, program_spec
from app.render.uniforms import set_object
from app.render.variants import ProgramKey
from app.scene.frame import Frame, ObjectFrame

# Guard band, in half view widths (NDC units): float32 carries a vertex whose x and y
# terms stay under GUARD x w to within ~GUARD x 2^-24 NDC at worst (0.1 px at 4096 px);
# llvmpipe cracked only near 1e6.
GUARD = 1e3

# The fields of each mode's eye-space vertices, in column order: three floats each, and for
# flat the index of the face a vertex belongs to (its layout vertex, which the diagnostic
# target reports as gl_VertexID on the ordinary path).
_COLUMNS = {"phong": floats("in_position", "in_normal"),
            "flat": (*floats("in_position", "in_center", "in_face_normal"), Field("in_face", "1f", 4)),
            "gouraud": floats("in_position", "in_front", "in_back", "in_normal")}
_VARYINGS = ("v_front", "v_back")


def imprecise(points: np.ndarray, mvp: np.ndarray) -> np.ndarray:
    """(n,) model-space points float32 cannot carry through `mvp`: behind the near plane, or
    with clip x or y terms (|m_i0 x| + |m_i1 y| + |m_i2 z| + |m_i3|) over GUARD x w."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    m = mvp
    with np.errstate(all="ignore"):  # an inf or nan fails the test below, as it should
        w = m[3, 0] * x + m[3, 1] * y + m[3, 2] * z + m[3, 3]
        depth = m[2, 0] * x + m[2, 1] * y + m[2, 2] * z + m[2, 3]
        ok = depth + w >= 0
        for i in (0, 1):
            terms = np.abs(m[i, 0] * x) + np.abs(m[i, 1] * y) + np.abs(m[i, 2] * z) + abs(m[i, 3])
            ok &= terms <= GUARD * w
    return ~ok


def precise_enough(mvp: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether every point of the box [lo, hi] passes `imprecise`'s test (the bound is
    convex, so its corners decide): then the ordinary draw is exact enough."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])], dtype=np.float64)
    return not imprecise(corners, mvp).any()


def clip_of(eye: np.ndarray, projection: np.ndarray) -> np.ndarray:
    """(n, 4) clip coordinates of (n, 3+) eye-space rows, column by column, so a row's
    arithmetic is the same whatever else is in the array (bit-identical shared vertices)."""
    x, y, z = eye[:, 0], eye[:, 1], eye[:, 2]
    p = projection
    return np.stack([p[i, 0] * x + p[i, 1] * y + p[i, 2] * z + p[i, 3] for i in range(4)], axis=1)


def distances(clip: np.ndarray, band: float = GUARD) -> np.ndarray:
    """(n, 5) signed distances to the clipping planes (inside >= 0): near, then the band
    |x|, |y| <= band w (the guard band by default)."""
    x, y, z, w = clip.T
    g = band * w
    return np.stack([z + w, g - x, g + x, g - y, g + y], axis=1)


def outcodes(clip: np.ndarray) -> np.ndarray:
    """(n,) uint8: one bit per view-frustum plane the point is outside of."""
    x, y, z, w = clip.T
    code = np.zeros(len(clip), dtype=np.uint8)
    for bit, outside in enumerate((x > w, x < -w, y > w, y < -w, z < -w, z > w)):
        code |= outside.astype(np.uint8) << bit
    return code


def culled(clip: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) faces wholly outside one plane of the view frustum (never visible)."""
    code = outcodes(clip)
    return (code[faces[:, 0]] & code[faces[:, 1]] & code[faces[:, 2]]) != 0


def clip_polygon(rows: np.ndarray, projection: np.ndarray, band: float = GUARD
                 ) -> list[np.ndarray]:
    """Sutherland-Hodgman in float64: the polygon `rows` (eye position, then attributes)
    clipped by the near plane and the band |x|, |y| <= band w (the guard band, or 1: the
    view itself); [] when nothing is left."""
    poly = list(rows)
    for k in range(5):
        inside = distances(clip_of(np.array(poly), projection), band)[:, k] >= 0
        out = []
        for i in range(len(poly)):
            j = (i + 1) % len(poly)
            if inside[i]:
                out.append(poly[i])
            if inside[i] != inside[j]:
                out.append(_cut(poly[i], poly[j], k, projection))
        poly = out
        if len(poly) < 3:
            return []
    return poly


def _cut(a: np.ndarray, b: np.ndarray, plane: int, projection: np.ndarray) -> np.ndarray:
    """Where edge ab crosses `plane`, from its ends in a canonical order (watertight)."""
    if tuple(b[:3]) < tuple(a[:3]):
        a, b = b, a
    da, db = distances(clip_of(np.stack([a, b]), projection))[:, plane]
    t = da / (da - db)
    return a + t * (b - a)


def clip_mesh(rows: np.ndarray, faces: np.ndarray, projection: np.ndarray, per_face: bool
              ) -> tuple[np.ndarray, np.ndarray, int]:
    """The mesh to draw: rows (old then new) and triangles, and how many faces were clipped.

    Faces wholly outside the frustum are dropped, those inside the near plane and guard
    band kept as they are, the rest clipped and fanned. `per_face`: the attributes after
    the position are the face's own, at its last (provoking) vertex (the flat layout).
    """
    clip = clip_of(rows, projection)
    inside = (distances(clip) >= 0).all(axis=1)
    visible = ~culled(clip, faces)
    cut = visible & ~inside[faces].all(axis=1)
    new_rows, new_tris = [], []
    for f in np.flatnonzero(cut):
        corners = rows[faces[f]].copy()
        if per_face:
            corners[:, 3:] = rows[faces[f, 2], 3:]
        poly = clip_polygon(corners, projection)
        base = len(rows) + len(new_rows)
        new_tris += [(base, base + i, base + i + 1) for i in range(1, len(poly) - 1)]
        new_rows += poly
    tris = faces[visible & ~cut].astype(np.int64)
    if new_rows:
        rows = np.vstack([rows, np.array(new_rows)])
        tris = np.vstack([tris, np.array(new_tris, dtype=np.int64)])
    return rows, tris.reshape(-1, 3), int(cut.sum())


def visible_depths(eye: np.ndarray, faces: np.ndarray, projection: np.ndarray
                   ) -> tuple[float, float] | None:
    """The nearest and farthest eye-space distance (-z) of the faces' parts inside the view
    (clipped to the frustum's sides and near plane in float64), or None if none is."""
    clip = clip_of(eye, projection)
    seen = ~culled(clip, faces)
    inside = (distances(clip, 1.0) >= 0).all(axis=1)[faces].all(axis=1)
    depths = list(-eye[faces[seen & inside], 2].ravel())  # wholly in view: their corners
    for f in np.flatnonzero(seen & ~inside):  # across a side of the view: clipped
        depths += [-p[2] for p in clip_polygon(eye[faces[f]], projection, band=1.0)]
    return (min(depths), max(depths)) if depths else None


def depth_step_matters(projection: np.ndarray, size: tuple[int, int], farthest: float) -> bool:
    """Whether a 24-bit depth buffer's step at `farthest` (eye units) reaches a hundredth
    of a pixel's width there: only then can faces a pixel apart tie in depth (a narrow
    view), and fitting the depth range to what is in view is worth its CPU pass."""
    p22, p23 = projection[2, 2], projection[2, 3]
    near, far = p23 / (p22 - 1.0), p23 / (p22 + 1.0)
    step = farthest * farthest * (far - near) / (far * near) / 2 ** 24
    pixel = 2.0 * farthest / projection[1, 1] / size[1]
    return bool(step > 0.01 * pixel)


def eye_frame(of: ObjectFrame, projection: np.ndarray) -> ObjectFrame:
    """The object's matrices for vertices already in eye space (normals too)."""
    return replace(of, model_view=np.eye(4), mvp=projection, normal_matrix=np.eye(3))


class EyeDraw:
    """Draws the faces of an object the float32 pipeline cannot carry (`needed`) from
    float64 eye space; the object's other faces keep its own buffers.

    `draws` counts the objects drawn this way, `eye_faces` the faces that took the eye
    path and `clipped_faces` those cut on the CPU, so tests can hold the common case
    (none moves) to account.
    """

    def __init__(self, ctx: moderngl.Context, programs: ProgramCache) -> None:
        self.ctx = ctx
        self.programs = programs
        self.draws = 0
        self.eye_faces = 0
        self.clipped_faces = 0
        self._flat: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._adjacency: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._normals: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def needed(self, gpu: GpuMesh, of: ObjectFrame) -> bool:
        """Whether this object, this frame, needs the eye-space draw (microseconds)."""
        return not precise_enough(of.mvp, *gpu.bounds)

    def depth_range(self, gpus: list[GpuMesh], frame: Frame, size: tuple[int, int]
                    ) -> tuple[float, float] | None:
        """Where a frame takes the exact path, the eye-space depths its visible geometry spans
        (every object's, clipped to the view in float64), for a projection fitted to them:
        None when no object needs the exact path or nothing is in view.

        A narrow view can be narrower than the depth buffer's step: at near 0.5 and far 20 a
        24-bit depth resolves ~1.4e-6 units at 3.5 units, while a 1e-4 degree view is 6e-6
        units across, so two faces meeting at a silhouette fight over every sample near it.
        Fitted to what is in view, the step shrinks with the depth actually seen.
        """
        if not any(self.needed(gpu, of) for gpu, of in zip(gpus, frame.objects, strict=True)):
            return None
        farthest = max((float(-(_points(_positions(g), of.model_view)[:, 2]).min())
                        for g, of in zip(gpus, frame.objects, strict=True)), default=0.0)
        if not (farthest > 0 and depth_step_matters(frame.projection, size, farthest)):
            return None
        spans = [visible_depths(_points(_positions(gpu), of.model_view), gpu.mesh.faces,
                                frame.projection) for gpu, of in zip(gpus, frame.objects, strict=True)]
        spans = [s for s in spans if s is not None]
        if not spans:
            return None
        return min(s[0] for s in spans), max(s[1] for s in spans)

    def draw(self, gpu: GpuMesh, of: ObjectFrame, projection: np.ndarray, key: ProgramKey,
             program: moderngl.Program, configure: Callable[[moderngl.Program], None]) -> None:
        """Draw `gpu` as `program` (of `key`, uniforms set) would: the faces whose corners
        float32 carries from the object's buffers, the rest from eye space, clipped.
        `configure` sets another program's lights, material and object uniforms alike."""
        points, faces = _positions(gpu), np.asarray(gpu.mesh.faces, dtype=np.int64)
        hidden = culled(_clip_of_model(points, of.mvp), faces)  # float32 might not see it so
        flagged = imprecise(points, of.mvp)[faces].any(axis=1) & ~hidden
        self.draws += 1
        kept = ~(hidden | flagged)
        if kept.any():
            vao, ibo = gpu.subset_vao(program, key.layout, self._layout_faces(gpu, key)[kept])
            vao.render(PRIMITIVES[key.layout][0])
            vao.release()
            ibo.release()
        if flagged.any():
            self._draw_eye(gpu, of, projection, key, np.flatnonzero(flagged), configure)

    def _layout_faces(self, gpu: GpuMesh, key: ProgramKey) -> np.ndarray:
        """The index rows `key`'s program draws the mesh with (the flat layout's, or the faces)."""
        if key.layout == "flat":
            return self._flat_layout(gpu)[1]
        if key.layout == "adjacency":
            if gpu not in self._adjacency:
                self._adjacency[gpu] = adjacency(gpu.mesh.positions, gpu.mesh.faces)
            return self._adjacency[gpu]
        return gpu.mesh.faces

    def _flat_layout(self, gpu: GpuMesh) -> tuple[np.ndarray, np.ndarray]:
        if gpu not in self._flat:  # the same function, so the same layout, as gpu_mesh uploads
            self._flat[gpu] = flat_layout(gpu.mesh.positions, gpu.mesh.faces)
        return self._flat[gpu]

    def _draw_eye(self, gpu: GpuMesh, of: ObjectFrame, projection: np.ndarray, key: ProgramKey,
                  which: np.ndarray, configure: Callable[[moderngl.Program], None]) -> None:
        """Faces `which` from float64 eye-space vertices, clipped on the CPU."""
        mode = key.mode
        rows, faces = self._rows(gpu, of, key, which, configure)
        rows, tris, cut = clip_mesh(rows, faces, projection, per_face=mode == "flat")
        self.eye_faces += len(which)
        self.clipped_faces += cut
        if not len(tris):
            return
        program = self.programs.get(eye_spec(key))
        configure(program)
        set_object(program, eye_frame(of, projection))
        fields = _fields(_COLUMNS[mode], rows.shape[1])
        vbo = self.ctx.buffer(np.ascontiguousarray(rows, dtype="f4").tobytes())
        ibo = self.ctx.buffer(np.ascontiguousarray(tris, dtype="u4").tobytes())
        vao = vertex_array(self.ctx, program, vbo, fields, ibo)
        vao.render(moderngl.TRIANGLES)
        for obj in (vao, vbo, ibo):
            obj.release()

    def _rows(self, gpu: GpuMesh, of: ObjectFrame, key: ProgramKey, which: np.ndarray,
              configure: Callable[[moderngl.Program], None]) -> tuple[np.ndarray, np.ndarray]:
        """Faces `which`'s vertices in eye space with the mode's attributes, and the faces
        as rows of them."""
        mv, nm = of.model_view, of.normal_matrix
        if key.mode == "flat":
            layout, layout_faces = self._flat_layout(gpu)
            used, faces = np.unique(layout_faces[which], return_inverse=True)
            v = layout[used].astype(np.float64)
            return np.hstack([_points(v[:, 0:3], mv), _points(v[:, 3:6], mv),
                              v[:, 6:9] @ nm.T, used[:, None]]), faces.reshape(-1, 3)
        used, faces = np.unique(gpu.mesh.faces[which], return_inverse=True)
        eye = _points(_positions(gpu)[used], mv)
        if gpu not in self._normals:  # what the vertex stage decodes, in float64
            name = gpu.encoding.name
            self._normals[gpu] = decode(encode(gpu.mesh.normals, name), name)
        normals = self._normals[gpu][used] @ nm.T
        if key.mode == "phong":
            return np.hstack([eye, normals]), faces.reshape(-1, 3)
        colours = self._lit_colours(gpu, key, used, configure)
        columns = [eye, colours] + ([_unit(normals)] if key.diagnostic else [])
        return np.hstack(columns), faces.reshape(-1, 3)

    def _lit_colours(self, gpu: GpuMesh, key: ProgramKey, used: np.ndarray,
                     configure: Callable[[moderngl.Program], None]) -> np.ndarray:
        """(len(used), 6) front and back colours gouraud.vert lights those mesh vertices with."""
        program = self.programs.get(feedback_spec(key))
        configure(program)
        ibo = self.ctx.buffer(np.ascontiguousarray(used, dtype="u4").tobytes())
        vao = vertex_array(self.ctx, program, gpu.vbo, gpu.fields, ibo)
        out = self.ctx.buffer(reserve=len(used) * 24)
        vao.transform(out, moderngl.POINTS, vertices=len(used))
        colours = np.frombuffer(out.read(), dtype="f4").reshape(-1, 6).astype(np.float64)
        for obj in (vao, ibo, out):
            obj.release()
        return colours


def eye_spec(key: ProgramKey) -> ProgramSpec:
    """The program drawing `key`'s eye-space vertices: the mode's own program with float32
    normals (Phong) or face vertices (flat), or Gouraud's pass-through of lit colours."""
    if key.mode == "phong":
        return replace(key, normal_encoding="float32").spec
    if key.mode == "flat":  # diagnostic: the face index from in_face, not gl_VertexID
        spec = replace(key, flat_path="vertex").spec
        if not key.diagnostic:
            return spec
        return replace(spec, defines=tuple(sorted((*spec.defines, ("EYE_FACE_INDEX", True)))),
                       name=spec.name + "-eye")
    defines = {"DIAGNOSTIC": True} if key.diagnostic else {}
    return program_spec({"vertex_shader": "gouraud_eye.vert", "fragment_shader": "gouraud.frag"},
                        defines, name="gouraud-eye" + ("-diagnostic" if key.diagnostic else ""),
                        about="gouraud eye-space vertices (app/render/clip.py)", kind="gouraud")


def feedback_spec(key: ProgramKey) -> ProgramSpec:
    """gouraud.vert alone as `key` compiles it, its colours captured by transform feedback."""
    plain = replace(key, diagnostic=False)
    return program_spec({"vertex_shader": "gouraud.vert"}, plain.defines(), varyings=_VARYINGS,
                        name=plain.slug + "-feedback", about=repr(plain) + " feedback",
                        kind="gouraud")


def _fields(columns: tuple[Field, ...], width: int) -> tuple[Field, ...]:
    """The leading `columns` that make up rows of `width` floats."""
    out, used = [], 0
    for f in columns:
        if used >= width:
            break
        out.append(f)
        used += f.nbytes // 4
    return tuple(out)


def _clip_of_model(points: np.ndarray, mvp: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):  # inf or nan: outside no plane, so never dropped
        return clip_of(points, mvp)


def _positions(gpu: GpuMesh) -> np.ndarray:
    """The float32 positions the GPU draws, in float64."""
    return np.asarray(gpu.mesh.positions, dtype=np.float32).astype(np.float64)


def _points(p: np.ndarray, m: np.ndarray) -> np.ndarray:
    return p @ m[:3, :3].T + m[:3, 3]


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(length > 0, v / np.where(length > 0, length, 1.0), 0.0)
