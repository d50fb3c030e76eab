"""Reading mesh files (OBJ, PLY, STL, OFF, glTF/GLB) through trimesh, without its processing.

Files are loaded with ``process=False`` so vertex order and the file's own
normals survive.  trimesh is never asked for normals it would have to compute
(``vertex_normals`` computes them on demand, slowly without scipy): file
normals are taken only from trimesh's cache, where its loaders put what the
file provided (OBJ ``vn``, PLY ``nx ny nz``, glTF ``NORMAL``).  STL holds face
normals only, so STL meshes come back without vertex normals (triangle soup,
welded later by :func:`app.geometry.mesh.prepare_mesh`).
"""

from __future__ import annotations

import contextlib
import io
import os
import threading
import warnings
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import trimesh

from app.errors import MeshError, ShadelabError, StructureError
from app.files import MESH_LIMIT, SCENE_LIMIT, open_input, read_input
from app.geometry.mesh import Mesh, check_coordinates, duplicate_and_degenerate, usable_faces
from app.geometry.mesh_check import check_material_library, check_structure

SUPPORTED_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".gltf", ".glb")
_TEXT_FORMATS = ("obj", "off")
# What a file may refer to: an OBJ's material library (text, small), a glTF's buffers.
MATERIAL_LIMIT = SCENE_LIMIT
# Images a file names are never read: shadelab draws no texture (it says it ignores them).
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tga", ".gif", ".tif", ".tiff", ".webp",
                   ".ktx", ".ktx2", ".dds", ".exr", ".hdr")


def load_mesh_file(path: Path) -> Mesh:
    """The file's Mesh, parsed once per file version: framing a mesh-as-scene, rendering it
    and building its levels of detail each ask for it. Its `notes` travel with it, so
    whoever loads it says them (once per load: app.errors.print_notes).

    The cache holds a few recent files, keyed by the resolved path and the file's identity
    and version (device, inode, size, mtime), so an edited file is read again and one file
    named two ways (`bunny.ply`, then the scene's absolute path) is parsed once, its notes
    worded once; each caller gets its own copy of the arrays.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError:
        st = None  # _read_mesh_file says what is wrong with it
    if st is None:
        mesh = _read_mesh_file(path)
    else:
        key = (os.path.realpath(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
        with _CACHE_LOCK:
            mesh = _CACHE.pop(key, None)
        if mesh is None:
            mesh = _read_mesh_file(path)
        with _CACHE_LOCK:
            _CACHE[key] = mesh  # the most recent last
            while len(_CACHE) > _CACHE_SIZE:
                _CACHE.popitem(last=False)
    return replace(mesh, positions=mesh.positions.copy(), faces=mesh.faces.copy(),
                   normals=None if mesh.normals is None else mesh.normals.copy())


_CACHE_SIZE = 4
_CACHE: OrderedDict[tuple, Mesh] = OrderedDict()
_CACHE_LOCK = threading.Lock()  # the API loads from any thread


def _read_mesh_file(path: Path) -> Mesh:
    """Load the triangles of a mesh file as one Mesh (glTF scenes are flattened).

    Raises MeshError(str(path), one-line message) for a missing file, an
    unknown extension, unreadable content, no triangles (empty file, point
    cloud, lines) or no triangle with finite vertex positions.  Faces that
    touch a non-finite position are kept here and dropped by prepare_mesh.
    """
    path = Path(path)
    source = str(path)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise MeshError(source, f"unsupported mesh format {suffix or '(no extension)'!r} "
                                f"(supported: {', '.join(SUPPORTED_SUFFIXES)})")
    try:
        data = read_input(path, MESH_LIMIT, "mesh file")
    except ShadelabError as exc:
        raise MeshError(source, str(exc).removeprefix(f"{source}: ")) from None
    if not data:
        raise MeshError(source, "file is empty")
    try:
        check_structure(path, data, suffix)
    except StructureError as exc:
        raise MeshError(source, str(exc)) from None
    resolver = ReferenceResolver(path)
    try:
        # trimesh's own arithmetic on a file's infinities warns; what it yields is checked
        # below (a node's transform, the coordinates), so the user sees one line instead
        with np.errstate(over="ignore", invalid="ignore"), _quiet_images():
            scene = _load_scene(data, suffix[1:], resolver)
            resolver.raise_refused(source)
            positions, faces, normals = _flatten(scene)
        unused = unused_content(scene, suffix, resolver.textures)
    except MeshError as exc:  # raised by _flatten, which does not know the path
        raise MeshError(source, exc.message) from None
    except Exception as exc:  # trimesh raises many types (ValueError, IndexError, KeyError...)
        resolver.raise_refused(source)
        raise MeshError(source, f"cannot read {suffix[1:].upper()} file: {_describe(exc)}") from exc
    _check(source, positions, faces)
    faces, notes = _drop_repeats(source, positions, faces)
    return Mesh(positions, faces, normals, path.stem, unused, notes)


class ReferenceResolver(trimesh.resolvers.FilePathResolver):
    """trimesh's resolver for what a mesh file names (an OBJ's .mtl, a glTF's buffers),
    reading only through app.files: regular files, size-limited, opened non-blocking, so
    a FIFO or a 3 GiB sparse file named as a material library neither hangs nor floods
    memory. Images are never read (shadelab draws no texture): their names are kept in
    `textures` for the note. trimesh catches every exception its resolver raises, so a
    refusal is kept in `refused` and raised after the load (`raise_refused`)."""

    def __init__(self, path: Path) -> None:
        super().__init__(str(path))
        self.textures: list[str] = []
        self.refused: list[str] = []

    def get(self, name: str) -> bytes:
        if Path(name.strip()).suffix.lower() in _IMAGE_SUFFIXES:
            self.textures.append(name)
            raise FileNotFoundError(name)
        for candidate in dict.fromkeys((name.strip(), name.strip().lstrip("/"),
                                        os.path.split(name)[-1])):
            try:
                path = self.absolute(candidate)
            except ValueError:
                continue
            if os.path.lexists(path):
                return self._read(name, path)
        self.absolute(name)  # a name outside the folder raises trimesh's own message
        raise FileNotFoundError(name)

    def _read(self, name: str, path: Path) -> bytes:
        is_material = path.suffix.lower() == ".mtl"
        limit, what = (MATERIAL_LIMIT, "material library") if is_material else (MESH_LIMIT, "mesh file")
        try:
            if not is_material and _is_image(path, limit, what):  # a texture named without
                self.textures.append(name)                       # its suffix: not read either
                raise FileNotFoundError(name)
            data = read_input(path, limit, what)
            if is_material:
                check_material_library(data)
            return data
        except (ShadelabError, StructureError) as exc:
            self.refused.append(f"refers to {name}: {str(exc).removeprefix(f'{path}: ')}")
            raise

    def raise_refused(self, source: str) -> None:
        if self.refused:
            raise MeshError(source, self.refused[0])


# The first bytes of the image formats trimesh would hand to Pillow (which warns about, or
# refuses, a 12000x12000 one as a decompression bomb).
_IMAGE_MAGIC = (b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"GIF87a", b"GIF89a", b"II*\0", b"MM\0*",
                b"DDS ", b"\xabKTX", b"\x76\x2f\x31\x01", b"#?RADIANCE", b"#?RGBE")


def _is_image(path: Path, limit: int, what: str) -> bool:
    with open_input(path, limit, what) as (f, _):
        head = f.read(16)
    return head.startswith(_IMAGE_MAGIC) or (head[:4] == b"RIFF" and head[8:12] == b"WEBP")


def unused_content(scene: trimesh.Scene, suffix: str, textures: list[str] = ()) -> tuple[str, ...]:
    """What the file carries that shadelab ignores, in a fixed order: textures (loaded, or
    named and not read), materials, colours (shading uses the scene's material), and STL's
    per-face normals."""
    found = {"texture", "material"} if textures else set()
    for geometry in scene.geometry.values():
        visual = getattr(geometry, "visual", None)
        material = getattr(visual, "material", None)
        if material is not None:
            found.add("material")
            if any(getattr(material, a, None) is not None for a in ("image", "baseColorTexture")):
                found.add("texture")
        if getattr(visual, "kind", None) in ("vertex", "face"):
            found.add("colours")
    if suffix == ".stl":  # the format holds face normals only
        found.add("per-face normals")
    return tuple(k for k in ("texture", "material", "colours", "per-face normals") if k in found)


def _drop_repeats(source: str, positions: np.ndarray, faces: np.ndarray
                  ) -> tuple[np.ndarray, tuple[str, ...]]:
    """The faces less duplicates and degenerate ones, and a one-line note saying how many."""
    keep, duplicates, degenerate = duplicate_and_degenerate(positions, faces)
    if not (duplicates or degenerate):
        return faces, ()
    counts = [f"{n} {what}" for n, what in ((duplicates, "duplicated"),
                                            (degenerate, "degenerate")) if n]
    return faces[keep], (f"{source}: dropped {' and '.join(counts)} faces of {len(faces)} "
                         "(each surface is drawn once)",)


@contextlib.contextmanager
def _quiet_images() -> Iterator[None]:
    """Pillow's warning for a huge image a glTF embeds: trimesh opens it (lazily: the pixels
    are never decoded, shadelab draws no texture), and the note says the texture is ignored."""
    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        yield


def _load_scene(data: bytes, file_type: str, resolver: trimesh.resolvers.Resolver) -> trimesh.Scene:
    """trimesh.load_scene from bytes already read, without processing.

    Text formats that are not UTF-8 are read as Latin-1: trimesh guesses the
    encoding of non-UTF-8 text with the optional package charset_normalizer,
    which is not a dependency, so an OBJ with one accented comment would fail.
    Latin-1 decodes any bytes, and the keywords and numbers of OBJ/OFF are
    ASCII, so re-encoding as UTF-8 loses nothing that matters.  The resolver
    finds what the file refers to (.mtl files, glTF buffers) beside it.
    """
    if file_type in _TEXT_FORMATS:
        try:
            data.decode("utf-8")
        except UnicodeDecodeError:
            data = data.decode("latin-1").encode("utf-8")
    return trimesh.load_scene(io.BytesIO(data), file_type=file_type, resolver=resolver,
                              process=False)


def file_vertex_normals(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """The vertex normals the file provided, or None; never computes any.

    trimesh's loaders store file normals in ``mesh._cache['vertex_normals']``
    (the cache only, not ``vertex_attributes``).  ``Cache.__getitem__`` returns
    None for a missing key instead of computing it, unlike the property.
    """
    cache = getattr(mesh, "_cache", None)
    try:
        stored = cache["vertex_normals"] if cache is not None else None
    except Exception:  # a private API: if it changes, treat the file as having none
        return None
    if stored is None:
        return None
    stored = np.asarray(stored, dtype=np.float64)
    return stored.copy() if stored.shape == mesh.vertices.shape else None


def _flatten(scene: trimesh.Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Concatenate every triangle mesh instance in the scene, with its node transform.

    Done here rather than with ``Scene.to_geometry()`` so that normals are
    transformed by the inverse transpose explicitly and nothing is computed.
    Parts without file normals get zero normals, which prepare_mesh replaces
    with computed ones; if no part has normals the result has none.
    """
    parts = []
    kinds = set()
    world = _world_transforms(scene.graph)
    for node in scene.graph.nodes_geometry:
        transform, geometry_name = world[node] if node in world else scene.graph[node]
        geometry = scene.geometry[geometry_name]
        kinds.add(type(geometry).__name__)
        if isinstance(geometry, trimesh.Trimesh) and len(geometry.faces):
            transform = np.asarray(transform, dtype=np.float64)
            if not np.isfinite(transform).all():  # NaN or infinity in it or its parents'
                raise MeshError("", f"node {node!r}: its transform (with its parents') is not "
                                    "finite (NaN or infinity)")
            parts.append(_transformed(geometry, transform))
    if not parts:
        found = ", ".join(sorted(_KIND_WORDS.get(k, k) for k in kinds)) if kinds else "nothing"
        raise MeshError("", f"contains no triangles (found: {found})")
    offsets = np.cumsum([0] + [len(p) for p, _, _ in parts[:-1]])
    positions = np.concatenate([p for p, _, _ in parts])
    faces = np.concatenate([f + o for (_, f, _), o in zip(parts, offsets, strict=True)])
    if all(n is None for _, _, n in parts):
        return positions, faces, None
    normals = np.concatenate([np.zeros_like(p) if n is None else n for p, _, n in parts])
    return positions, faces, normals


def _world_transforms(graph: trimesh.scene.transforms.SceneGraph) -> dict:
    """Each node's (transform from the base frame, geometry name), in one walk from the root:
    trimesh's `graph[node]` finds each node's path again, its time growing with the square
    of a chain's depth (a 2,000-node glTF chain took 75 s). The product is left to right
    along the path and rigid transforms are repaired at the end, as trimesh does."""
    from trimesh.transformations import fix_rigid

    forest, found = graph.transforms, {}
    children, edges = forest.children, forest.edge_data
    todo = [(graph.base_frame, np.eye(4))]
    while todo:
        node, above = todo.pop()
        for child in children.get(node, ()):
            matrix = edges[(node, child)].get("matrix")
            here = above if matrix is None else above @ np.asarray(matrix, dtype=np.float64)
            geometry = forest.node_data[child].get("geometry")
            if geometry is not None:
                rigid = graph.repair_rigid
                found[child] = (here if rigid is None else fix_rigid(here, rigid), geometry)
            todo.append((child, here))
    return found


# trimesh's class names, as a user would say them.
_KIND_WORDS = {"Trimesh": "a mesh without faces", "PointCloud": "points only",
               "Path3D": "lines only", "Path2D": "2D lines only"}


_EYE = np.eye(4)
_EYE_TOLERANCE = 1e-8 + 1e-5 * _EYE


def _transformed(
    geometry: trimesh.Trimesh, transform: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    positions = np.asarray(geometry.vertices, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] != 3:  # an OBJ's `v x y` lines
        width = positions.shape[1] if positions.ndim == 2 else 0
        raise MeshError("", f"its vertices have {width} coordinates, not 3 (x y z)")
    faces = np.asarray(geometry.faces, dtype=np.int64)
    normals = file_vertex_normals(geometry)
    if (np.abs(transform - _EYE) <= _EYE_TOLERANCE).all():  # np.allclose's test, a tenth the time
        return positions.copy(), faces.copy(), normals
    linear, offset = transform[:3, :3], transform[:3, 3]
    with np.errstate(over="ignore", invalid="ignore"):  # beyond float64: check_coordinates says
        positions = positions @ linear.T + offset
    if normals is not None:
        # normals take the inverse transpose (pinv: a singular node must not raise);
        # prepare_mesh renormalises them and replaces any that became zero
        normals = normals @ np.linalg.pinv(linear)
    if np.linalg.det(linear) < 0:  # a mirroring node would turn the faces inside out
        faces = faces[:, [0, 2, 1]]
    return positions, faces.copy(), normals


def _check(source: str, positions: np.ndarray, faces: np.ndarray) -> None:
    if len(faces) == 0:
        raise MeshError(source, "contains no triangles")
    if faces.min() < 0 or faces.max() >= len(positions):
        raise MeshError(source, "a face refers to a vertex that does not exist")
    if not usable_faces(positions, faces).any():
        raise MeshError(source, "no triangle has finite vertex positions")
    check_coordinates(source, positions)


# Python's own errors from inside a reader mean the file broke an assumption of the
# reader (a missing or out-of-range reference, a short array), never the user's Python.
_READER_BUGS = (NameError, AttributeError, TypeError, IndexError, AssertionError)


def _describe(exc: BaseException) -> str:
    """One line for the user: what is wrong with the file, never the library's internals."""
    text = " ".join(str(exc).split())
    if isinstance(exc, ImportError):  # trimesh reaching for charset_normalizer on binary junk
        return "content is neither valid binary data nor UTF-8 text"
    if isinstance(exc, KeyError):  # str(KeyError('x')) is just "'x'"
        return f"missing or unexpected entry {exc}"
    if "escapes resolver root" in text:  # a glTF buffer or image named outside its folder
        name = text.split(" escapes")[0].strip("'\"")
        return f"refers to {name}, outside the file's folder (refused)"
    if isinstance(exc, _READER_BUGS) or "array element with a sequence" in text:
        return "malformed or truncated (a count, index or reference does not match the data)"
    text = text.split(" — ")[0] or type(exc).__name__  # drop trimesh's advice on its API
    return text if len(text) <= 200 else text[:197] + "..."
