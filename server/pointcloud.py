"""Point arrays as blobs (``.npy`` bytes) and as binary little-endian PLY for the browser."""

from __future__ import annotations

import gzip
import io

import numpy as np
from numpy.typing import NDArray

from robobarista_core.pointcloud_io import CloudFormat, encode_cloud

#: The bound on every coordinate of a point cloud that comes in (scene uploads, the
#: ``scene add`` command, predictions in JSON and PLY), in metres: a world 20 km wide.
#: Beyond it a value is a unit mistake or an attack, and the geometry (squares in the
#: plane fit and the part frame's PCA) would overflow; such a cloud is refused (422).
MAX_COORDINATE_M = 1e4


def coordinate_problem(xyz: NDArray[np.floating]) -> tuple[int, str] | None:
    """The index of the first point of ``xyz`` (N, 3) that is not finite or lies beyond
    ``MAX_COORDINATE_M`` on an axis, and why (naming it by its values); None when every
    point is in range."""
    with np.errstate(invalid="ignore"):
        bad = ~(np.abs(xyz) <= MAX_COORDINATE_M).all(axis=1)  # NaN compares False
    if not bad.any():
        return None
    index = int(np.argmax(bad))
    values = ", ".join(f"{v:g}" for v in np.asarray(xyz[index], dtype=np.float64))
    count = int(np.count_nonzero(bad))
    return index, (
        f"a point at ({values}) is not finite and within ±{MAX_COORDINATE_M:g} m "
        f"({count} point{'s' if count != 1 else ''} out of range; coordinates are metres)"
    )


def encode_array(array: NDArray[np.generic]) -> bytes:
    """Exact, deterministic bytes of an array (the ``.npy`` format, no pickle)."""
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(array), allow_pickle=False)
    return buffer.getvalue()


def decode_array(data: bytes) -> NDArray[np.generic]:
    return np.load(io.BytesIO(data), allow_pickle=False)


def downsample_indices(n: int, budget: int) -> NDArray[np.int64]:
    """At most ``budget`` indices of ``range(n)``, evenly spread (deterministic)."""
    if n <= budget:
        return np.arange(n, dtype=np.int64)
    return np.linspace(0, n - 1, budget).round().astype(np.int64)


def ply_bytes(xyz: NDArray[np.float64], rgb: NDArray[np.uint8] | None) -> bytes:
    """The editor's scene: binary little-endian PLY, ``xyz`` (N, 3) metres as float32,
    ``rgb`` (N, 3) uint8 as uchar red, green, blue, no comment: what three.js's PLYLoader
    reads in the browser."""
    return encode_cloud(xyz, rgb, format=CloudFormat.PLY_BINARY_LITTLE_ENDIAN, precision="float32")


def gzip_bytes(data: bytes) -> bytes:
    return gzip.compress(data, compresslevel=6, mtime=0)


class PlyError(ValueError):
    """A PLY upload that cannot be read; the message says what is wrong and where."""


#: PLY scalar types and their numpy codes (without byte order).
_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_PLY_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
_HEADER_LIMIT = 64 * 1024


def _ply_header(data: bytes) -> tuple[str, int, list[tuple[str, str]], int]:
    """(format, vertex count, vertex properties (name, numpy code), data offset)."""
    end = data.find(b"end_header", 0, _HEADER_LIMIT)
    newline = data.find(b"\n", end) if end >= 0 else -1
    if not data.startswith(b"ply") or end < 0 or newline < 0:
        raise PlyError("not a PLY file: it must start with 'ply' and have an 'end_header' line")
    try:
        lines = data[:end].decode("ascii").splitlines()[1:]
    except UnicodeDecodeError:
        raise PlyError("the PLY header is not ASCII text") from None
    fmt: str | None = None
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    for number, line in enumerate(lines, start=2):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) == 3 and words[1] in _PLY_FORMATS:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements and len(words) == 3 and words[1] in _PLY_TYPES:
            elements[-1][2].append((words[2], _PLY_TYPES[words[1]]))
        elif words[0] == "property" and elements and words[1:2] == ["list"]:
            raise PlyError(f"PLY header line {number}: list properties are not supported here")
        else:
            raise PlyError(f"PLY header line {number}: cannot read {line.strip()!r}")
    if fmt is None:
        raise PlyError(
            "the PLY header has no 'format ascii|binary_little_endian|binary_big_endian'"
        )
    if not elements or elements[0][0] != "vertex":
        raise PlyError("the PLY file's first element must be 'vertex'")
    _, count, properties = elements[0]
    return fmt, count, properties, newline + 1


def read_ply(
    data: bytes, *, max_points: int
) -> tuple[NDArray[np.float64], NDArray[np.uint8] | None]:
    """The vertices of a PLY (ascii or binary): ``xyz`` (N, 3) float64 and ``rgb``
    (N, 3) uint8 (from ``red green blue``: integers 0..255 or floats 0..1) or None.

    Raises :class:`PlyError` naming the problem: not a PLY, a broken header, no x/y/z,
    more than ``max_points`` vertices, truncated or unreadable data.
    """
    fmt, count, properties, offset = _ply_header(data)
    names = [name for name, _ in properties]
    missing = [axis for axis in "xyz" if axis not in names]
    if missing:
        raise PlyError(f"the PLY vertices have no {', '.join(missing)} property")
    if count == 0:
        raise PlyError("the PLY file has no vertex")
    if count > max_points:
        raise PlyError(f"the PLY file has {count} vertices; at most {max_points}")
    order = _PLY_FORMATS[fmt]
    if order is None:
        text = data[offset:].decode("ascii", errors="replace").splitlines()
        rows = [line.split() for line in text if line.strip()][:count]
        if len(rows) < count:
            raise PlyError(
                f"the PLY data is truncated: {count} vertices declared, {len(rows)} found"
            )
        for k, row in enumerate(rows):
            if len(row) != len(names):
                raise PlyError(f"PLY vertex {k}: {len(row)} values, expected {len(names)}")
        try:
            table = np.array(rows, dtype=np.float64)
        except ValueError as error:
            raise PlyError(f"the PLY data has a value that is not a number: {error}") from None
        column = {name: table[:, k] for k, name in enumerate(names)}
        kinds = dict(properties)
    else:
        dtype = np.dtype([(name, order + code) for name, code in properties])
        needed = count * dtype.itemsize
        if len(data) - offset < needed:
            raise PlyError(
                f"the PLY data is truncated: {count} vertices need {needed} bytes, "
                f"the file has {len(data) - offset}"
            )
        vertices = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
        column = {name: vertices[name].astype(np.float64) for name in names}
        kinds = dict(properties)
    xyz = np.column_stack([column["x"], column["y"], column["z"]])
    if not all(c in names for c in ("red", "green", "blue")):
        return xyz, None
    rgb = np.column_stack([column["red"], column["green"], column["blue"]])
    if kinds["red"].startswith("f"):
        rgb = rgb * 255.0
    if not np.all(np.isfinite(rgb)) or rgb.min() < 0 or rgb.max() > 255.5:
        raise PlyError("the PLY colours must be integers 0..255 or floats 0..1")
    return xyz, np.rint(rgb).astype(np.uint8)
