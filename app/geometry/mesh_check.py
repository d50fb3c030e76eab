"""A mesh file's structure checked against the bytes present, before trimesh parses it.

trimesh trusts what a file says about itself: a PLY face whose count says 4 while three
indices follow, a face count larger than the faces present, an OFF line short of its
indices, a glTF `byteLength` that is not the buffer's length, a GLB whose header gives
another total length, a buffer longer than its BIN chunk. It then reads garbage as
geometry, or reads far more than the file holds. Here every count and length is
compared with the data actually there, and a lie is a one-line error saying which.

PLY, OBJ and OFF are checked here; glTF and GLB in app/geometry/gltf_check.py.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.errors import StructureError
from app.files import MIB
from app.geometry.gltf_check import check_glb_bytes, check_gltf_text

# A count beyond this is a lie whatever the file's length (2^31: trimesh's int32 sizes).
MAX_COUNT = 2**31 - 1
_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}
_PLY_HEADER_LIMIT = 1 * MIB


def check_structure(path: Path, data: bytes, suffix: str) -> None:
    """Raise StructureError where `data` (the file at `path`) says what its bytes do not."""
    check = {".ply": check_ply, ".off": check_off, ".obj": check_obj, ".gltf": check_gltf_text,
             ".glb": check_glb_bytes}.get(suffix)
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
# trimesh makes one mesh of each material an OBJ's `usemtl` lines name (about 0.5 ms
# each) and, when its library defines at most one, names them with a search through
# those before (quadratic: 1,024 take 1.5 s, 4,000 took 6 s, 16,000 minutes). Real files name
# tens to hundreds; shadelab draws none of them (the scene's material is used).
MAX_OBJ_MATERIALS = 1024
# Its material library is read whole, about 50 us a material (a 5.7 MB library of 200,000
# took 9 s): a library may hold more than one file uses, so its bound is wider.
MAX_LIBRARY_MATERIALS = 16 * MAX_OBJ_MATERIALS
_USEMTL = re.compile(rb"usemtl ([^\n]*)")  # trimesh's own split: anywhere on a line


def check_obj(data: bytes) -> None:
    """Every `v` line has the same count of numbers, one trimesh reads as x y z: it takes
    the first line's count for all of them, so `v x y` lines, or a line short of its
    neighbours, would become garbage vertices."""
    _check_obj_materials(data)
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


def _check_obj_materials(data: bytes) -> None:
    if data.count(b"usemtl ") <= MAX_OBJ_MATERIALS:
        return
    names = {m.strip() for m in _USEMTL.findall(data)}
    if len(names) > MAX_OBJ_MATERIALS:
        raise StructureError(f"its usemtl lines name {len(names):,} materials, over the limit "
                             f"of {MAX_OBJ_MATERIALS:,} (each is a mesh of its own to the reader)")


def check_material_library(data: bytes) -> None:
    """An OBJ's material library defines at most MAX_LIBRARY_MATERIALS materials."""
    if (count := data.count(b"newmtl")) > MAX_LIBRARY_MATERIALS:
        raise StructureError(f"its {count:,} newmtl lines are over the limit of "
                             f"{MAX_LIBRARY_MATERIALS:,} materials in a library")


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
