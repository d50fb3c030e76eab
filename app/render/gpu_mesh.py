"""A mesh on the GPU: one interleaved position+normal buffer and an index buffer,
and, built the first time flat shading draws it, the flat layout.

Gouraud, Phong and the geometry-shader flat path draw from the shared buffers.
The flat layout (`flat_layout`) gives each face a vertex of its own (its
provoking vertex, the last: GL's default convention) carrying the face's
centroid and unit normal, computed here once in float64, so the flat vertex
shader evaluates the equation once per face. Faces own mesh vertices where a
matching allows, so the layout has about F vertices, not F + V: it costs
about F x (36 B + 12 B of indices), twice the shared buffers of a closed mesh.

The buffers are uploaded on first use, not when the mesh is created, and only
once: drawing again (whatever uniforms changed) reuses them. `buffer_writes`
counts every upload so tests can hold that to account. Normals are stored in
the chosen encoding (app/geometry/normal_encoding.py); positions are always float32.
"""

import moderngl
import numpy as np

from app.geometry.closed import closed_orientation
from app.geometry.faces import adjacency, lit_faces
from app.geometry.mesh import Mesh
from app.geometry.normal_encoding import POSITION_BYTES, encoding, interleave
from app.geometry.normals import interpolation_floor
from app.render.attributes import Field, binding, floats


class GpuMesh:
    """Vertex and index buffers of one mesh, and a vertex array per program."""

    def __init__(self, ctx: moderngl.Context, mesh: Mesh, normal_encoding: str = "float32") -> None:
        if mesh.normals is None:
            raise ValueError("GpuMesh needs vertex normals (run prepare_mesh first)")
        self.ctx = ctx
        self.mesh = mesh
        self.encoding = encoding(normal_encoding)
        self.vertex_count = len(mesh.positions)
        self.face_count = len(mesh.faces)
        self.buffer_writes = 0  # buffers created or written since construction
        self._vbo: moderngl.Buffer | None = None
        self._ibo: moderngl.Buffer | None = None
        self._vaos: dict[tuple[int, str], moderngl.VertexArray] = {}  # (program, layout)
        self._flat: tuple[moderngl.Buffer, moderngl.Buffer] | None = None
        self._adjacency: moderngl.Buffer | None = None  # flat's geometry path (6 per face)
        self._interpolation_floor: float | None = None
        self._orientation: int | None = None
        self._bounds: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def orientation(self) -> int:
        """Whether the mesh is closed and which way it winds (app.geometry.closed), once."""
        if self._orientation is None:
            self._orientation = closed_orientation(self.mesh.positions, self.mesh.faces)
        return self._orientation

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The object-space box of the float32 positions the GPU draws (float64), once."""
        if self._bounds is None:
            p = np.asarray(self.mesh.positions, dtype=np.float32).astype(np.float64)
            p = p[np.isfinite(p).all(axis=1)]
            self._bounds = (p.min(axis=0), p.max(axis=0)) if len(p) else (np.zeros(3),) * 2
        return self._bounds

    @property
    def interpolation_floor(self) -> float:
        """Least |interpolated normal| over the faces (app.geometry.normals), once per mesh."""
        if self._interpolation_floor is None:
            self._interpolation_floor = interpolation_floor(self.mesh.normals, self.mesh.faces)
        return self._interpolation_floor

    def _upload(self) -> None:
        """Create both buffers the first time they are needed."""
        if self._vbo is not None:
            return
        data = interleave(self.mesh.positions, self.mesh.normals, self.encoding.name)
        self._vbo = self.ctx.buffer(data)
        self._ibo = self.ctx.buffer(np.ascontiguousarray(self.mesh.faces, dtype="u4").tobytes())
        self.buffer_writes += 2

    @property
    def uploaded(self) -> bool:
        """Whether the buffers exist on the GPU yet."""
        return self._vbo is not None

    @property
    def vbo(self) -> moderngl.Buffer:
        """The interleaved vertex buffer (position 3f, then the normal: `normal_format`)."""
        self._upload()
        return self._vbo

    @property
    def ibo(self) -> moderngl.Buffer:
        """The u4 index buffer, three indices per face."""
        self._upload()
        return self._ibo

    @property
    def normal_format(self) -> str:
        """moderngl format of the normal field ("3f" for float32; see app/geometry/normal_encoding.py)."""
        return self.encoding.vertex_format

    @property
    def nbytes(self) -> int:
        """Bytes of the shared buffers (0 until first drawn); the flat layout is `flat_nbytes`."""
        return self._vbo.size + self._ibo.size if self.uploaded else 0

    @property
    def flat_nbytes(self) -> int:
        """Bytes of the flat layout (0 until flat's vertex path first draws this mesh), or of
        the geometry path's adjacency indices."""
        layout = sum(b.size for b in self._flat) if self._flat is not None else 0
        return layout + (self._adjacency.size if self._adjacency is not None else 0)

    def _adjacency_buffer(self) -> moderngl.Buffer:
        """The geometry path's index buffer (app/geometry/faces.py adjacency), on first use."""
        if self._adjacency is None:
            rows = adjacency(self.mesh.positions, self.mesh.faces)
            self._adjacency = self.ctx.buffer(rows.tobytes())
            self.buffer_writes += 1
        return self._adjacency

    def _flat_buffers(self) -> tuple[moderngl.Buffer, moderngl.Buffer]:
        """The flat layout's vertex and index buffers, built on first use."""
        if self._flat is None:
            vertices, indices = flat_layout(self.mesh.positions, self.mesh.faces)
            self._flat = (self.ctx.buffer(vertices.tobytes()), self.ctx.buffer(indices.tobytes()))
            self.buffer_writes += 2
        return self._flat

    @property
    def fields(self) -> tuple[Field, ...]:
        """The shared vertex buffer's fields: position 3f, then the normal (`normal_format`)."""
        return (Field("in_position", "3f", POSITION_BYTES),
                Field("in_normal", self.normal_format, self.encoding.nbytes))

    def vao(self, program: moderngl.Program, layout: str = "shared") -> moderngl.VertexArray:
        """The vertex array binding `layout`'s buffers to `program` (built once): "flat" for
        flat's vertex path (ProgramKey.layout), else "shared"."""
        # Keyed by layout too: one program (the depth pre-pass) draws every layout.
        key = (program.glo, layout)
        if key not in self._vaos:
            content, ibo = self._content(program, layout)
            self._vaos[key] = self.ctx.vertex_array(program, content, index_buffer=ibo,
                                                    index_element_size=4)
        return self._vaos[key]

    def subset_vao(self, program: moderngl.Program, layout: str, indices: np.ndarray
                   ) -> tuple[moderngl.VertexArray, moderngl.Buffer]:
        """A vertex array over the same vertex buffer as `vao(program, layout)` drawing only
        `indices` (rows of that layout's index buffer), and its index buffer: the caller
        releases both."""
        content, _ = self._content(program, layout)
        ibo = self.ctx.buffer(np.ascontiguousarray(indices, dtype="u4").tobytes())
        return self.ctx.vertex_array(program, content, index_buffer=ibo, index_element_size=4), ibo

    def _content(self, program: moderngl.Program, layout: str) -> tuple[list, moderngl.Buffer]:
        """The vertex buffer binding for `program` and `layout`'s index buffer."""
        if layout not in LAYOUTS:
            raise ValueError(f"unknown layout {layout!r}; expected one of {', '.join(LAYOUTS)}")
        if layout == "flat":
            vbo, ibo = self._flat_buffers()
            return binding(program, vbo, FLAT_FIELDS), ibo
        self._upload()
        ibo = self._adjacency_buffer() if layout == "adjacency" else self._ibo
        return binding(program, self._vbo, self.fields), ibo

    def upload_for(self, layout: str) -> None:
        """Create the buffers `layout` draws from, if not yet (the flat layout is built then),
        drawing nothing."""
        if layout == "flat":
            self._flat_buffers()
        else:
            self._upload()
            if layout == "adjacency":
                self._adjacency_buffer()

    def draw(self, program: moderngl.Program, layout: str, faces: tuple[int, int]) -> None:
        """Draw faces [first, last) of `layout` (index order) with `program`."""
        first, last = faces
        if last > first:
            mode, per = PRIMITIVES[layout]
            self.vao(program, layout).render(mode, vertices=per * (last - first), first=per * first)

    def forget(self, program: moderngl.Program) -> None:
        """Drop the vertex arrays (every layout) of a program that is being released."""
        for key in [key for key in self._vaos if key[0] == program.glo]:
            self._vaos.pop(key).release()

    def forget_all(self) -> None:
        """Drop every vertex array (their programs were replaced by a reload)."""
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()

    def release(self) -> None:
        self.forget_all()
        if self._vbo is not None:
            self._vbo.release()
            self._ibo.release()
            self._vbo = self._ibo = None
        if self._flat is not None:
            for buffer in self._flat:
                buffer.release()
            self._flat = None
        if self._adjacency is not None:
            self._adjacency.release()
            self._adjacency = None


# The buffer layouts a program may draw a mesh from (ProgramKey.layout): the shared vertex and
# index buffers, the flat layout (flat's vertex path), the shared vertices with adjacency
# indices (flat's geometry path: a face's quad partner is in reach). Each one's GL primitive
# and indices per face:
LAYOUTS = ("shared", "flat", "adjacency")
PRIMITIVES = {"shared": (moderngl.TRIANGLES, 3), "flat": (moderngl.TRIANGLES, 3),
              "adjacency": (moderngl.TRIANGLES_ADJACENCY, 6)}
FLAT_FIELDS = floats("in_position", "in_center", "in_face_normal")
_MATCHING_PASSES = 3  # rounds of corner proposals; later rounds match only a few more faces


def flat_layout(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 9) float32 vertices (position, face centroid, face unit normal) and (F, 3) u4
    indices of the flat layout, N = F + the referenced vertices no face owns.

    Vertex f is face f's provoking vertex and carries the point and unit normal it is lit
    with (app/geometry/faces.py lit_faces: its centroid and normal, or its quad's; 0 when
    degenerate). Where a face could be given a mesh vertex of its own (a matching of
    faces to corners), that vertex's index is f and neighbouring faces reach its
    position through f too; faces left over copy a corner. So nearly every vertex
    shades one face: F evaluations, not F + V. Each face is rotated to put its own
    corner last (the same winding).
    """
    p = np.asarray(positions, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    n_faces = len(f)
    own = _own_corners(f, len(p))                      # (F,) 0, 1 or 2
    owner = np.full(len(p), -1, dtype=np.int64)        # face owning each vertex, or -1
    matched = own >= 0
    owner[f[matched, own[matched]]] = np.flatnonzero(matched)
    own = np.where(matched, own, 0)                    # the rest copy their first corner
    referenced = np.zeros(len(p), dtype=bool)
    referenced[f.ravel()] = True
    extra = np.flatnonzero(referenced & (owner < 0))   # shared positions no face owns
    index_of = owner.copy()
    index_of[extra] = n_faces + np.arange(len(extra))
    rotation = (np.arange(3)[None, :] + own[:, None] + 1) % 3  # own corner last
    rotated = np.take_along_axis(f, rotation, axis=1)
    out = np.empty((n_faces + len(extra), 9), dtype=np.float32)
    out[:n_faces, 0:3] = p[rotated[:, 2]]
    out[:n_faces, 3:6], out[:n_faces, 6:9] = lit_faces(p, f)  # a quad's two: one point
    out[n_faces:, 0:3] = p[extra]
    out[n_faces:, 3:] = 0.0
    indices = np.column_stack([index_of[rotated[:, 0]], index_of[rotated[:, 1]], np.arange(n_faces)])
    return out, np.ascontiguousarray(indices, dtype="u4")


def _own_corners(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """For each face, a corner (0-2) that no other face gets, or -1: a greedy matching in
    a few vectorised rounds (each unmatched face proposes its next corner; of a free
    vertex's proposers, the one whose claim a scatter kept wins it: no sort)."""
    own = np.full(len(faces), -1, dtype=np.int64)
    claim = np.full(n_vertices, -1, dtype=np.int64)  # the face owning each vertex, or -1
    for _ in range(_MATCHING_PASSES):
        for k in range(3):
            free = np.flatnonzero(own < 0)
            v = faces[free, k]
            ok = claim[v] < 0
            free, v = free[ok], v[ok]
            claim[v] = free                       # duplicates: one write survives per vertex
            won = claim[v] == free
            own[free[won]] = k
    return own
