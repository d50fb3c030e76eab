"""Vertex normal storage: float32, half float, packed 10-10-10-2 and octahedral 2 x 16-bit.

Each encoding is a vertex format for the interleaved buffer (position stays
3 x float32) plus, where GL cannot decode it by itself, a decoder in
shaders/normal_encoding.glsl. The numpy `decode` here mirrors that GLSL, so the
angular error measured on the CPU is the error the shaders see (a test checks
the GPU decode against this one).

| name       | stored as                                  | bytes | decoded by        |
|------------|--------------------------------------------|-------|-------------------|
| float32    | 3 x float32                                | 12    | GL                |
| half       | 3 x float16 + 2 padding bytes              | 8     | GL                |
| packed     | 10-10-10-2 signed normalised in one uint32 | 4     | the vertex shader |
| octahedral | 2 x int16 signed normalised (octahedron)   | 4     | the vertex shader |

moderngl has no vertex format for GL_INT_2_10_10_10_REV nor for normalised
16-bit integers, so `packed` reaches the shader as a `uint` and `octahedral` as
two unnormalised floats; the shader does the snorm conversion GL would have
done (GL 4.2 rule: max(c / (2^(b-1) - 1), -1)).
"""

from dataclasses import dataclass

import numpy as np

NORMAL_ENCODINGS = ("float32", "half", "packed", "octahedral")


@dataclass(frozen=True)
class NormalEncoding:
    """How one encoding lays out a vertex normal."""

    name: str
    code: int            # NORMAL_ENCODING's value in shaders/normal_encoding.glsl
    vertex_format: str   # moderngl format of the normal field, padding included
    nbytes: int          # bytes per vertex normal, padding included
    dtype: tuple         # numpy field (type, shape) of the stored value, padding excluded


ENCODINGS: dict[str, NormalEncoding] = {
    "float32": NormalEncoding("float32", 0, "3f", 12, ("<f4", (3,))),
    # 6 bytes padded to 8 so every vertex starts 4-byte aligned, as GL implementations prefer.
    "half": NormalEncoding("half", 1, "3f2 2x", 8, ("<f2", (3,))),
    "packed": NormalEncoding("packed", 2, "1u4", 4, ("<u4", ())),
    "octahedral": NormalEncoding("octahedral", 3, "2i2", 4, ("<i2", (2,))),
}

POSITION_BYTES = 12  # 3 x float32


def encoding(name: str) -> NormalEncoding:
    """The encoding called `name`; ValueError naming the choices otherwise."""
    if name not in ENCODINGS:
        raise ValueError(f"unknown normal encoding {name!r}; expected one of {', '.join(NORMAL_ENCODINGS)}")
    return ENCODINGS[name]


def vertex_stride(name: str) -> int:
    """Bytes per vertex of the interleaved position + normal buffer."""
    return POSITION_BYTES + encoding(name).nbytes


def _snorm(values: np.ndarray, bits: int) -> np.ndarray:
    """Round to the nearest signed normalised integer of `bits` bits."""
    scale = (1 << (bits - 1)) - 1
    return np.round(np.clip(values, -1.0, 1.0) * scale).astype(np.int32)


def _unsnorm(values: np.ndarray, bits: int) -> np.ndarray:
    scale = (1 << (bits - 1)) - 1
    return np.maximum(values.astype(np.float64) / scale, -1.0)


def _sign_not_zero(v: np.ndarray) -> np.ndarray:
    return np.where(v >= 0.0, 1.0, -1.0)


def octahedral_encode(n: np.ndarray) -> np.ndarray:
    """Unit normals (N, 3) onto the octahedron, unfolded into [-1, 1]^2 (N, 2)."""
    p = n[:, :2] / np.sum(np.abs(n), axis=1, keepdims=True)
    lower = n[:, 2] < 0  # the lower half folds out over the square's corners
    p[lower] = (1.0 - np.abs(p[lower][:, ::-1])) * _sign_not_zero(p[lower])
    return p


def octahedral_decode(e: np.ndarray) -> np.ndarray:
    """Inverse of `octahedral_encode`, not normalised (the shader normalises)."""
    n = np.column_stack([e[:, 0], e[:, 1], 1.0 - np.abs(e[:, 0]) - np.abs(e[:, 1])])
    lower = n[:, 2] < 0
    n[lower, :2] = (1.0 - np.abs(n[lower][:, 1::-1])) * _sign_not_zero(n[lower, :2])
    return n


def encode(normals: np.ndarray, name: str) -> np.ndarray:
    """Unit normals (N, 3) as stored by encoding `name` (padding not included)."""
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if name == "float32":
        return n.astype("<f4")
    if name == "half":
        return n.astype("<f2")
    if name == "packed":
        q = _snorm(n, 10) & 0x3FF  # two's complement in 10 bits; the 2-bit w stays 0
        return (q[:, 0] | (q[:, 1] << 10) | (q[:, 2] << 20)).astype("<u4")
    if name == "octahedral":
        return _snorm(octahedral_encode(n), 16).astype("<i2")
    raise ValueError(encoding(name))  # raises with the list of choices


def decode(stored: np.ndarray, name: str) -> np.ndarray:
    """What the vertex shader reconstructs from `stored`, in float64, unit length."""
    if name in ("float32", "half"):
        n = stored.astype(np.float64)
    elif name == "packed":
        bits = stored.astype(np.int64)
        fields = np.stack([(bits >> shift) & 0x3FF for shift in (0, 10, 20)], axis=1)
        n = _unsnorm(np.where(fields >= 512, fields - 1024, fields), 10)
    elif name == "octahedral":
        n = octahedral_decode(_unsnorm(stored, 16))
    else:
        raise ValueError(encoding(name))
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def interleave(positions: np.ndarray, normals: np.ndarray, name: str) -> bytes:
    """The vertex buffer's bytes: float32 position then the encoded normal, per vertex."""
    enc = encoding(name)
    fields = [("position", "<f4", (3,)), ("normal", *enc.dtype)]
    pad = enc.nbytes - np.dtype([("n", *enc.dtype)]).itemsize
    if pad:
        fields.append(("pad", "V" + str(pad)))
    data = np.zeros(len(positions), dtype=fields)
    data["position"] = positions
    data["normal"] = encode(normals, name)
    assert data.dtype.itemsize == POSITION_BYTES + enc.nbytes  # vertex_stride(name)
    return data.tobytes()


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between row vectors in degrees; atan2 keeps tiny angles exact."""
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return np.degrees(np.arctan2(cross, np.sum(a * b, axis=1)))


@dataclass(frozen=True)
class EncodingError:
    """An encoding's angular error against the float32 normals, and its size."""

    name: str
    mean_deg: float
    max_deg: float
    bytes_per_vertex: int  # whole vertex: position + normal
    normal_bytes: int


def measure(normals: np.ndarray, name: str) -> EncodingError:
    """Angular error of `name` against the float32-stored normals (the default's)."""
    reference = decode(encode(normals, "float32"), "float32")
    err = angle_deg(reference, decode(encode(normals, name), name))
    return EncodingError(name, float(err.mean()), float(err.max()), vertex_stride(name),
                         encoding(name).nbytes)
