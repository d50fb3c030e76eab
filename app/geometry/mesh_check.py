"""A mesh file's structure checked against the bytes present, before trimesh parses it.

trimesh trusts what a file says about itself: a PLY face whose count says 4 while three
indices follow, a face count larger than the faces present, an OFF line short of its
indices, a glTF `byteLength` that is not the buffer's length, a GLB whose header gives
another total length, a buffer longer than its BIN chunk. It then reads garbage as
geometry, or reads far more than the file holds. Here every count and length is
compared with the data actually there, and a lie is a one-line error saying which.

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

import numpy as np

from app.errors import ShadelabError
from app.files import MESH_LIMIT, MIB, check_regular, read_head

# A count beyond this is a lie whatever the file's length (2^31: trimesh's int32 sizes).
MAX_COUNT = 2**31 - 1
_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}
_PLY_HEADER_LIMIT = 1 * MIB
# glTF: bytes per component, components per element
_COMPONENT_BYTES = {5120: 1, 5121: 1, 5122: 2, 5123: 2, 5125: 4, 5126: 4}
_TYPE_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
# Required extensions that change nothing shadelab draws (materials and textures are
# ignored anyway); any other required one (Draco, meshopt, quantization, GPU
# instancing, ...) would be drawn wrong, so it is refused.
_HARMLESS_PREFIXES = ("KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_")
_HARMLESS = {"KHR_lights_punctual"}
_GLB_MAGIC, _JSON_CHUNK, _BIN_CHUNK = 0x46546C67, 0x4E4F534A, 0x004E4942


class StructureError(ValueError):
    """What a file says that its bytes contradict (mesh_io adds the file's name)."""


def check_structure(path: Path, data: bytes, suffix: str) -> None:
    """Raise StructureError where `data` (the file at `path`) says what its bytes do not."""
    check = {".ply": check_ply, ".off": check_off, ".obj": check_obj, ".gltf": _check_gltf_text,
             ".glb": _check_glb_bytes}.get(suffix)
    if check is not None:
        check(data, path.parent) if suffix in (".gltf", ".glb") else check(data)


# ------------------------------------------------------------------ PLY


@dataclass
class _Element:
    name: str
    count: int
    properties: list[tuple[str, str, str | None]]  # (name, value dtype, list-count dtype or None)


def check_ply(data: bytes) -> None:
    """The header's element counts and list lengths against the data after it."""
    fmt, elements, body = _ply_header(data)
    if fmt == "ascii":
        _check_ply_ascii(elements, body)
    else:
        _check_ply_binary(elements, body, "<" if fmt == "binary_little_endian" else ">")


def _ply_header(data: bytes) -> tuple[str, list[_Element], bytes]:
    end = data.find(b"end_header", 0, _PLY_HEADER_LIMIT)
    if not data.startswith(b"ply") or end < 0:
        raise StructureError("not a PLY file (no 'ply' ... 'end_header' header)")
    newline = data.find(b"\n", end)
    body = data[newline + 1:] if newline >= 0 else b""
    fmt, elements = "", []
    for line in data[:end].decode("latin-1").splitlines()[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3:
            elements.append(_Element(words[1], _count(words[2], f"element {words[1]}"), []))
        elif words[0] == "property" and elements:
            elements[-1].properties.append(_ply_property(words, elements[-1].name))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise StructureError(f"unknown PLY format {fmt!r}")
    return fmt, elements, body


def _count(text: str, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise StructureError(f"{what}: count {text!r} is not an integer") from None
    if not 0 <= value <= MAX_COUNT:
        raise StructureError(f"{what}: count {value} is out of range")
    return value


def _ply_property(words: list[str], element: str) -> tuple[str, str, str | None]:
    def dtype(name: str) -> str:
        if name not in _PLY_TYPES:
            raise StructureError(f"element {element}: unknown property type {name!r}")
        return _PLY_TYPES[name]

    if words[1:2] == ["list"] and len(words) == 5:
        return words[4], dtype(words[3]), dtype(words[2])
    if len(words) == 3:
        return words[2], dtype(words[1]), None
    raise StructureError(f"element {element}: malformed property line {' '.join(words)!r}")


def _check_ply_binary(elements: list[_Element], body: bytes, order: str) -> None:
    """Rows of each element are fixed-size once a list's length is known: trimesh takes every
    list to be as long as the first row's, so every row must say that length."""
    offset = 0
    for e in elements:
        if e.count == 0:
            continue
        lengths = _first_row_lengths(e, body, offset, order)
        row = np.dtype([(f"p{i}", order + t) if n is None else
                        (f"p{i}", [("n", order + n), ("v", order + t, (lengths[i],))])
                        for i, (_, t, n) in enumerate(e.properties)])
        need = e.count * row.itemsize
        if offset + need > len(body):
            raise StructureError(f"element {e.name}: the header's count of {e.count:,} needs "
                                 f"{need:,} bytes from byte {offset:,} of the data, which has "
                                 f"{len(body):,} (a count that lies, or a truncated file)")
        rows = np.frombuffer(body, row, e.count, offset)
        for i, (name, _, n) in enumerate(e.properties):
            if n is not None:
                _check_list_lengths(e, name, rows[f"p{i}"]["n"], lengths[i])
        offset += need
    if offset != len(body):
        raise StructureError(f"the header describes {offset:,} bytes of data, the file has "
                             f"{len(body):,} (a count that lies)")


def _first_row_lengths(e: _Element, body: bytes, offset: int, order: str) -> dict[int, int]:
    lengths, at = {}, offset
    for i, (_, t, n) in enumerate(e.properties):
        if n is None:
            at += np.dtype(t).itemsize
            continue
        size = np.dtype(n).itemsize
        if at + size > len(body):
            raise StructureError(f"element {e.name}: the data ends before its first row")
        lengths[i] = int(np.frombuffer(body, order + n, 1, at)[0])
        if lengths[i] < 0:
            raise StructureError(f"element {e.name} 0: list length {lengths[i]}")
        at += size + lengths[i] * np.dtype(t).itemsize
    return lengths


def _check_list_lengths(e: _Element, name: str, said: np.ndarray, length: int) -> None:
    wrong = np.flatnonzero(said != length)
    if len(wrong):
        k = int(wrong[0])
        raise StructureError(f"{e.name} {k}: its {name} list says {int(said[k])} entries where "
                             f"every row before it has {length} (a count that lies; mixed "
                             "polygon sizes cannot be read from binary PLY)")


def _check_ply_ascii(elements: list[_Element], body: bytes) -> None:
    lines = [ln for ln in body.split(b"\n") if ln.strip()]
    at = 0
    for e in elements:
        if at + e.count > len(lines):
            raise StructureError(f"element {e.name}: the header says {e.count:,}, the file has "
                                 f"{max(len(lines) - at, 0):,} (a count that lies)")
        for k in range(e.count):
            _check_ascii_row(e, k, lines[at + k].split())
        at += e.count


def _check_ascii_row(e: _Element, k: int, tokens: list[bytes]) -> None:
    at = 0
    for name, _, n in e.properties:
        if n is not None:
            try:
                length = int(tokens[at])
            except (IndexError, ValueError):
                raise StructureError(f"{e.name} {k}: no list length for {name}") from None
            if length < 0:
                raise StructureError(f"{e.name} {k}: its {name} list says {length} entries")
            at += 1 + length
        else:
            at += 1
        if at > len(tokens):
            raise StructureError(f"{e.name} {k}: {len(tokens)} values, fewer than its "
                                 f"{name} needs (a count that lies)")
    if at != len(tokens):
        raise StructureError(f"{e.name} {k}: {len(tokens)} values where its properties say "
                             f"{at} (a count that lies)")


# ------------------------------------------------------------------ OBJ

_OBJ_CHUNK = 64 * MIB  # scanned this much at a time: a few bytes of work arrays per byte
_OBJ_WIDTHS = (3, 4, 6, 7)  # x y z, with w, with r g b, with both


def check_obj(data: bytes) -> None:
    """Every `v` line has the same count of numbers, one trimesh reads as x y z: it takes
    the first line's count for all of them, so `v x y` lines, or a line short of its
    neighbours, would become garbage vertices."""
    width, line = None, 0
    for start, end in _chunks(data):
        widths = _vertex_widths(np.frombuffer(data, np.uint8, end - start, start))
        if len(widths) == 0:
            continue
        width = int(widths[0]) if width is None else width
        wrong = np.flatnonzero(widths != width)
        if width not in _OBJ_WIDTHS:
            raise StructureError(f"vertex {line}: {width} numbers on its `v` line, not 3 (x y z)")
        if len(wrong):
            k = line + int(wrong[0])
            raise StructureError(f"vertex {k}: {int(widths[wrong[0]])} numbers on its `v` line "
                                 f"where the first has {width}")
        line += len(widths)


def _chunks(data: bytes) -> list[tuple[int, int]]:
    """(start, end) pieces of about _OBJ_CHUNK bytes, each ending after a newline."""
    pieces, start = [], 0
    while start < len(data):
        end = data.find(b"\n", min(start + _OBJ_CHUNK, len(data)) - 1)
        end = len(data) if end < 0 else end + 1
        pieces.append((start, end))
        start = end
    return pieces


def _vertex_widths(a: np.ndarray) -> np.ndarray:
    """The count of numbers after `v` on each vertex line of `a` (whole lines)."""
    newlines = np.flatnonzero(a == 10)
    starts = np.concatenate(([0], newlines + 1))
    ends = np.concatenate((newlines, [len(a)]))
    keep = starts < len(a) - 1
    starts, ends = starts[keep], ends[keep]
    after = a[starts + 1]
    vertex = (a[starts] == ord("v")) & ((after == 32) | (after == 9))
    starts, ends = starts[vertex], ends[vertex]
    blank = (a == 32) | (a == 9) | (a == 13) | (a == 10)
    tokens = np.flatnonzero(~blank[1:] & blank[:-1]) + 1  # where a word starts, after a blank
    words = np.searchsorted(tokens, ends) - np.searchsorted(tokens, starts) + (starts == 0)
    return words - 1  # less the `v`


# ------------------------------------------------------------------ OFF


def check_off(data: bytes) -> None:
    """The counts line against the vertex and face lines, each face line against its count."""
    lines = []
    for raw in data.split(b"\n"):
        tokens = raw.split(b"#", 1)[0].split()
        if tokens:
            lines.append(tokens)
    if not lines or not lines[0][0].upper().endswith(b"OFF"):
        raise StructureError("not an OFF file (no OFF header)")
    head = lines[0][1:] or (lines[1] if len(lines) > 1 else [])
    rest = lines[1:] if lines[0][1:] else lines[2:]
    if len(head) < 2:
        raise StructureError("no vertex and face counts after the OFF header")
    nv, nf = (_count(t.decode("latin-1"), what) for t, what in zip(head, ("vertices", "faces"),
                                                                     strict=False))
    if len(rest) < nv + nf:
        have_f = max(len(rest) - nv, 0)
        raise StructureError(f"the header says {nv:,} vertices and {nf:,} faces, the file has "
                             f"{min(len(rest), nv):,} vertex and {have_f:,} face lines "
                             "(a count that lies)")
    for k, tokens in enumerate(rest[:nv]):
        if len(tokens) < 3:
            raise StructureError(f"vertex {k}: {len(tokens)} coordinates, not 3")
    for k, tokens in enumerate(rest[nv:nv + nf]):
        _check_off_face(k, tokens)


def _check_off_face(k: int, tokens: list[bytes]) -> None:
    try:
        n = int(tokens[0])
    except ValueError:
        raise StructureError(f"face {k}: {tokens[0]!r} is not a vertex count") from None
    if n < 3:
        raise StructureError(f"face {k}: {n} vertices; a face needs at least 3")
    extra = len(tokens) - 1 - n
    if extra not in (0, 3, 4):  # indices, then an optional RGB or RGBA colour
        raise StructureError(f"face {k}: says {n} vertices but has {len(tokens) - 1} values "
                             "(a count that lies)")


# ------------------------------------------------------------------ glTF


def _check_gltf_text(data: bytes, folder: Path) -> None:
    check_gltf(_json(data), folder, None)


def _check_glb_bytes(data: bytes, folder: Path) -> None:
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
