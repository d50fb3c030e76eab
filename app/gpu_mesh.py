"""A mesh on the GPU: one interleaved position+normal buffer and an index buffer.

All three shading modes draw from these same buffers (flat shading computes
the face normal in its geometry shader), so no duplicated flat copy exists.
"""

import moderngl
import numpy as np

from app.mesh import Mesh


class GpuMesh:
    """Vertex and index buffers of one mesh, and a vertex array per program."""

    def __init__(self, ctx: moderngl.Context, mesh: Mesh) -> None:
        if mesh.normals is None:
            raise ValueError("GpuMesh needs vertex normals (run prepare_mesh first)")
        self.ctx = ctx
        interleaved = np.hstack([mesh.positions, mesh.normals]).astype("f4")
        self.vbo = ctx.buffer(interleaved.tobytes())
        self.ibo = ctx.buffer(np.ascontiguousarray(mesh.faces, dtype="u4").tobytes())
        self.vertex_count = len(mesh.positions)
        self.face_count = len(mesh.faces)
        self._vaos: dict[int, moderngl.VertexArray] = {}

    @property
    def nbytes(self) -> int:
        """Bytes of GPU buffer memory held by this mesh."""
        return self.vbo.size + self.ibo.size

    def vao(self, program: moderngl.Program) -> moderngl.VertexArray:
        """The vertex array binding these buffers to `program` (built once)."""
        if program.glo not in self._vaos:
            # An attribute the program does not read is skipped with padding.
            fmt = " ".join("3f" if name in program else "12x" for name in ("in_position", "in_normal"))
            names = [name for name in ("in_position", "in_normal") if name in program]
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
        self.vbo.release()
        self.ibo.release()
