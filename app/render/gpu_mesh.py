"""A mesh on the GPU: one interleaved position+normal buffer and an index buffer.

All three shading modes draw from these same buffers (flat shading computes
the face normal in its geometry shader), so no duplicated flat copy exists.

The buffers are uploaded on first use, not when the mesh is created, and only
once: drawing again (whatever uniforms changed) reuses them. `buffer_writes`
counts every upload so tests can hold that to account. Normals are stored in
the chosen encoding (app/geometry/normal_encoding.py); positions are always float32.
"""

import moderngl
import numpy as np

from app.geometry.mesh import Mesh
from app.geometry.normal_encoding import POSITION_BYTES, encoding, interleave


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
        self._vaos: dict[int, moderngl.VertexArray] = {}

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
        """Bytes of GPU buffer memory held by this mesh (0 until first drawn)."""
        return self._vbo.size + self._ibo.size if self.uploaded else 0

    def buffer_format(self, program: moderngl.Program) -> tuple[str, list[str]]:
        """The vertex buffer's moderngl format and attribute names for `program`.

        An attribute the program does not read is skipped with padding.
        """
        fields = (("in_position", "3f", f"{POSITION_BYTES}x"),
                  ("in_normal", self.normal_format, f"{self.encoding.nbytes}x"))
        fmt = " ".join(used if name in program else skip for name, used, skip in fields)
        return fmt, [name for name, _, _ in fields if name in program]

    def vao(self, program: moderngl.Program) -> moderngl.VertexArray:
        """The vertex array binding these buffers to `program` (built once)."""
        if program.glo not in self._vaos:
            fmt, names = self.buffer_format(program)
            self._vaos[program.glo] = self.ctx.vertex_array(
                program, [(self.vbo, fmt, *names)], index_buffer=self.ibo, index_element_size=4)
        return self._vaos[program.glo]

    def forget(self, program: moderngl.Program) -> None:
        """Drop the vertex array of a program that is being released."""
        vao = self._vaos.pop(program.glo, None)
        if vao is not None:
            vao.release()

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        self._vaos.clear()
        if self._vbo is not None:
            self._vbo.release()
            self._ibo.release()
            self._vbo = self._ibo = None
