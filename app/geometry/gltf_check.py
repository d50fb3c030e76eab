"""A glTF or GLB file's structure checked against the bytes present (the rest of
app/geometry/mesh_check.py's rule: a count or length that the data contradicts is a
one-line error, never garbage geometry nor a read past the file).

`gltf_counts` gives a glTF's vertices and faces summed over the node instances of its
scene graph, for the memory estimate (app/scene/budget.py): one mesh drawn by 3,000
nodes is 3,000 copies once flattened.
"""

from __future__ import annotations

import base64
import json
import struct
from dataclasses import dataclass
from pathlib import Path

from app.errors import ShadelabError, StructureError
from app.files import MESH_LIMIT, MIB, check_regular, read_head

# glTF: bytes per component, components per element
_COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_TYPE_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Required extensions that change nothing shadelab draws (materials and textures are
# ignored anyway); any other required one (Draco, meshopt, quantization, GPU
# instancing, ...) would be drawn wrong, so it is refused.
_HARMLESS_PREFIXES = ("KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_")
_HARMLESS = {"KHR_lights_punctual"}
_GLB_MAGIC, _JSON_CHUNK, _BIN_CHUNK = 0x46546C67, 0x4E4F534A, 0x004E4942
# Nodes a file may hold: the reader's time is linear in them but about 75 us each (trimesh
# builds its scene graph node by node: 200,000 nodes in 4.5 MB took 15 s), so this keeps a
# file of a few MB read in a few seconds; a large CAD assembly has some thousands.
MAX_NODES = 65_536


def check_gltf_text(data: bytes, folder: Path) -> None:
    check_gltf(_json(data), folder, None)


def check_glb_bytes(data: bytes, folder: Path) -> None:
    doc, bin_length = _glb(data, len(data))
    check_gltf(doc, folder, bin_length)


def _json(text: bytes) -> dict:
    try:
        doc = json.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise StructureError(f"the glTF JSON is not valid ({type(exc).__name__})") from None
    if not isinstance(doc, dict):
        raise StructureError("the glTF JSON is not an object")
    return doc


def _glb(data: bytes, size: int) -> tuple[dict, int | None]:
    """A GLB's JSON and its BIN chunk's length, every length checked against `size`, the
    file's (`data` may be only its head, for the budget)."""
    if len(data) < 20:
        raise StructureError("shorter than a GLB header")
    magic, version, length = struct.unpack_from("<III", data)
    if magic != _GLB_MAGIC or version != 2:
        raise StructureError("not a glTF 2 binary (GLB) header")
    if length != size:
        raise StructureError(f"the GLB header says {length:,} bytes, the file has {size:,}")
    json_length, kind = struct.unpack_from("<II", data, 12)
    if kind != _JSON_CHUNK or 20 + json_length > size:
        raise StructureError(f"the JSON chunk of {json_length:,} bytes does not fit the file's {size:,}")
    if 20 + json_length > len(data):
        raise StructureError("the JSON chunk was not read whole")
    doc = _json(data[20:20 + json_length])
    return doc, _bin_length(data, size, 20 + json_length)


def _bin_length(data: bytes, size: int, at: int) -> int | None:
    """Walk the chunks after the JSON to the end of the file; the first BIN's length."""
    bin_length = None
    while at < size:
        if at + 8 > size:
            raise StructureError(f"a chunk header at byte {at:,} runs past the end ({size:,})")
        if at + 8 > len(data):
            return bin_length  # the budget read the head only: the loader checks the rest
        length, kind = struct.unpack_from("<II", data, at)
        if at + 8 + length > size:
            raise StructureError(f"a chunk of {length:,} bytes at byte {at:,} runs past the end "
                                 f"of the file ({size:,})")
        if kind == _BIN_CHUNK and bin_length is None:
            bin_length = length
        at += 8 + length
    return bin_length


def check_gltf(doc: dict, folder: Path, bin_length: int | None) -> list[int]:
    """Every buffer, view and accessor within the bytes there; the buffers' lengths."""
    _check_extensions(doc)
    nodes = _list(doc, "nodes")
    if len(nodes) > MAX_NODES:
        raise StructureError(f"its {len(nodes):,} nodes are over the limit of {MAX_NODES:,} "
                             "(the reader takes about 75 us a node)")
    lengths = [_buffer_length(i, b, folder, bin_length) for i, b in enumerate(_list(doc, "buffers"))]
    views = _list(doc, "bufferViews")
    for i, view in enumerate(views):
        buffer = _index(view, "buffer", lengths, f"bufferView {i}")
        end = _int(view, "byteOffset", 0, f"bufferView {i}") + _int(view, "byteLength", None,
                                                                  f"bufferView {i}")
        if end > lengths[buffer]:
            raise StructureError(f"bufferView {i} ends at byte {end:,}, past the "
                                 f"{lengths[buffer]:,} bytes of buffer {buffer}")
    for i, accessor in enumerate(_list(doc, "accessors")):
        _check_accessor(i, accessor, views)
    return lengths


def _check_extensions(doc: dict) -> None:
    for name in _list(doc, "extensionsRequired"):
        if not (isinstance(name, str) and (name in _HARMLESS or name.startswith(_HARMLESS_PREFIXES))):
            raise StructureError(f"requires the glTF extension {name}, which shadelab cannot "
                                 "read (re-export without it)")


def _buffer_length(i: int, buffer: object, folder: Path, bin_length: int | None) -> int:
    if not isinstance(buffer, dict):
        raise StructureError(f"buffer {i} is not an object")
    said = _int(buffer, "byteLength", None, f"buffer {i}")
    uri = buffer.get("uri")
    if uri is None:
        if i != 0 or bin_length is None:
            raise StructureError(f"buffer {i} has no uri and no BIN chunk holds it")
        if not said <= bin_length <= said + 3:  # the chunk is padded to 4 bytes
            raise StructureError(f"buffer 0 says byteLength {said:,}, its BIN chunk has "
                                 f"{bin_length:,} bytes")
        return said
    if not isinstance(uri, str):
        raise StructureError(f"buffer {i}: uri is not a string")
    have = _data_uri_length(uri) if uri.startswith("data:") else _file_length(uri, folder)
    if have != said:
        raise StructureError(f"buffer {i} ({_short(uri)}) says byteLength {said:,}, it has "
                             f"{have:,} bytes")
    return said


def _data_uri_length(uri: str) -> int:
    at = uri.find("base64,")
    if at < 0:
        raise StructureError(f"buffer uri {_short(uri)} is a data URI that is not base64")
    try:
        return len(base64.b64decode(uri[at + 7:], validate=True))
    except ValueError:
        raise StructureError(f"buffer uri {_short(uri)}: invalid base64") from None


def _file_length(uri: str, folder: Path) -> int:
    """The size of a buffer file beside the glTF (stat only: not read here)."""
    from urllib.parse import unquote

    root = folder.resolve()
    path = (root / unquote(uri).strip()).resolve()
    if not path.is_relative_to(root):
        raise StructureError(f"refers to {uri}, outside the file's folder (refused)")
    try:
        size = check_regular(path, "buffer file").st_size
    except ShadelabError as exc:
        raise StructureError(f"buffer {uri}: {str(exc).removeprefix(f'{path}: ')}") from None
    if size > MESH_LIMIT:
        raise StructureError(f"buffer {uri}: {size / MIB:.1f} MiB is over the "
                             f"{MESH_LIMIT / MIB:.0f} MiB limit for a mesh file")
    return size


def _check_accessor(i: int, accessor: object, views: list) -> None:
    where = f"accessor {i}"
    if not isinstance(accessor, dict):
        raise StructureError(f"{where} is not an object")
    count = _int(accessor, "count", None, where)
    component = _COMPONENT_BYTES.get(accessor.get("componentType"))
    components = _TYPE_COMPONENTS.get(accessor.get("type"))
    if component is None or components is None:
        raise StructureError(f"{where}: unknown componentType or type")
    if "bufferView" not in accessor or count == 0:
        return  # all zeros (or sparse): no bytes of its own
    view = views[_index(accessor, "bufferView", views, where)]
    element = component * components
    stride = _int(view, "byteStride", element, where) or element
    need = _int(accessor, "byteOffset", 0, where) + stride * (count - 1) + element
    have = _int(view, "byteLength", None, where)
    if need > have:
        raise StructureError(f"{where}: {count:,} elements need {need:,} bytes of bufferView "
                             f"{accessor['bufferView']}, which has {have:,}")


def _list(doc: dict, key: str) -> list:
    value = doc.get(key, [])
    if not isinstance(value, list):
        raise StructureError(f"'{key}' is not a list")
    return value


def _int(obj: dict, key: str, default: int | None, where: str) -> int:
    value = obj.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 1 << 62:
        raise StructureError(f"{where}: {key} must be a non-negative integer, got {value!r}")
    return value


def _index(obj: dict, key: str, items: list, where: str) -> int:
    value = _int(obj, key, None, where)
    if value >= len(items):
        raise StructureError(f"{where}: {key} {value} does not exist ({len(items)} of them)")
    return value


def _short(text: str) -> str:
    return text if len(text) <= 60 else text[:57] + "..."


# ------------------------------------------------------------------ glTF counts


@dataclass(frozen=True)
class GltfCounts:
    """What a glTF's scene graph makes once every node's mesh is flattened."""

    vertices: int
    faces: int
    data_bytes: int        # the file and every buffer it reads
    normals: bool          # every primitive has NORMAL (none are computed)


def gltf_counts(path: Path) -> GltfCounts:
    """Vertices and faces summed over every node instance of the scene graph (reading the
    JSON only; a GLB's BIN chunk is not read). Raises StructureError or ShadelabError."""
    head, size = read_head(path, 1 << 20, MESH_LIMIT, "mesh file")
    if path.suffix.lower() == ".glb":
        json_length = struct.unpack_from("<I", head, 12)[0] if len(head) >= 16 else 0
        if 20 + json_length > len(head):
            head, size = read_head(path, 20 + json_length, MESH_LIMIT, "mesh file")
        doc, bin_length = _glb(head, size)
    else:
        doc, bin_length = _json(read_head(path, size, MESH_LIMIT, "mesh file")[0]), None
    lengths = check_gltf(doc, path.parent, bin_length)
    meshes = [_mesh_counts(doc, m) for m in _list(doc, "meshes")]
    vertices = faces = 0
    normals = True
    for node in _instanced_nodes(doc):
        m = node.get("mesh")
        if isinstance(m, int) and 0 <= m < len(meshes):
            vertices, faces = vertices + meshes[m][0], faces + meshes[m][1]
            normals = normals and meshes[m][2]
    uri_bytes = sum(n for n, b in zip(lengths, _list(doc, "buffers"), strict=True) if "uri" in b)
    return GltfCounts(vertices, faces, size + uri_bytes, normals)


def _mesh_counts(doc: dict, mesh: object) -> tuple[int, int, bool]:
    accessors = _list(doc, "accessors")
    vertices = faces = 0
    normals = True
    for p in (mesh.get("primitives", []) if isinstance(mesh, dict) else []):
        attributes = p.get("attributes", {}) if isinstance(p, dict) else {}
        n = _accessor_count(accessors, attributes.get("POSITION"))
        indexed = _accessor_count(accessors, p.get("indices")) if "indices" in p else n
        mode = p.get("mode", 4)
        vertices += n
        faces += indexed // 3 if mode == 4 else max(indexed - 2, 0) if mode in (5, 6) else 0
        normals = normals and "NORMAL" in attributes
    return vertices, faces, normals


def _accessor_count(accessors: list, index: object) -> int:
    if isinstance(index, int) and 0 <= index < len(accessors) and isinstance(accessors[index], dict):
        count = accessors[index].get("count", 0)
        return count if isinstance(count, int) else 0
    return 0


def _instanced_nodes(doc: dict) -> list[dict]:
    """Every node reachable from the scenes' roots (every node when there are no scenes):
    each is one copy of its mesh once flattened. glTF allows a node one parent; a node
    with two, or a cycle, is refused (walking it would multiply or never end)."""
    nodes = [n if isinstance(n, dict) else {} for n in _list(doc, "nodes")]
    parent: dict[int, int] = {}
    for i, node in enumerate(nodes):
        for c in node.get("children", []):
            if not (isinstance(c, int) and 0 <= c < len(nodes)):
                raise StructureError(f"node {i}: child {c!r} does not exist")
            if c in parent or c == i:
                raise StructureError(f"node {c} has two parents, or is its own (the node graph "
                                     "must be a tree)")
            parent[c] = i
    scenes = [s for s in _list(doc, "scenes") if isinstance(s, dict)]
    roots = {r for s in scenes for r in s.get("nodes", []) if isinstance(r, int)} if scenes \
        else {i for i in range(len(nodes)) if i not in parent}
    found, seen, todo = [], set(), [r for r in roots if 0 <= r < len(nodes)]
    while todo:
        i = todo.pop()
        if i in seen:
            raise StructureError(f"node {i} is reached twice (the node graph has a cycle)")
        seen.add(i)
        found.append(nodes[i])
        todo += nodes[i].get("children", [])
    return found
