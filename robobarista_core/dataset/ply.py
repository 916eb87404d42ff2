"""The scene file: a PLY point cloud whose vertices may name the part they belong to.

Written as binary little-endian PLY::

    ply
    format binary_little_endian 1.0
    comment Robobarista scene: world frame, z up, metres
    element vertex N
    property float x            (double where a coordinate is not exactly a float32)
    property float y
    property float z
    property uchar red          (red, green, blue: all three or none)
    property uchar green
    property uchar blue
    property uchar part         0: no part; k: the k-th part of info.yaml's ``parts``
    end_header                  (ushort where an object has more than 255 parts)
    N vertices, packed

Read: ``binary_little_endian``, ``binary_big_endian`` and ``ascii``, any scalar type;
``x``, ``y``, ``z`` are required; other vertex properties (normals, alpha...) are
ignored; other elements must be empty. A malformed file raises
:class:`DatasetFormatError` naming the file and the header line (or, for an ASCII
body, the line of the vertex; for a binary body, the vertex number).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robobarista_core.errors import DatasetFormatError

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip
_FORMATS = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}
_COLOURS = ("red", "green", "blue")
PART_PROPERTY = "part"


@dataclass(frozen=True)
class PlyCloud:
    """``xyz`` (N, 3) float64; ``rgb`` (N, 3) uint8 or None; ``part`` (N,) int64 or None."""

    xyz: NDArray[np.float64]
    rgb: NDArray[np.uint8] | None
    part: NDArray[np.int64] | None


def _header(path: Path, data: bytes) -> tuple[str, int, list[tuple[str, str]], int, int]:
    """(format, vertex count, vertex properties, header length in bytes, header lines)."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise DatasetFormatError(path, "not a PLY file (no 'ply' ... 'end_header' header)", line=1)
    stop = data.find(b"\n", end)
    stop = len(data) if stop < 0 else stop + 1
    try:
        lines = data[:stop].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise DatasetFormatError(path, "the PLY header is not ASCII text") from None
    fmt: str | None = None
    vertices = -1
    props: list[tuple[str, str]] = []
    element: str | None = None
    for number, raw in enumerate(lines, start=1):
        words = raw.split()
        if not words or words[0] in ("ply", "comment", "obj_info", "end_header"):
            continue
        if words[0] == "format":
            if len(words) != 3 or words[1] not in _FORMATS:
                raise DatasetFormatError(
                    path, f"unknown PLY format {' '.join(words[1:])!r}", line=number
                )
            fmt = words[1]
        elif words[0] == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise DatasetFormatError(path, "expected 'element NAME COUNT'", line=number)
            element = words[1]
            if element == "vertex":
                vertices = int(words[2])
            elif int(words[2]) != 0:
                raise DatasetFormatError(
                    path, f"only vertices are read; element {element!r} must be empty", line=number
                )
        elif words[0] == "property":
            if element != "vertex":
                continue
            if len(words) != 3 or words[1] not in _TYPES:
                raise DatasetFormatError(
                    path, f"vertex properties must be scalars, got {raw.strip()!r}", line=number
                )
            props.append((words[2], _TYPES[words[1]]))
        else:
            raise DatasetFormatError(
                path, f"unexpected PLY header line {raw.strip()!r}", line=number
            )
    if fmt is None:
        raise DatasetFormatError(path, "the PLY header has no 'format' line", line=1)
    if vertices < 0:
        raise DatasetFormatError(path, "the PLY header has no 'element vertex' line", line=1)
    names = [n for n, _ in props]
    for axis in ("x", "y", "z"):
        if axis not in names:
            raise DatasetFormatError(path, f"vertices have no '{axis}' property", line=1)
    if len(set(names)) != len(names):
        raise DatasetFormatError(path, "a vertex property is declared twice", line=1)
    present = [c in names for c in _COLOURS]
    if any(present) and not all(present):
        raise DatasetFormatError(path, "vertex colours need red, green and blue", line=1)
    return fmt, vertices, props, stop, len(lines)


def read_ply(path: Path) -> PlyCloud:
    """A PLY point cloud with optional colours and part numbers (see the module doc)."""
    data = path.read_bytes()
    fmt, n, props, start, header_lines = _header(path, data)
    names = [name for name, _ in props]
    if fmt == "ascii":
        try:
            body = data[start:].decode("ascii")
        except UnicodeDecodeError:
            raise DatasetFormatError(path, "the ASCII PLY body is not ASCII text") from None
        values = np.empty((n, len(props)), dtype=np.float64)
        line_of: list[int] = []
        taken = 0
        for offset, raw in enumerate(body.splitlines()):
            if taken == n:
                if raw.strip():
                    raise DatasetFormatError(
                        path, f"more than {n} vertices", line=header_lines + offset + 1
                    )
                continue
            fields = raw.split()
            if not fields:
                continue
            try:
                if len(fields) != len(props):
                    raise ValueError
                values[taken] = [float(f) for f in fields]
                line_of.append(header_lines + offset + 1)
            except ValueError:
                raise DatasetFormatError(
                    path,
                    f"expected {len(props)} numbers ({' '.join(names)}), got {raw.strip()[:80]!r}",
                    line=header_lines + offset + 1,
                ) from None
            taken += 1
        if taken < n:
            raise DatasetFormatError(
                path, f"the header declares {n} vertices, the body holds {taken}"
            )
        columns = {name: values[:, k] for k, name in enumerate(names)}
    else:
        dtype = np.dtype([(name, _FORMATS[fmt] + code) for name, code in props])
        body_bytes = len(data) - start
        if body_bytes != n * dtype.itemsize:
            raise DatasetFormatError(
                path,
                f"{n} vertices of {dtype.itemsize} bytes need {n * dtype.itemsize} bytes, "
                f"the file holds {body_bytes} after its header",
            )
        table = np.frombuffer(data, dtype=dtype, count=n, offset=start)
        columns = {name: table[name] for name in names}
        line_of = []
    return _cloud(path, columns, line_of)


def _cloud(path: Path, columns: Mapping[str, NDArray[np.generic]], line_of: list[int]) -> PlyCloud:
    def fail(row: int, message: str) -> DatasetFormatError:
        if line_of:
            return DatasetFormatError(path, message, line=line_of[row])
        return DatasetFormatError(path, f"vertex {row}: {message}")

    xyz = np.column_stack([np.asarray(columns[a], dtype=np.float64) for a in "xyz"])
    bad = np.flatnonzero(~np.all(np.isfinite(xyz), axis=1))
    if bad.size:
        raise fail(int(bad[0]), "non-finite coordinate")
    rgb = None
    if "red" in columns:
        raw = np.column_stack([np.asarray(columns[c], dtype=np.float64) for c in _COLOURS])
        bad = np.flatnonzero(np.any((raw < 0) | (raw > 255) | (raw % 1 != 0), axis=1))
        if bad.size:
            raise fail(int(bad[0]), "colours red, green, blue must be whole numbers 0..255")
        rgb = raw.astype(np.uint8)
    part = None
    if PART_PROPERTY in columns:
        raw_part = np.asarray(columns[PART_PROPERTY], dtype=np.float64)
        bad = np.flatnonzero((raw_part < 0) | (raw_part % 1 != 0))
        if bad.size:
            raise fail(int(bad[0]), "'part' must be a whole number >= 0")
        part = raw_part.astype(np.int64)
    return PlyCloud(xyz, rgb, part)


def ply_bytes(
    xyz: NDArray[np.float64],
    rgb: NDArray[np.uint8] | None = None,
    part: NDArray[np.int64] | None = None,
    *,
    comment: str | None = None,
) -> bytes:
    """Binary little-endian PLY of ``xyz`` (N, 3), float32 where exact (else float64)."""
    xyz = np.asarray(xyz, dtype=np.float64)
    n = len(xyz)
    exact = np.array_equal(xyz.astype(np.float32).astype(np.float64), xyz)
    coord = ("<f4", "float") if exact else ("<f8", "double")
    fields = [(a, coord[0]) for a in "xyz"]
    header = ["ply", "format binary_little_endian 1.0"]
    if comment:
        header.append(f"comment {comment}")
    header += [f"element vertex {n}"] + [f"property {coord[1]} {a}" for a in "xyz"]
    if rgb is not None:
        fields += [(c, "u1") for c in _COLOURS]
        header += [f"property uchar {c}" for c in _COLOURS]
    if part is not None:
        wide = n > 0 and int(np.max(part)) > 255
        fields.append((PART_PROPERTY, "<u2" if wide else "u1"))
        header.append(f"property {'ushort' if wide else 'uchar'} {PART_PROPERTY}")
    header.append("end_header")
    table = np.empty(n, dtype=fields)
    for k, a in enumerate("xyz"):
        table[a] = xyz[:, k]
    if rgb is not None:
        for k, c in enumerate(_COLOURS):
            table[c] = rgb[:, k]
    if part is not None:
        table[PART_PROPERTY] = part
    buffer = io.BytesIO()
    buffer.write(("\n".join(header) + "\n").encode("ascii"))
    buffer.write(table.tobytes())
    return buffer.getvalue()
