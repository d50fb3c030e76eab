"""The viewer's normals overlay (N): a readable subset, not one line per vertex.

Of the vertices (or face centres) facing the eye, at most one per SPACING_PX x SPACING_PX
cell of the view gets a line: the nearest to the eye in that cell (the most likely to be
visible). Each line is LENGTH_PX long on screen where the normal lies in the image plane,
shorter as it turns towards the eye, so it shows direction at any zoom. Vertex normals are
the ones the mesh is shaded with; face normals are flat's, negated under a mirror. The
subset is chosen on the CPU in float64 from the renderer's own Frame, when the view changes.
"""

import moderngl
import numpy as np

from app.geometry.mesh import Mesh
from app.render.attributes import floats, vertex_array
from app.render.renderer import Renderer
from app.render.uniforms import set_uniform
from app.scene.frame import Frame, ObjectFrame
from app.viewer.glstate import GLRegistry
from app.viewer.overlays import DEPTH_BIAS, FACE_NORMAL_COLOR, VERTEX_NORMAL_COLOR, OverlayPrograms

SPACING_PX = 16   # window pixels: one line per cell of this size, at most
LENGTH_PX = 20    # window pixels: a normal in the image plane


def spaced_lines(points: np.ndarray, normals: np.ndarray, projection: np.ndarray,
                 size: tuple[int, int], spacing: float = SPACING_PX,
                 length: float = LENGTH_PX) -> np.ndarray:
    """(2N, 3) eye-space line ends: of eye-space `points` with unit `normals` that face the
    eye and project inside a view of `size` pixels, the nearest of each `spacing`-pixel
    cell, drawn `length` pixels long where the normal is parallel to the image."""
    p, n = np.asarray(points, np.float64), np.asarray(normals, np.float64)
    facing = (p[:, 2] < 0) & (np.einsum("ij,ij->i", n, -p) > 0)
    p, n = p[facing], n[facing]
    clip = np.hstack([p, np.ones((len(p), 1))]) @ projection.T
    xy = clip[:, :2] / clip[:, 3:4]
    px = (xy + 1) / 2 * np.array(size, dtype=np.float64)
    inside = (px >= 0).all(axis=1) & (px < np.array(size)).all(axis=1)
    p, n, px = p[inside], n[inside], px[inside]
    cells = np.floor(px / spacing).astype(np.int64)
    order = np.argsort(p[:, 2])[::-1]  # nearest first: the least negative z
    key = cells[order, 0] * (size[1] // int(spacing) + 2) + cells[order, 1]
    _, first = np.unique(key, return_index=True)
    chosen = order[first]
    # a pixel at depth d spans 2 d / (P[1][1] h) eye units
    per_pixel = 2 * -p[chosen, 2] / (projection[1, 1] * size[1])
    ends = p[chosen] + n[chosen] * (length * per_pixel)[:, None]
    return np.stack([p[chosen], ends], axis=1).reshape(-1, 3)


def vertex_points(mesh: Mesh, of: ObjectFrame) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's vertices and shading normals in eye space (unit normals)."""
    mv, nm = of.model_view, of.normal_matrix
    points = mesh.positions @ mv[:3, :3].T + mv[:3, 3]
    return points, _unit(mesh.normals @ nm.T)


def face_points(mesh: Mesh, of: ObjectFrame) -> tuple[np.ndarray, np.ndarray]:
    """The faces' centres and flat shading's face normals, in eye space."""
    mv = of.model_view
    eye = mesh.positions @ mv[:3, :3].T + mv[:3, 3]
    v0, v1, v2 = (eye[mesh.faces[:, k]] for k in range(3))
    normals = np.cross(v1 - v0, v2 - v0) * (-1.0 if of.mirrored else 1.0)
    return (v0 + v1 + v2) / 3, _unit(normals)


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


class NormalLines:
    """Draws the spaced subset into the current viewport, over the drawn view (depth tested,
    pulled towards the eye like the wireframe); the subset is kept while the view stays."""

    def __init__(self, ctx: moderngl.Context, programs: OverlayPrograms,
                 registry: GLRegistry) -> None:
        self.ctx, self.programs, self.registry = ctx, programs, registry
        self.buffer: moderngl.Buffer | None = None
        self.vao: moderngl.VertexArray | None = None
        self._generation = -1
        self._key: tuple | None = None
        self._lines: dict[str, np.ndarray] = {}
        self.counts: dict[str, int] = {}  # lines drawn per kind, the last draw's (for tests)

    def draw(self, renderer: Renderer, frame: Frame, size: tuple[int, int], which: str,
             scale: float = 1.0) -> None:
        """`which`: "vertex", "face" or "both"; `size` the viewport's pixels; `scale` pixels
        per window unit (HiDPI)."""
        kinds = ("vertex", "face") if which == "both" else (which,)
        self._update(renderer, frame, size, scale)
        program = self.programs["wire"]
        set_uniform(program, "u_mvp", frame.projection)
        set_uniform(program, "u_depth_bias", DEPTH_BIAS)
        self.counts = {}
        for kind in kinds:
            lines = self._lines[kind]
            self.counts[kind] = len(lines) // 2
            if not len(lines):
                continue
            self._ensure(lines.nbytes)
            self.buffer.write(lines.astype("f4").tobytes())
            set_uniform(program, "u_color", VERTEX_NORMAL_COLOR if kind == "vertex"
                        else FACE_NORMAL_COLOR)
            self.vao.render(moderngl.LINES, vertices=len(lines))

    def _update(self, renderer: Renderer, frame: Frame, size: tuple[int, int],
                scale: float) -> None:
        key = (id(renderer.meshes), frame.projection.tobytes(),
               b"".join(o.model_view.tobytes() for o in frame.objects), tuple(size), scale)
        if key == self._key:
            return
        self._key = key
        for kind, gather in (("vertex", vertex_points), ("face", face_points)):
            parts = [spaced_lines(*gather(m, of), frame.projection, size, SPACING_PX * scale,
                                  LENGTH_PX * scale)
                     for m, of in zip(renderer.meshes, frame.objects, strict=True)]
            self._lines[kind] = np.concatenate(parts) if parts else np.zeros((0, 3))

    def _ensure(self, nbytes: int) -> None:
        if self.buffer is None or self.buffer.size < nbytes:
            self.release()
            self.buffer = self.registry.track(self.ctx.buffer(reserve=max(nbytes, 1 << 16)))
        if self.vao is None or self._generation != self.programs.generation:
            self.registry.release(self.vao)
            self.vao = self.registry.track(vertex_array(
                self.ctx, self.programs["wire"], self.buffer, floats("in_position")))
            self._generation = self.programs.generation

    def release(self) -> None:
        self.registry.release(self.vao)
        self.registry.release(self.buffer)
        self.vao = self.buffer = None
        self._generation = -1
