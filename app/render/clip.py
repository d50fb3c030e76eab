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
else runs. Otherwise `EyeDraw` draws the object from eye-space vertices computed in
float64 (the GPU then multiplies by the projection alone: no cancellation), drops the
triangles wholly outside a frustum plane, and clips those reaching behind the near
plane or past the guard band |x|, |y| <= GUARD w in float64. Each new vertex is cut
from its edge's two ends taken in one canonical order, so triangles sharing an edge
get bit-identical vertices: no cracks.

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

from app.geometry.normal_encoding import decode, encode
from app.render.gpu_mesh import GpuMesh, flat_layout
from app.render.programs import ProgramCache, ProgramSpec, program_spec
from app.render.uniforms import set_object
from app.render.variants import ProgramKey
from app.scene.frame import ObjectFrame

# Guard band, in half view widths (NDC units): float32 carries a vertex whose x and y
# terms stay under GUARD x w to ~GUARD x 2^-24 of the view (0.03 px at 4096 px); the
# rasteriser cracks only near 1e6.
GUARD = 1e3

# Attribute names of each mode's eye-space vertices, three floats each, in column order.
_COLUMNS = {"phong": ("in_position", "in_normal"),
            "flat": ("in_position", "in_center", "in_face_normal"),
            "gouraud": ("in_position", "in_front", "in_back", "in_normal")}
_VARYINGS = ("v_front", "v_back")


def precise_enough(mvp: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether every point of the box [lo, hi] is in front of the near plane and its
    float32 clip x and y terms stay under GUARD x w (the ordinary draw is exact enough)."""
    corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    with np.errstate(all="ignore"):  # an inf or nan bound fails the test below, as it should
        clip = corners @ mvp.T
        terms = np.abs(corners[:, None, :] * mvp[None, :2, :]).sum(axis=2)
        w = clip[:, 3]
        return bool(np.all(clip[:, 2] + w >= 0) and np.all(terms <= GUARD * w[:, None]))


def clip_of(eye: np.ndarray, projection: np.ndarray) -> np.ndarray:
    """(n, 4) clip coordinates of (n, 3+) eye-space rows, column by column, so a row's
    arithmetic is the same whatever else is in the array (bit-identical shared vertices)."""
    x, y, z = eye[:, 0], eye[:, 1], eye[:, 2]
    p = projection
    return np.stack([p[i, 0] * x + p[i, 1] * y + p[i, 2] * z + p[i, 3] for i in range(4)], axis=1)


def distances(clip: np.ndarray) -> np.ndarray:
    """(n, 5) signed distances to the clipping planes (inside >= 0): near, then the guard band."""
    x, y, z, w = clip.T
    g = GUARD * w
    return np.stack([z + w, g - x, g + x, g - y, g + y], axis=1)


def culled(clip: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(F,) faces wholly outside one plane of the view frustum (never visible)."""
    x, y, z, w = clip.T
    outside = np.stack([x > w, x < -w, y > w, y < -w, z < -w, z > w], axis=1)
    return outside[faces].all(axis=1).any(axis=1)


def clip_polygon(rows: np.ndarray, projection: np.ndarray) -> list[np.ndarray]:
    """Sutherland-Hodgman in float64: the polygon `rows` (eye position, then attributes)
    clipped by the near plane and the guard band; [] when nothing is left."""
    poly = list(rows)
    for k in range(5):
        inside = distances(clip_of(np.array(poly), projection))[:, k] >= 0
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


def eye_frame(of: ObjectFrame, projection: np.ndarray) -> ObjectFrame:
    """The object's matrices for vertices already in eye space (normals too)."""
    return replace(of, model_view=np.eye(4), mvp=projection, normal_matrix=np.eye(3))


class EyeDraw:
    """Draws an object the float32 pipeline cannot carry (`needed`) from float64 eye space.

    `draws` counts the objects drawn this way and `clipped_faces` the triangles cut on
    the CPU, so tests can hold the common case (neither moves) to account.
    """

    def __init__(self, ctx: moderngl.Context, programs: ProgramCache) -> None:
        self.ctx = ctx
        self.programs = programs
        self.draws = 0
        self.clipped_faces = 0
        self._bounds: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._flat: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._normals: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def needed(self, gpu: GpuMesh, of: ObjectFrame) -> bool:
        """Whether this object, this frame, needs the eye-space draw (microseconds)."""
        if gpu not in self._bounds:  # the float32 positions the GPU draws
            p = np.asarray(gpu.mesh.positions, dtype=np.float32).astype(np.float64)
            self._bounds[gpu] = (p.min(axis=0), p.max(axis=0)) if len(p) else (np.zeros(3),) * 2
        return not precise_enough(of.mvp, *self._bounds[gpu])

    def draw(self, gpu: GpuMesh, of: ObjectFrame, projection: np.ndarray, key: ProgramKey,
             configure: Callable[[moderngl.Program], None]) -> None:
        """Draw `gpu` as `key` would, `configure` setting a program's lights, material and
        object uniforms as for the ordinary draw."""
        mode = key.mode
        rows, faces = self._rows(gpu, of, key, configure)
        rows, tris, cut = clip_mesh(rows, faces, projection, per_face=mode == "flat")
        self.draws += 1
        self.clipped_faces += cut
        if not len(tris):
            return
        program = self.programs.get(eye_spec(key))
        configure(program)
        set_object(program, eye_frame(of, projection))
        names = _COLUMNS[mode][:rows.shape[1] // 3]
        fmt = " ".join("3f" if name in program else "12x" for name in names)
        vbo = self.ctx.buffer(np.ascontiguousarray(rows, dtype="f4").tobytes())
        ibo = self.ctx.buffer(np.ascontiguousarray(tris, dtype="u4").tobytes())
        vao = self.ctx.vertex_array(program, [(vbo, fmt, *[n for n in names if n in program])],
                                    index_buffer=ibo, index_element_size=4)
        vao.render(moderngl.TRIANGLES)
        for obj in (vao, vbo, ibo):
            obj.release()

    def _rows(self, gpu: GpuMesh, of: ObjectFrame, key: ProgramKey,
              configure: Callable[[moderngl.Program], None]) -> tuple[np.ndarray, np.ndarray]:
        """The mesh's vertices in eye space with the mode's attributes, and its faces."""
        mesh, mv, nm = gpu.mesh, of.model_view, of.normal_matrix
        if key.mode == "flat":
            if gpu not in self._flat:
                self._flat[gpu] = flat_layout(mesh.positions, mesh.faces)
            layout, faces = self._flat[gpu]
            v = layout.astype(np.float64)
            return np.hstack([_points(v[:, 0:3], mv), _points(v[:, 3:6], mv),
                              v[:, 6:9] @ nm.T]), faces.astype(np.int64)
        eye = _points(np.asarray(mesh.positions, dtype=np.float32).astype(np.float64), mv)
        if gpu not in self._normals:  # what the vertex stage decodes, in float64
            self._normals[gpu] = decode(encode(mesh.normals, gpu.encoding.name), gpu.encoding.name)
        normals = self._normals[gpu] @ nm.T
        faces = np.asarray(mesh.faces, dtype=np.int64)
        if key.mode == "phong":
            return np.hstack([eye, normals]), faces
        colours = self._lit_colours(gpu, key, configure)
        columns = [eye, colours] + ([_unit(normals)] if key.diagnostic else [])
        return np.hstack(columns), faces

    def _lit_colours(self, gpu: GpuMesh, key: ProgramKey,
                     configure: Callable[[moderngl.Program], None]) -> np.ndarray:
        """(V, 6) front and back colours gouraud.vert lights each mesh vertex with."""
        program = self.programs.get(feedback_spec(key))
        configure(program)
        fmt, names = gpu.buffer_format(program)
        vao = self.ctx.vertex_array(program, [(gpu.vbo, fmt, *names)])
        out = self.ctx.buffer(reserve=gpu.vertex_count * 24)
        vao.transform(out, moderngl.POINTS, vertices=gpu.vertex_count)
        colours = np.frombuffer(out.read(), dtype="f4").reshape(-1, 6).astype(np.float64)
        vao.release()
        out.release()
        return colours


def eye_spec(key: ProgramKey) -> ProgramSpec:
    """The program drawing `key`'s eye-space vertices: the mode's own program with float32
    normals (Phong) or face vertices (flat), or Gouraud's pass-through of lit colours."""
    if key.mode == "phong":
        return replace(key, normal_encoding="float32").spec
    if key.mode == "flat":
        return replace(key, flat_path="vertex").spec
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


def _points(p: np.ndarray, m: np.ndarray) -> np.ndarray:
    return p @ m[:3, :3].T + m[:3, 3]


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(length > 0, v / np.where(length > 0, length, 1.0), 0.0)
