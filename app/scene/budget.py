"""A memory budget: what a scene will need, estimated before anything is built.

A few max-tessellation spheres, or one huge image, would otherwise grow until
the machine runs out of memory. `check_budget` adds up, per object, the
vertices and faces its mesh will have (from the built-in's parameters, from a
glTF's scene graph, or from a mesh file's size) and, per image, the offscreen
target and its readbacks, and refuses in one line, with the estimate and the
limit, what does not fit.

The byte costs are upper bounds measured on the pipeline (float64 positions and
normals on the CPU with their working copies, the interleaved float32 upload,
the index buffer): on llvmpipe GPU buffers live in system memory too.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from app.errors import ShadelabError, StructureError
from app.files import MESH_LIMIT, MIB, read_input
from app.scene.contract import RenderSettings, Scene, SceneObject

if TYPE_CHECKING:
    from pathlib import Path

    from app.geometry.gltf_check import GltfCounts

GIB = 1 << 30
# CPU float64 copies while building + the GPU buffer, per vertex and per face.
VERTEX_BYTES = 200
FACE_BYTES = 200
COMPUTED_NORMALS_FACE_BYTES = 200  # weld + crease split work arrays, when normals are computed
# A mesh file's triangles are bounded by its size: the fewest bytes a face can take in
# each format (binary STL 50; binary PLY 13 + shared vertices; glTF u16 indices + shared
# vertices; OBJ/OFF "f 1 2 3" lines). Computed normals can split each face's corners,
# so as many vertices as faces is assumed.
MESH_FILE_BYTES_PER_FACE = {".stl": 50, ".ply": 15}
# A glTF node instance is flattened into copies of its mesh: transformed positions and
# normals, then concatenated (two float64 copies of each), and its faces twice (int64).
INSTANCE_VERTEX_BYTES = 96
INSTANCE_FACE_BYTES = 48
MIN_BYTES_PER_FACE = 9
# Per pixel of an image: colour + depth per sample, the resolved copy where multisampled,
# and the readback with its flipped copy and the encoder's buffer. Measured by peak RSS
# over the same command at 64x64 (in one process, 1536x1536 then 3072x3072): 25.3 B a
# pixel single-sampled; at 4 samples 28 more.
TARGET_BYTES_PER_SAMPLE = 8
RESOLVED_BYTES_PER_PIXEL = 4
IMAGE_BYTES_PER_PIXEL = 18
# A command that keeps several images (render --mode all) holds each finished one (RGB)
# while the next renders, and Pillow's copy of it when it is encoded; joining them into a
# labelled strip holds, per image, its tile and its share of the strip too, plus Pillow's
# copy of one tile and the readback buffers the allocator still holds from the drawing.
# Measured as above, three single-sampled images: 32.3 B a pixel kept, 44.3 with the strip
# (46.5 with each size in a process of its own, as tests/hostile/test_limits.py measures:
# the extra 20 keeps the bound above that with a margin).
KEPT_BYTES_PER_PIXEL = 4
STRIP_BYTES_PER_PIXEL = 3 + 3
STRIP_EXTRA_BYTES_PER_PIXEL = 4 + 20

_UNITS = {"": 1, "k": 1 << 10, "m": MIB, "g": GIB, "t": 1 << 40}


@dataclass(frozen=True)
class Estimate:
    """Bytes a scene needs, split so a message can say where they go."""

    meshes: int
    images: int

    @property
    def total(self) -> int:
        return self.meshes + self.images


def shape_counts(name: str, params: dict) -> tuple[int, int]:
    """(vertices, faces) of a built-in shape, from its parameters, without building it."""
    from app.geometry.shapes import BUILTIN_PARAMS

    p = {**BUILTIN_PARAMS[name], **params}
    counts = {
        "sphere": lambda: ((p["rings"] + 1) * (p["segments"] + 1), 2 * p["segments"] * p["rings"]),
        "icosphere": lambda: (10 * 4 ** p["subdivisions"] + 2, 20 * 4 ** p["subdivisions"]),
        "cube": lambda: (24, 12),
        "cylinder": lambda: (4 * p["segments"] + 2, 4 * p["segments"]),
        "cone": lambda: (3 * p["segments"] + 1, 2 * p["segments"]),
        "torus": lambda: ((p["segments"] + 1) * (p["rings"] + 1), 2 * p["segments"] * p["rings"]),
        "plane": lambda: ((p["subdivisions"] + 1) ** 2, 2 * p["subdivisions"] ** 2),
    }
    return counts[name]()


def object_bytes(obj: SceneObject) -> int:
    """Upper bound of the memory building and uploading `obj`'s mesh takes."""
    path = obj.mesh_path()
    data = 0
    if path is None:
        vertices, faces = shape_counts(obj.mesh, obj.params)
        computed = obj.normals == "computed"
    elif path.suffix.lower() in (".gltf", ".glb") and (counts := _gltf(path)) is not None:
        # a glTF's size says nothing of its instances: one mesh drawn by 3,000 nodes is
        # 3,000 copies once flattened, and its buffers are files of their own
        vertices, faces = counts.vertices, counts.faces
        data = (counts.data_bytes + vertices * INSTANCE_VERTEX_BYTES
                + faces * INSTANCE_FACE_BYTES)
        computed = obj.normals == "computed" or not counts.normals
    else:
        vertices = faces = _file_faces(path)
        computed = True
    per_face = FACE_BYTES + (COMPUTED_NORMALS_FACE_BYTES if computed else 0)
    return vertices * VERTEX_BYTES + faces * per_face + data


def _file_faces(path: Path) -> int:
    """The most faces a mesh file of this size can hold (each format's smallest face)."""
    try:
        size = os.stat(path).st_size
    except OSError:
        size = 0  # the loader reports the file itself
    if size > MESH_LIMIT:
        size = 0  # the loader refuses it, naming its own limit
    return size // MESH_FILE_BYTES_PER_FACE.get(path.suffix.lower(), MIN_BYTES_PER_FACE) + 1


def _gltf(path: Path) -> GltfCounts | None:
    """The glTF's counts from its scene graph, or None where it cannot be read (the loader
    then says why)."""
    from app.geometry.gltf_check import gltf_counts

    try:
        return gltf_counts(path)
    except (StructureError, ShadelabError):
        return None


def image_bytes(size: tuple[int, int], samples: int, images: int = 1, strip: bool = False) -> int:
    """An offscreen target of `size` with `samples`, and its readback; with `images`, the
    most a command keeping that many at once holds: while the last one renders, or while
    they are joined into a labelled strip (`strip`)."""
    pixels = int(size[0]) * int(size[1])
    target = TARGET_BYTES_PER_SAMPLE * max(1, samples) + (RESOLVED_BYTES_PER_PIXEL if samples
                                                          else 0)
    drawing = target + IMAGE_BYTES_PER_PIXEL + KEPT_BYTES_PER_PIXEL * (images - 1)
    joining = (images * (KEPT_BYTES_PER_PIXEL + STRIP_BYTES_PER_PIXEL)
               + STRIP_EXTRA_BYTES_PER_PIXEL) if strip else 0
    return pixels * max(drawing, joining)


def check_mesh_file(obj: SceneObject, render: RenderSettings, limit: int | None, what: str,
                    images: int = 1, strip: bool = False) -> None:
    """Before a mesh file is parsed on its own (framed as a scene): its estimate and the
    images the command will keep (`render`'s size and samples) must fit, as a scene's must."""
    need = Estimate(object_bytes(obj), image_bytes(render.size, render.samples, images, strip))
    check_budget(need, default_limit() if limit is None else limit, what)


def estimate(scene: Scene, size: tuple[int, int] | None = None, images: int = 1,
             strip: bool = False) -> Estimate:
    """What rendering `scene` at `size` (default: the scene's) needs, keeping `images` at
    once (joined into a strip with `strip`)."""
    meshes = sum(object_bytes(obj) for obj in scene.objects)
    return Estimate(meshes, image_bytes(size or scene.render.size, scene.render.samples, images,
                                        strip))


def check_images(scene: Scene, size: tuple[int, int] | None, limit: int | None,
                 images: int = 1, strip: bool = False) -> None:
    """Before a command renders: `scene` with the `images` it keeps at once must fit."""
    w, h = size or scene.render.size
    kept = f" ({images} images{' and their strip' if strip else ''})" if images > 1 else ""
    check_budget(estimate(scene, (w, h), images, strip),
                 default_limit() if limit is None else limit, f"{scene.source} at {w}x{h}{kept}")


def available_memory() -> int | None:
    """MemAvailable from /proc/meminfo, or physical memory; None if neither is known."""
    try:
        text = read_input("/proc/meminfo", MIB, "meminfo").decode("ascii", "replace")
        match = re.search(r"^MemAvailable:\s+(\d+) kB", text, re.MULTILINE)
        if match:
            return int(match.group(1)) * 1024
    except ShadelabError:
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return None


def default_limit() -> int | None:
    """Half the memory available now: room for the rest of the machine."""
    available = available_memory()
    return None if available is None else available // 2


def parse_memory(text: str) -> int:
    """Bytes from `8G`, `512M`, `1.5g`, `100000` (K, M, G, T are powers of 1024)."""
    match = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([kmgt]?)i?b?\s*", text.lower())
    if not match or float(match.group(1)) <= 0:
        raise ValueError(f"expected a size such as 8G or 512M, got {text!r}")
    return int(float(match.group(1)) * _UNITS[match.group(2)])


def human(n: int) -> str:
    """Bytes as `1.5 GiB`, `12.0 MiB`."""
    return f"{n / GIB:.1f} GiB" if n >= GIB else f"{n / MIB:.1f} MiB"


def check_budget(need: Estimate, limit: int | None, what: str) -> None:
    """Refuse, in one line with the estimate and the limit, what would not fit."""
    if limit is None or need.total <= limit:
        return
    raise ShadelabError(f"{what}: needs about {human(need.total)} (meshes {human(need.meshes)}, "
                        f"images {human(need.images)}), over the {human(limit)} memory limit "
                        f"(--max-memory; default half the available memory)")
