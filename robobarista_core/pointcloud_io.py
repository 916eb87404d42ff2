"""Scene point clouds in and out: PLY, PCD and x,y,z[,r,g,b] text, as bytes or files.

An admin brings a new appliance in as a scan: a PLY (ascii, binary little- or
big-endian), a PCD v0.7 (DATA ascii, binary or binary_compressed — PCL's default for
saved Kinect frames) or a text file of ``x,y,z[,r,g,b]`` lines. :func:`read_cloud`
reads any of them into a :class:`ScannedCloud`; :func:`encode_cloud` and
:func:`write_cloud` write the same formats (round trips are exact for float32 data).

Reading follows the point-cloud tools: points with a NaN or infinite coordinate
(the invalid pixels of an organized depth frame) are dropped and counted (or, on
request, refused as an error naming the first of them). Anything
else that is wrong — a broken or lying header, truncated data, wrong columns, an
unsupported field type, a corrupt LZF stream, no valid point at all, more points or
bytes than the caller's limit — raises one :class:`~robobarista_core.errors.PointCloudFormatError`
whose ``problem`` says the kind of fault and whose message says where (the line of
text data or headers, the byte offset and point or element of binary data). No other
exception escapes for any input bytes.

Formats, as read:

- **PLY**: the ``vertex`` element's ``x y z`` (float or double), optional
  ``red green blue`` (integers 0..255, or float/double 0..1); the other scalar vertex
  properties (normals, a label...) come back by name in ``ScannedCloud.properties``, in
  their declared type (ascii values must fit it); other elements (faces, edges, ...)
  are skipped, list properties included, and must be complete.
- **PCD v0.7**: ``FIELDS x y z`` (TYPE F, SIZE 4 or 8, COUNT 1) with an optional
  ``rgb`` or ``rgba`` (SIZE 4, packed ``0x00RRGGBB`` / ``0xAARRGGBB`` in the bits of a
  float32 or a uint32); other fields (and PCL's ``_`` padding) are skipped with their
  SIZE × COUNT; ``WIDTH × HEIGHT`` organized clouds keep their shape and the index of
  each kept pixel; ``VIEWPOINT`` is read. binary_compressed data is PCL's: the
  compressed and uncompressed sizes (uint32 little-endian), then one LZF stream of the
  fields column by column (all x, then all y, ...).
- **Text**: one point a line, ``x,y,z`` or ``x,y,z,r,g,b``, separated by commas or by
  whitespace, colours whole numbers 0..255; one header line (e.g. ``x,y,z,r,g,b`` or
  CloudCompare's ``//X,Y,Z,R,G,B``) may come first; blank lines are skipped.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from types import MappingProxyType
from typing import Literal, Required, TypedDict, Unpack

import lzf  # python-neo-lzf: liblzf, the same LZF that PCL vendors
import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from robobarista_core.errors import CloudProblem, PointCloudFormatError

#: Default limit on the points a file may declare (a 640×480 frame is 307 200).
DEFAULT_MAX_POINTS = 10_000_000
#: Default limit on the bytes of a file, and of its decompressed data.
DEFAULT_MAX_BYTES = 512 * 1024 * 1024
#: A header (PLY or PCD) must end within this many bytes of the start of the file.
MAX_HEADER_BYTES = 64 * 1024

FloatArray = NDArray[np.float64]
ColourArray = NDArray[np.uint8]
#: What :func:`read_cloud` does with a point whose coordinates are not all finite.
InvalidPoints = Literal["drop", "refuse"]


class CloudFormat(StrEnum):
    """A file format and encoding that :func:`read_cloud` reads and :func:`encode_cloud` writes."""

    PLY_ASCII = "ply_ascii"
    PLY_BINARY_LITTLE_ENDIAN = "ply_binary_little_endian"
    PLY_BINARY_BIG_ENDIAN = "ply_binary_big_endian"
    PCD_ASCII = "pcd_ascii"
    PCD_BINARY = "pcd_binary"
    PCD_BINARY_COMPRESSED = "pcd_binary_compressed"
    XYZRGB_TEXT = "xyzrgb_text"


@dataclass(frozen=True)
class Viewpoint:
    """The acquisition viewpoint of a PCD file: sensor ``origin`` (x, y, z) in metres and
    ``rotation`` as a unit quaternion in this project's (x, y, z, w) order (PCD files
    store it as qw qx qy qz)."""

    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True, eq=False)
class ScannedCloud:
    """The valid points of a scene point-cloud file.

    ``points``: (N, 3) float64 metres, N >= 1, all finite (read-only).
    ``colours``: (N, 3) uint8 r, g, b, or None when the file has no colours.
    ``dropped``: how many points of the file were dropped as invalid (NaN or ±inf).
    ``organized_shape``: (width, height) of an organized cloud (PCD with HEIGHT > 1), else None.
    ``pixel_indices``: for an organized cloud, (N,) int64 row-major index
    (``row * width + column``) of each kept point in the frame; else None.
    ``format``: what was read. ``viewpoint``: a PCD file's VIEWPOINT, else None.
    ``properties``: a PLY file's other scalar vertex properties, name → (N,) array of the
    declared type (native byte order, read-only), in header order; empty for other formats.
    ``downsampled_from``: when the file held more valid points than the reader was asked to
    keep (``keep_points``), how many it held (the points are a uniform random subset of
    them, in file order); else None.
    """

    points: FloatArray
    colours: ColourArray | None
    dropped: int
    organized_shape: tuple[int, int] | None
    format: CloudFormat
    viewpoint: Viewpoint | None = None
    pixel_indices: NDArray[np.int64] | None = None
    properties: Mapping[str, NDArray[np.generic]] = dataclasses.field(
        default_factory=lambda: MappingProxyType({})
    )
    downsampled_from: int | None = None

    def __len__(self) -> int:
        return int(self.points.shape[0])


# --------------------------------------------------------------------------- reading


def read_cloud(
    source: bytes | bytearray | memoryview | str | os.PathLike[str],
    *,
    max_points: int = DEFAULT_MAX_POINTS,
    max_bytes: int = DEFAULT_MAX_BYTES,
    invalid_points: InvalidPoints = "drop",
    keep_points: int | None = None,
) -> ScannedCloud:
    """Read a scene point cloud from its bytes, or from a file path (``str`` or ``Path``).

    The format is told from the content (``ply`` magic, PCD header keywords, else
    ``x,y,z[,r,g,b]`` text), not from the file name. ``max_points`` bounds the points a
    file may declare or hold, ``max_bytes`` the size of the file and of its decompressed
    data; both are checked before anything large is allocated. ``invalid_points``:
    ``"drop"`` (the default) drops and counts the points with a NaN or infinite
    coordinate; ``"refuse"`` raises for the first of them (``BAD_VALUE``, naming its line
    or its index), for files that must hold exactly their points. ``keep_points``: at
    most this many valid points are kept, a uniform random subset in file order
    (deterministic: the same file gives the same points; see :func:`sample_sizes`), and
    ``downsampled_from`` says how many there were. (This reader holds the whole file;
    :mod:`robobarista_core.pointcloud_sampling` reads a large binary PLY in chunks.)

    Raises :class:`PointCloudFormatError` for every malformed input or exceeded limit;
    ``FileNotFoundError``/``OSError`` only for a path that cannot be read.
    """
    limits = _Limits(max_points, max_bytes, invalid_points, keep_points)
    if isinstance(source, bytes | bytearray | memoryview):
        return _read_bytes(bytes(source), limits)
    path = Path(source)
    size = path.stat().st_size
    if size > max_bytes:
        raise PointCloudFormatError(
            CloudProblem.TOO_LARGE,
            f"the file has {size} bytes, over the limit of {max_bytes}",
            source=str(path),
        )
    try:
        return _read_bytes(path.read_bytes(), limits)
    except PointCloudFormatError as error:
        raise error.with_source(str(path)) from None


def detect_format_family(data: bytes) -> Literal["ply", "pcd", "text"]:
    """Which reader a file's bytes go to: ``ply`` (magic line), ``pcd`` (its first line
    that is not a ``#`` comment starts with a PCD keyword), else ``text``."""
    if data[:4] in (b"ply\n", b"ply\r"):
        return "ply"
    for raw in data[:MAX_HEADER_BYTES].split(b"\n", 64)[:64]:
        line = raw.strip()
        if not line or line.startswith(b"#"):
            continue
        keyword = line.split()[0]
        return "pcd" if keyword in _PCD_KEYWORDS else "text"
    return "text"


@dataclass(frozen=True)
class _Limits:
    """What a reader accepts: :func:`read_cloud`'s keywords."""

    max_points: int
    max_bytes: int
    invalid_points: InvalidPoints
    keep_points: int | None = None


#: The seed of the random subset of a downsampled file (the same file, the same points).
SAMPLE_SEED = 0


def sample_sizes(valid_counts: Sequence[int], keep: int) -> NDArray[np.int64]:
    """How many of each chunk's valid points a uniform subset of ``keep`` of them all takes
    (proportional to each chunk's count, summing to ``min(keep, total)``)."""
    counts = np.asarray(valid_counts, dtype=np.int64)
    total = int(counts.sum())
    if total <= keep:
        return counts
    ends = np.cumsum(counts)
    quota = (ends * keep) // total  # exact integers: floor(keep * end / total)
    return np.diff(quota, prepend=0).astype(np.int64)


def sample_rows(valid: NDArray[np.bool_], size: int, rng: np.random.Generator) -> NDArray[np.bool_]:
    """``valid`` with only ``size`` of its True rows left True, chosen uniformly."""
    rows = np.flatnonzero(valid)
    if size >= len(rows):
        return valid
    chosen = np.zeros_like(valid)
    chosen[rows[rng.choice(len(rows), size, replace=False)]] = True
    return chosen


def _read_bytes(data: bytes, limits: _Limits) -> ScannedCloud:
    max_bytes = limits.max_bytes
    if len(data) > max_bytes:
        raise PointCloudFormatError(
            CloudProblem.TOO_LARGE, f"the file has {len(data)} bytes, over the limit of {max_bytes}"
        )
    if not data.strip():
        raise PointCloudFormatError(CloudProblem.NO_VALID_POINT, "the file is empty")
    family = detect_format_family(data)
    # Floating-point conditions are data, not faults: a value over float32's range in a
    # float property reads as inf, a signalling NaN as NaN; both are dropped as invalid.
    with np.errstate(all="ignore"):
        if family == "ply":
            return _read_ply(data, limits)
        if family == "pcd":
            return _read_pcd(data, limits)
        return _read_text(data, limits)


def _finish(
    xyz: FloatArray,
    rgb: ColourArray | None,
    fmt: CloudFormat,
    limits: _Limits,
    *,
    numbers: Sequence[int] | None = None,
    element: str = "point",
    organized_shape: tuple[int, int] | None = None,
    viewpoint: Viewpoint | None = None,
    properties: Mapping[str, NDArray[np.generic]] | None = None,
) -> ScannedCloud:
    """Drop (or refuse, naming the line in ``numbers`` or the ``element`` index) the
    points with a non-finite coordinate; the read-only result."""
    valid = _valid_rows(xyz)
    kept = int(np.count_nonzero(valid))
    if limits.invalid_points == "refuse" and kept < len(xyz):
        index = int(np.argmin(valid))
        message = "a NaN or infinite coordinate: " + ", ".join(f"{v:g}" for v in xyz[index])
        if numbers is not None:
            raise PointCloudFormatError(CloudProblem.BAD_VALUE, message, line=numbers[index])
        raise PointCloudFormatError(CloudProblem.BAD_VALUE, message, element=f"{element} {index}")
    if kept == 0:
        what = "no point" if len(xyz) == 0 else f"all {len(xyz)} points are NaN or infinite"
        raise PointCloudFormatError(CloudProblem.NO_VALID_POINT, f"no valid point: {what}")
    downsampled_from = None
    if limits.keep_points is not None and kept > limits.keep_points:
        rng = np.random.default_rng(SAMPLE_SEED)
        valid = sample_rows(valid, limits.keep_points, rng)
        downsampled_from, kept = kept, limits.keep_points
    all_valid = kept == len(xyz)
    points = np.ascontiguousarray(xyz if all_valid else xyz[valid], dtype=np.float64)
    colours = None
    if rgb is not None:
        colours = np.ascontiguousarray(rgb if all_valid else rgb[valid], dtype=np.uint8)
        colours.setflags(write=False)
    points.setflags(write=False)
    pixels = None
    if organized_shape is not None:
        pixels = np.flatnonzero(valid).astype(np.int64)
        pixels.setflags(write=False)
    kept_properties: dict[str, NDArray[np.generic]] = {}
    for name, values in (properties or {}).items():
        column = np.ascontiguousarray(values if all_valid else values[valid])
        column.setflags(write=False)
        kept_properties[name] = column
    return ScannedCloud(
        points=points,
        colours=colours,
        dropped=len(xyz) - (kept if downsampled_from is None else downsampled_from),
        organized_shape=organized_shape,
        format=fmt,
        viewpoint=viewpoint,
        pixel_indices=pixels,
        properties=MappingProxyType(kept_properties),
        downsampled_from=downsampled_from,
    )


def _valid_rows(xyz: FloatArray) -> NDArray[np.bool_]:
    """(N,) True where a point's three coordinates are finite."""
    return np.asarray(np.isfinite(xyz).all(axis=1), dtype=np.bool_)


def _check_point_limit(count: int, max_points: int, *, line: int | None = None) -> None:
    if count > max_points:
        raise PointCloudFormatError(
            CloudProblem.TOO_LARGE,
            f"{count} points, over the limit of {max_points}",
            line=line,
        )


def _header_end(data: bytes, marker: bytes, what: str) -> tuple[list[str], int]:
    """The header's lines (decoded, ``\\r`` stripped) up to and including the line that
    starts with ``marker``, and the byte offset just after it."""
    offset = 0
    lines: list[str] = []
    limit = min(len(data), MAX_HEADER_BYTES)
    while offset < limit:
        end = data.find(b"\n", offset, limit)
        if end < 0:
            break
        raw = data[offset:end].rstrip(b"\r")
        try:
            line = raw.decode("ascii")
        except UnicodeDecodeError:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER,
                f"the {what} header holds a byte that is not ASCII",
                line=len(lines) + 1,
            ) from None
        lines.append(line)
        offset = end + 1
        if line.split(None, 1)[:1] == [marker.decode()]:
            return lines, offset
    if len(data) > MAX_HEADER_BYTES:
        message = f"no '{marker.decode()}' line within the first {MAX_HEADER_BYTES} bytes"
    else:
        message = f"the {what} header never ends: no '{marker.decode()}' line"
    raise PointCloudFormatError(CloudProblem.BROKEN_HEADER, message, line=len(lines) + 1)


def _decode_text(data: bytes, start: int = 0) -> str:
    try:
        text = data[start:].decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[: start + error.start].count(b"\n") + 1
        raise PointCloudFormatError(
            CloudProblem.BAD_VALUE,
            "not text: a byte that is not UTF-8 in the data",
            line=line,
            offset=start + error.start,
        ) from None
    return text.removeprefix("\ufeff")


def _numbered_lines(text: str, first_number: int) -> tuple[list[str], list[int]]:
    """The non-blank lines of ``text`` and their 1-based line numbers in the file."""
    lines: list[str] = []
    numbers: list[int] = []
    for number, line in enumerate(text.splitlines(), start=first_number):
        if line.strip():
            lines.append(line)
            numbers.append(number)
    return lines, numbers


def _parse_rows(
    lines: Sequence[str], numbers: Sequence[int], width: int, delimiter: str | None, what: str
) -> FloatArray:
    """(len(lines), width) float64 of whitespace- or ``delimiter``-separated numbers.

    numpy's C parser reads them; when it fails, bisection with the same parser finds the
    first offending line, to name it.
    """
    rows = _try_rows(lines, width, delimiter)
    if rows is not None:
        return rows
    low, high = 0, len(lines)  # the first bad line lies in [low, high)
    while high - low > 1:
        middle = (low + high) // 2
        if _try_rows(lines[low:middle], width, delimiter) is None:
            high = middle
        else:
            low = middle
    tokens = lines[low].split(delimiter)
    if len(tokens) != width:
        raise PointCloudFormatError(
            CloudProblem.BAD_COLUMNS,
            f"{len(tokens)} values where {what} needs {width}",
            line=numbers[low],
        )
    raise PointCloudFormatError(
        CloudProblem.BAD_VALUE,
        f"a value that is not a number in {lines[low].strip()[:80]!r}",
        line=numbers[low],
    )


def _try_rows(lines: Sequence[str], width: int, delimiter: str | None) -> FloatArray | None:
    if not lines:
        return np.empty((0, width))
    try:
        rows = np.loadtxt(lines, delimiter=delimiter, dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    return rows if rows.shape == (len(lines), width) else None


def _check_integers(
    values: FloatArray,
    low: float,
    high: float,
    what: str,
    *,
    numbers: Sequence[int] | None = None,
    element: str = "point",
    rows: NDArray[np.bool_] | None = None,
) -> None:
    """Raise if a value of ``values`` (rows selected by ``rows``) is not a whole number
    in [low, high]; name the line (``numbers``) or the ``element`` index."""
    bad = ~((values >= low) & (values <= high) & (values == np.floor(values)))
    if values.ndim > 1:
        bad = bad.any(axis=1)
    if rows is not None:
        bad &= rows
    if not bad.any():
        return
    index = int(np.argmax(bad))
    value = values[index]
    text = ", ".join(f"{v:g}" for v in value) if isinstance(value, np.ndarray) else f"{value:g}"
    message = f"{what} must be whole numbers {low:g}..{high:g}; found {text}"
    if numbers is not None:
        raise PointCloudFormatError(CloudProblem.BAD_VALUE, message, line=numbers[index])
    raise PointCloudFormatError(CloudProblem.BAD_VALUE, message, element=f"{element} {index}")


# --------------------------------------------------------------------------- text


def _read_text(data: bytes, limits: _Limits) -> ScannedCloud:
    text = _decode_text(data)
    lines, numbers = _numbered_lines(text, 1)
    if lines and not _starts_with_number(lines[0]):
        lines, numbers = lines[1:], numbers[1:]  # the header line
    if not lines:
        raise PointCloudFormatError(CloudProblem.NO_VALID_POINT, "no valid point: no data line")
    _check_point_limit(len(lines), limits.max_points, line=numbers[-1])
    delimiter = "," if "," in lines[0] else None
    width = len(lines[0].split(delimiter))
    if width not in (3, 6):
        raise PointCloudFormatError(
            CloudProblem.BAD_COLUMNS,
            f"{width} values; each line holds x,y,z or x,y,z,r,g,b",
            line=numbers[0],
        )
    rows = _parse_rows(lines, numbers, width, delimiter, "an x,y,z[,r,g,b] line")
    xyz = rows[:, :3]
    rgb = None
    if width == 6:
        valid = _valid_rows(xyz)
        _check_integers(rows[:, 3:], 0, 255, "colours r,g,b", numbers=numbers, rows=valid)
        rgb = np.where(valid[:, None], rows[:, 3:], 0).astype(np.uint8)
    return _finish(xyz, rgb, CloudFormat.XYZRGB_TEXT, limits, numbers=numbers)


def _starts_with_number(line: str) -> bool:
    tokens = line.replace(",", " ").split(None, 1)
    if not tokens:  # separators only
        return False
    try:
        float(tokens[0])
    except ValueError:
        return False
    return True


# --------------------------------------------------------------------------- PLY

_PLY_TYPES: dict[str, str] = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_PLY_FORMATS = {
    "ascii": CloudFormat.PLY_ASCII,
    "binary_little_endian": CloudFormat.PLY_BINARY_LITTLE_ENDIAN,
    "binary_big_endian": CloudFormat.PLY_BINARY_BIG_ENDIAN,
}
_COLOUR_NAMES = (("red", "green", "blue"), ("diffuse_red", "diffuse_green", "diffuse_blue"))


@dataclass(frozen=True)
class _PlyProperty:
    name: str
    dtype: str  # numpy kind+size of a scalar, or of a list's items
    count_dtype: str | None = None  # the list's count type; None for a scalar


@dataclass(frozen=True)
class _PlyElement:
    name: str
    count: int
    properties: tuple[_PlyProperty, ...]
    line: int

    @property
    def has_lists(self) -> bool:
        return any(p.count_dtype is not None for p in self.properties)

    @property
    def record_size(self) -> int:
        """Bytes of one record (elements without list properties only)."""
        return sum(int(p.dtype[1:]) for p in self.properties)


def _parse_ply_header(lines: list[str]) -> tuple[CloudFormat, list[_PlyElement]]:
    fmt: CloudFormat | None = None
    elements: list[tuple[str, int, list[_PlyProperty], int]] = []
    for number, raw in enumerate(lines, start=1):
        tokens = raw.split()
        if number == 1 or not tokens or tokens[0] in ("comment", "obj_info", "end_header"):
            continue
        keyword = tokens[0]
        if keyword == "format":
            if len(tokens) != 3 or tokens[1] not in _PLY_FORMATS:
                raise PointCloudFormatError(
                    CloudProblem.BROKEN_HEADER,
                    f"'{raw.strip()}': the format is ascii, binary_little_endian or "
                    "binary_big_endian, then a version",
                    line=number,
                )
            fmt = _PLY_FORMATS[tokens[1]]
        elif keyword == "element":
            if len(tokens) != 3 or not tokens[2].isdigit():
                raise PointCloudFormatError(
                    CloudProblem.BROKEN_HEADER,
                    f"'{raw.strip()}': an element line is 'element NAME COUNT'",
                    line=number,
                )
            elements.append((tokens[1], int(tokens[2]), [], number))
        elif keyword == "property":
            if not elements:
                raise PointCloudFormatError(
                    CloudProblem.BROKEN_HEADER, "a property before any element", line=number
                )
            elements[-1][2].append(_parse_ply_property(tokens, raw, number))
        else:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER, f"unknown header line '{raw.strip()}'", line=number
            )
    if fmt is None:
        raise PointCloudFormatError(CloudProblem.BROKEN_HEADER, "no 'format' line", line=2)
    return fmt, [_PlyElement(n, c, tuple(p), line) for n, c, p, line in elements]


def _parse_ply_property(tokens: list[str], raw: str, number: int) -> _PlyProperty:
    if len(tokens) == 5 and tokens[1] == "list":
        count_type, item_type, name = tokens[2], tokens[3], tokens[4]
        if count_type not in _PLY_TYPES or _PLY_TYPES[count_type][0] == "f":
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER,
                f"'{raw.strip()}': a list's count type must be an integer type",
                line=number,
            )
        if item_type not in _PLY_TYPES:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER,
                f"'{raw.strip()}': unknown type '{item_type}'",
                line=number,
            )
        return _PlyProperty(name, _PLY_TYPES[item_type], _PLY_TYPES[count_type])
    if len(tokens) == 3 and tokens[1] in _PLY_TYPES:
        return _PlyProperty(tokens[2], _PLY_TYPES[tokens[1]])
    raise PointCloudFormatError(
        CloudProblem.BROKEN_HEADER,
        f"'{raw.strip()}': a property line is 'property TYPE NAME' or "
        "'property list COUNT_TYPE ITEM_TYPE NAME' with a known type",
        line=number,
    )


def _ply_colour_columns(vertex: _PlyElement) -> tuple[str, ...] | None:
    """The names of the colour properties (or None), once the vertex properties are
    checked: named once each, scalars, x, y, z float or double."""
    props = {p.name: p for p in vertex.properties}
    if len(props) != len(vertex.properties):
        raise PointCloudFormatError(
            CloudProblem.BROKEN_HEADER,
            "the vertex element names a property twice",
            line=vertex.line,
        )
    listed = next((p.name for p in vertex.properties if p.count_dtype is not None), None)
    if listed is not None:
        raise PointCloudFormatError(
            CloudProblem.BAD_COLUMNS,
            f"vertex property '{listed}' is a list; vertex properties must be scalars",
            line=vertex.line,
        )
    for name in ("x", "y", "z"):
        prop = props.get(name)
        if prop is None:
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS,
                f"the vertex element has no '{name}' property",
                line=vertex.line,
            )
        if prop.count_dtype is not None or prop.dtype[0] != "f":
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS,
                f"vertex property '{name}' must be float or double",
                line=vertex.line,
            )
    colours = None
    for names in _COLOUR_NAMES:
        present = [n for n in names if n in props]
        if not present:
            continue
        if len(present) != 3:
            missing = ", ".join(n for n in names if n not in props)
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS,
                f"vertex colours need {', '.join(names)}; missing {missing}",
                line=vertex.line,
            )
        if any(props[n].count_dtype is not None for n in names):
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS, "vertex colours must be scalars", line=vertex.line
            )
        kinds = {props[n].dtype[0] == "f" for n in names}
        if len(kinds) != 1:
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS,
                "vertex colours mix integer and float types",
                line=vertex.line,
            )
        colours = names
        break
    return colours


def _ply_colours(
    values: FloatArray, float_type: bool, valid: NDArray[np.bool_], *, numbers: Sequence[int] | None
) -> ColourArray:
    """(N, 3) uint8 from integer colours 0..255 or float colours 0..1 (rows of invalid
    points are not checked, and come out 0)."""
    if float_type:
        bad = ~((values >= 0) & (values <= 1)).all(axis=1) & valid
        if bad.any():
            index = int(np.argmax(bad))
            message = "float vertex colours must lie in 0..1; found " + ", ".join(
                f"{v:g}" for v in values[index]
            )
            if numbers is not None:
                raise PointCloudFormatError(CloudProblem.BAD_VALUE, message, line=numbers[index])
            raise PointCloudFormatError(CloudProblem.BAD_VALUE, message, element=f"vertex {index}")
        scaled = np.where(valid[:, None], np.rint(values * 255.0), 0)
        return scaled.astype(np.uint8)
    _check_integers(values, 0, 255, "vertex colours", numbers=numbers, element="vertex", rows=valid)
    return np.where(valid[:, None], values, 0).astype(np.uint8)


def _extra_properties(
    vertex: _PlyElement, colour_names: tuple[str, ...] | None
) -> list[_PlyProperty]:
    """The vertex properties other than x, y, z and the colours (scalars, once checked)."""
    taken = {"x", "y", "z", *(colour_names or ())}
    return [p for p in vertex.properties if p.name not in taken]


def _read_ply(data: bytes, limits: _Limits) -> ScannedCloud:
    lines, body_start = _header_end(data, b"end_header", "PLY")
    fmt, elements = _parse_ply_header(lines)
    vertex_index = next((i for i, e in enumerate(elements) if e.name == "vertex"), None)
    if vertex_index is None:
        raise PointCloudFormatError(
            CloudProblem.BAD_COLUMNS, "no 'vertex' element in the header", line=len(lines)
        )
    vertex = elements[vertex_index]
    _check_point_limit(vertex.count, limits.max_points, line=vertex.line)
    colour_names = _ply_colour_columns(vertex)
    if fmt is CloudFormat.PLY_ASCII:
        return _read_ply_ascii(
            data, body_start, len(lines), elements, vertex_index, colour_names, limits
        )
    return _read_ply_binary(data, body_start, fmt, elements, vertex_index, colour_names, limits)


def _read_ply_ascii(
    data: bytes,
    body_start: int,
    header_lines: int,
    elements: list[_PlyElement],
    vertex_index: int,
    colour_names: tuple[str, ...] | None,
    limits: _Limits,
) -> ScannedCloud:
    text = _decode_text(data, body_start)
    lines, numbers = _numbered_lines(text, header_lines + 1)
    position = 0
    vertex = elements[vertex_index]
    rows: FloatArray | None = None
    for index, element in enumerate(elements):
        end = position + element.count
        if end > len(lines):
            last = numbers[-1] if numbers else header_lines
            raise PointCloudFormatError(
                CloudProblem.TRUNCATED,
                f"the header declares {element.count} '{element.name}' lines but the data "
                f"ends after {len(lines) - position}",
                line=last,
            )
        if index == vertex_index:
            rows = _parse_rows(
                lines[position:end],
                numbers[position:end],
                len(vertex.properties),
                None,
                "a vertex line",
            )
        position = end
    if position != len(lines):
        raise PointCloudFormatError(
            CloudProblem.HEADER_MISMATCH,
            f"data continues after the elements the header declares "
            f"({len(lines) - position} more lines)",
            line=numbers[position],
        )
    assert rows is not None
    columns = {p.name: i for i, p in enumerate(vertex.properties)}
    dtypes = {p.name: p.dtype for p in vertex.properties}
    xyz = np.empty((len(rows), 3))
    for axis, name in enumerate("xyz"):
        column = rows[:, columns[name]]
        # a float property holds float32 values: round as a binary file would
        xyz[:, axis] = column.astype(np.float32) if dtypes[name] == "f4" else column
    rgb = None
    vertex_numbers = numbers[sum(e.count for e in elements[:vertex_index]) :]
    valid = _valid_rows(xyz)
    if colour_names is not None:
        values = rows[:, [columns[n] for n in colour_names]]
        float_type = dtypes[colour_names[0]][0] == "f"
        rgb = _ply_colours(values, float_type, valid, numbers=vertex_numbers)
    properties: dict[str, NDArray[np.generic]] = {}
    for prop in _extra_properties(vertex, colour_names):
        column = rows[:, columns[prop.name]]
        if prop.dtype[0] != "f":  # an integer type: the text must hold one that fits it
            info = np.iinfo(prop.dtype)
            what = f"vertex property '{prop.name}'"
            _check_integers(column, info.min, info.max, what, numbers=vertex_numbers, rows=valid)
            column = np.where(valid, column, 0)
        properties[prop.name] = column.astype(prop.dtype)
    return _finish(
        xyz,
        rgb,
        CloudFormat.PLY_ASCII,
        limits,
        numbers=vertex_numbers,
        properties=properties,
    )


def _read_ply_binary(
    data: bytes,
    body_start: int,
    fmt: CloudFormat,
    elements: list[_PlyElement],
    vertex_index: int,
    colour_names: tuple[str, ...] | None,
    limits: _Limits,
) -> ScannedCloud:
    order = "<" if fmt is CloudFormat.PLY_BINARY_LITTLE_ENDIAN else ">"
    buffer = np.frombuffer(data, dtype=np.uint8)
    offset = body_start
    vertices: NDArray[np.void] | None = None
    for index, element in enumerate(elements):
        if element.has_lists:
            offset = _skip_list_element(buffer, offset, element, order)
        else:
            size = element.record_size * element.count
            if offset + size > len(data):
                raise _truncated_records(
                    element.name, element.count, element.record_size, len(data) - offset, len(data)
                )
            if index == vertex_index:
                dtype = np.dtype([(p.name, order + p.dtype) for p in element.properties])
                vertices = np.frombuffer(data, dtype=dtype, count=element.count, offset=offset)
            offset += size
    if offset != len(data):
        raise _trailing_bytes(len(data) - offset, offset, "the elements the header declares")
    assert vertices is not None
    xyz = _coordinates(vertices, ("x", "y", "z"))
    rgb = None
    if colour_names is not None:
        values = np.stack([vertices[n].astype(np.float64) for n in colour_names], axis=1)
        valid = _valid_rows(xyz)
        float_type = vertices.dtype[colour_names[0]].kind == "f"
        rgb = _ply_colours(values, float_type, valid, numbers=None)
    properties: dict[str, NDArray[np.generic]] = {
        prop.name: vertices[prop.name].astype(prop.dtype)  # native byte order, a copy
        for prop in _extra_properties(elements[vertex_index], colour_names)
    }
    return _finish(xyz, rgb, fmt, limits, element="vertex", properties=properties)


def _truncated_records(
    what: str, count: int, record_size: int, available: int, end: int
) -> PointCloudFormatError:
    """The error for ``count`` binary records of ``record_size`` bytes that do not fit in
    the ``available`` bytes before the file's ``end``."""
    have = available // record_size if record_size else 0
    return PointCloudFormatError(
        CloudProblem.TRUNCATED,
        f"the header declares {count} '{what}' records of {record_size} bytes; "
        f"the data ends after {have}",
        offset=end,
        element=f"{what} {have}",
    )


def _trailing_bytes(extra: int, offset: int, what: str) -> PointCloudFormatError:
    return PointCloudFormatError(
        CloudProblem.HEADER_MISMATCH, f"{extra} bytes follow {what}", offset=offset
    )


def _coordinates(records: NDArray[np.void], names: tuple[str, ...]) -> FloatArray:
    """(N, 3) float64 of the named fields of binary records (any float type, any order)."""
    xyz = np.empty((len(records), 3))
    for axis, name in enumerate(names):
        xyz[:, axis] = records[name]
    return xyz


def _skip_list_element(
    buffer: NDArray[np.uint8], offset: int, element: _PlyElement, order: str
) -> int:
    """The offset after ``element``'s records (with list properties), checked to lie in
    the buffer."""
    n = len(element.properties)
    sizes = np.empty(n, dtype=np.int64)
    count_sizes = np.zeros(n, dtype=np.int64)
    count_signed = np.zeros(n, dtype=np.bool_)
    for i, prop in enumerate(element.properties):
        sizes[i] = int(prop.dtype[1:])
        if prop.count_dtype is not None:
            count_sizes[i] = int(prop.count_dtype[1:])
            count_signed[i] = prop.count_dtype[0] == "i"
    end, record = _walk_records(
        buffer, offset, element.count, sizes, count_sizes, count_signed, order == ">"
    )
    if end == -1:
        raise PointCloudFormatError(
            CloudProblem.TRUNCATED,
            f"the data ends inside '{element.name}' record {record} of {element.count}",
            offset=len(buffer),
            element=f"{element.name} {record}",
        )
    if end == -2:
        raise PointCloudFormatError(
            CloudProblem.BAD_VALUE,
            f"a negative list length in '{element.name}' record {record}",
            element=f"{element.name} {record}",
        )
    return int(end)


@numba.njit(cache=True, nogil=True)
def _walk_records(
    buffer: NDArray[np.uint8],
    offset: int,
    count: int,
    sizes: NDArray[np.int64],
    count_sizes: NDArray[np.int64],
    count_signed: NDArray[np.bool_],
    big_endian: bool,
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Walk ``count`` binary PLY records from ``offset``; property i is a scalar of
    ``sizes[i]`` bytes, or (``count_sizes[i]`` > 0) a list: a count then that many
    items of ``sizes[i]`` bytes. (end offset, -1) on success; (-1, record) when the
    buffer ends inside a record; (-2, record) for a negative count."""
    n = len(buffer)
    for record in range(count):
        for i in range(len(sizes)):
            width = count_sizes[i]
            if width == 0:
                offset += sizes[i]
                continue
            if offset + width > n:
                return -1, record
            value = np.int64(0)
            for b in range(width):
                byte = buffer[offset + (b if big_endian else width - 1 - b)]
                value = (value << 8) | np.int64(byte)
            if count_signed[i] and value >= (np.int64(1) << (8 * width - 1)):
                return -2, record
            offset += width + value * sizes[i]
        if offset > n:
            return -1, record
    return offset, -1


# --------------------------------------------------------------------------- PCD

_PCD_KEYWORDS = {
    b"VERSION",
    b"FIELDS",
    b"COLUMNS",
    b"SIZE",
    b"TYPE",
    b"COUNT",
    b"WIDTH",
    b"HEIGHT",
    b"VIEWPOINT",
    b"POINTS",
    b"DATA",
}
_PCD_DATA = {
    "ascii": CloudFormat.PCD_ASCII,
    "binary": CloudFormat.PCD_BINARY,
    "binary_compressed": CloudFormat.PCD_BINARY_COMPRESSED,
}
_PCD_COLOUR_FIELDS = ("rgb", "rgba")


@dataclass(frozen=True)
class _PcdField:
    name: str
    size: int
    type: str  # I, U or F
    count: int

    @property
    def dtype(self) -> str:
        kind = {"I": "i", "U": "u", "F": "f"}[self.type]
        return f"<{kind}{self.size}"

    @property
    def bytes(self) -> int:
        return self.size * self.count


@dataclass(frozen=True)
class _PcdHeader:
    fields: tuple[_PcdField, ...]
    width: int
    height: int
    points: int
    data: CloudFormat
    viewpoint: Viewpoint | None
    lines: int


def _pcd_ints(tokens: list[str], key: str, number: int) -> list[int]:
    try:
        values = [int(t) for t in tokens]
    except ValueError:
        raise PointCloudFormatError(
            CloudProblem.BROKEN_HEADER, f"{key} takes whole numbers", line=number
        ) from None
    if any(v < 0 for v in values):
        raise PointCloudFormatError(
            CloudProblem.BROKEN_HEADER, f"{key} takes numbers >= 0", line=number
        )
    return values


def _parse_pcd_header(lines: list[str]) -> _PcdHeader:
    seen: dict[str, tuple[list[str], int]] = {}
    for number, raw in enumerate(lines, start=1):
        tokens = raw.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        key = "FIELDS" if tokens[0] == "COLUMNS" else tokens[0]
        if key.encode() not in _PCD_KEYWORDS:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER, f"unknown header line '{raw.strip()}'", line=number
            )
        if key in seen:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER, f"{key} is given twice", line=number
            )
        seen[key] = (tokens[1:], number)
    last = len(lines)
    for key in ("FIELDS", "SIZE", "TYPE", "DATA"):
        if key not in seen:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER, f"the PCD header has no {key} line", line=last
            )
    names, names_line = seen["FIELDS"]
    if not names:
        raise PointCloudFormatError(CloudProblem.BROKEN_HEADER, "FIELDS is empty", line=names_line)
    per_field: dict[str, list[str]] = {}
    for key in ("SIZE", "TYPE", "COUNT"):
        if key not in seen:
            continue
        values, number = seen[key]
        if len(values) != len(names):
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER,
                f"{key} has {len(values)} values for {len(names)} FIELDS",
                line=number,
            )
        per_field[key] = values
    sizes = _pcd_ints(per_field["SIZE"], "SIZE", seen["SIZE"][1])
    counts = (
        _pcd_ints(per_field["COUNT"], "COUNT", seen["COUNT"][1])
        if "COUNT" in per_field
        else [1] * len(names)
    )
    fields = []
    for name, size, kind, count in zip(names, sizes, per_field["TYPE"], counts, strict=True):
        if kind not in ("I", "U", "F") or size not in (1, 2, 4, 8) or (kind == "F" and size < 4):
            line = seen["TYPE"][1] if kind not in ("I", "U", "F") else seen["SIZE"][1]
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS,
                f"field '{name}' has an unsupported type {kind} of size {size} "
                "(TYPE is I, U or F; SIZE 1, 2, 4 or 8; F is 4 or 8)",
                line=line,
            )
        if count < 1:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER,
                f"field '{name}' has COUNT {count}; it must be at least 1",
                line=seen["COUNT"][1],
            )
        fields.append(_PcdField(name, size, kind, count))
    named = [f.name for f in fields if f.name != "_"]
    if len(set(named)) != len(named):
        raise PointCloudFormatError(
            CloudProblem.BROKEN_HEADER, "FIELDS names a field twice", line=names_line
        )

    def one_int(key: str) -> int | None:
        if key not in seen:
            return None
        values, number = seen[key]
        if len(values) != 1:
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER, f"{key} takes one number", line=number
            )
        return _pcd_ints(values, key, number)[0]

    width, height, points = one_int("WIDTH"), one_int("HEIGHT"), one_int("POINTS")
    if width is None and points is None:
        raise PointCloudFormatError(
            CloudProblem.BROKEN_HEADER, "the PCD header has neither WIDTH nor POINTS", line=last
        )
    if width is None:
        width, height = points, 1
    if height is None:
        height = 1
    assert width is not None
    if points is None:
        points = width * height
    if width * height != points:
        raise PointCloudFormatError(
            CloudProblem.HEADER_MISMATCH,
            f"WIDTH {width} × HEIGHT {height} = {width * height} but POINTS says {points}",
            line=seen["POINTS"][1],
        )
    viewpoint = None
    if "VIEWPOINT" in seen:
        values, number = seen["VIEWPOINT"]
        try:
            v = [float(t) for t in values]
        except ValueError:
            v = []
        if len(v) != 7 or not all(math.isfinite(x) for x in v):
            raise PointCloudFormatError(
                CloudProblem.BROKEN_HEADER,
                "VIEWPOINT takes 7 numbers: tx ty tz qw qx qy qz",
                line=number,
            )
        viewpoint = Viewpoint((v[0], v[1], v[2]), (v[4], v[5], v[6], v[3]))
    data_values, data_line = seen["DATA"]
    if len(data_values) != 1 or data_values[0] not in _PCD_DATA:
        raise PointCloudFormatError(
            CloudProblem.BROKEN_HEADER,
            "DATA is ascii, binary or binary_compressed",
            line=data_line,
        )
    return _PcdHeader(
        fields=tuple(fields),
        width=width,
        height=height,
        points=points,
        data=_PCD_DATA[data_values[0]],
        viewpoint=viewpoint,
        lines=last,
    )


def _pcd_columns(header: _PcdHeader) -> tuple[list[_PcdField], _PcdField | None]:
    """The x, y, z fields and the colour field (or None), checked."""
    by_name = {f.name: f for f in header.fields}
    xyz = []
    for name in ("x", "y", "z"):
        field = by_name.get(name)
        if field is None:
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS, f"FIELDS has no '{name}'", line=header.lines
            )
        if field.type != "F" or field.count != 1:
            raise PointCloudFormatError(
                CloudProblem.BAD_COLUMNS,
                f"field '{name}' must be TYPE F (SIZE 4 or 8) with COUNT 1",
                line=header.lines,
            )
        xyz.append(field)
    colour = next((by_name[n] for n in _PCD_COLOUR_FIELDS if n in by_name), None)
    if colour is not None and (colour.size != 4 or colour.count != 1):
        raise PointCloudFormatError(
            CloudProblem.BAD_COLUMNS,
            f"field '{colour.name}' must be SIZE 4 with COUNT 1 (packed 0x00RRGGBB)",
            line=header.lines,
        )
    return xyz, colour


def _unpack_rgb(packed: NDArray[np.uint32]) -> ColourArray:
    """(N, 3) uint8 r, g, b of PCL's packed 0x00RRGGBB (alpha, if any, in the top byte)."""
    rgb = np.empty((len(packed), 3), dtype=np.uint8)
    rgb[:, 0] = (packed >> 16) & 0xFF
    rgb[:, 1] = (packed >> 8) & 0xFF
    rgb[:, 2] = packed & 0xFF
    return rgb


def _read_pcd(data: bytes, limits: _Limits) -> ScannedCloud:
    lines, body_start = _header_end(data, b"DATA", "PCD")
    header = _parse_pcd_header(lines)
    _check_point_limit(header.points, limits.max_points, line=header.lines)
    xyz_fields, colour = _pcd_columns(header)
    n = header.points
    numbers = None
    if header.data is CloudFormat.PCD_ASCII:
        xyz, packed, numbers = _read_pcd_ascii(data, body_start, header, xyz_fields, colour)
    elif header.data is CloudFormat.PCD_BINARY:
        xyz, packed = _read_pcd_binary(data, body_start, header, xyz_fields, colour)
    else:
        xyz, packed = _read_pcd_compressed(
            data, body_start, header, xyz_fields, colour, limits.max_bytes
        )
    rgb = None if packed is None else _unpack_rgb(packed)
    organized = (header.width, header.height) if header.height > 1 else None
    assert len(xyz) == n
    return _finish(
        xyz,
        rgb,
        header.data,
        limits,
        numbers=numbers,
        organized_shape=organized,
        viewpoint=header.viewpoint,
    )


def _read_pcd_ascii(
    data: bytes,
    body_start: int,
    header: _PcdHeader,
    xyz_fields: list[_PcdField],
    colour: _PcdField | None,
) -> tuple[FloatArray, NDArray[np.uint32] | None, list[int]]:
    """The points, their packed colours and the line number of each point."""
    text = _decode_text(data, body_start)
    lines, numbers = _numbered_lines(text, header.lines + 1)
    if len(lines) < header.points:
        last = numbers[-1] if numbers else header.lines
        raise PointCloudFormatError(
            CloudProblem.TRUNCATED,
            f"the header declares {header.points} points; the data ends after {len(lines)}",
            line=last,
        )
    if len(lines) > header.points:
        raise PointCloudFormatError(
            CloudProblem.HEADER_MISMATCH,
            f"the header declares {header.points} points; the data holds {len(lines)} lines",
            line=numbers[header.points],
        )
    columns: dict[str, int] = {}
    position = 0
    for field in header.fields:
        columns.setdefault(field.name, position)
        position += field.count
    rows = _parse_rows(lines, numbers, position, None, "a point line")
    xyz = np.empty((len(rows), 3))
    for axis, field in enumerate(xyz_fields):
        column = rows[:, columns[field.name]]
        xyz[:, axis] = column.astype(np.float32) if field.size == 4 else column
    packed = None
    if colour is not None:
        values = rows[:, columns[colour.name]]
        valid = _valid_rows(xyz)
        if colour.type == "F":
            packed = np.where(valid, values, 0).astype(np.float32).view(np.uint32)
        else:
            low, high = (0, 2**32 - 1) if colour.type == "U" else (-(2**31), 2**31 - 1)
            _check_integers(values, low, high, f"'{colour.name}'", numbers=numbers, rows=valid)
            ints = np.where(valid, values, 0).astype(np.int64)
            packed = (ints & 0xFFFFFFFF).astype(np.uint32)
    return xyz, packed, numbers


def _read_pcd_binary(
    data: bytes,
    body_start: int,
    header: _PcdHeader,
    xyz_fields: list[_PcdField],
    colour: _PcdField | None,
) -> tuple[FloatArray, NDArray[np.uint32] | None]:
    offsets: dict[str, int] = {}
    step = 0
    for field in header.fields:
        offsets.setdefault(field.name, step)
        step += field.bytes
    size = step * header.points
    available = len(data) - body_start
    if available < size:
        raise _truncated_records("point", header.points, step, available, len(data))
    if available > size:
        raise _trailing_bytes(
            available - size, body_start + size, f"the {header.points} points the header declares"
        )
    wanted = [*xyz_fields, *([colour] if colour else [])]
    dtype = np.dtype(
        {
            "names": [f.name for f in wanted],
            "formats": [f.dtype for f in wanted],
            "offsets": [offsets[f.name] for f in wanted],
            "itemsize": step,
        }
    )
    records = np.frombuffer(data, dtype=dtype, count=header.points, offset=body_start)
    xyz = _coordinates(records, tuple(f.name for f in xyz_fields))
    packed = None if colour is None else records[colour.name].view(np.uint32)
    return xyz, packed


def _lzf_decompress(stream: bytes, expected: int, offset: int) -> bytes:
    """The ``expected`` bytes that the LZF ``stream`` (at byte ``offset``) holds."""
    if expected == 0 and not stream:
        return b""
    try:
        raw: bytes | None = lzf.decompress(stream, expected) if expected else None
    except ValueError:
        raw = None
    if raw is None or len(raw) != expected:
        got = "more" if raw is None else str(len(raw))
        raise PointCloudFormatError(
            CloudProblem.CORRUPT_COMPRESSION,
            f"corrupt LZF stream: it does not decompress to the {expected} bytes "
            f"the header declares (got {got})",
            offset=offset,
        )
    return raw


def _read_pcd_compressed(
    data: bytes,
    body_start: int,
    header: _PcdHeader,
    xyz_fields: list[_PcdField],
    colour: _PcdField | None,
    max_bytes: int,
) -> tuple[FloatArray, NDArray[np.uint32] | None]:
    if len(data) - body_start < 8:
        raise PointCloudFormatError(
            CloudProblem.TRUNCATED,
            "binary_compressed data must start with its compressed and uncompressed sizes "
            "(8 bytes)",
            offset=len(data),
        )
    compressed_size, uncompressed_size = (
        int(v) for v in np.frombuffer(data, dtype="<u4", count=2, offset=body_start)
    )
    stored = [f for f in header.fields if f.name != "_"]  # PCL leaves padding out
    expected = sum(f.bytes for f in stored) * header.points
    if uncompressed_size != expected:
        raise PointCloudFormatError(
            CloudProblem.HEADER_MISMATCH,
            f"the data says it holds {uncompressed_size} bytes uncompressed, but "
            f"{header.points} points of these FIELDS take {expected}",
            offset=body_start + 4,
        )
    if expected > max_bytes:
        raise PointCloudFormatError(
            CloudProblem.TOO_LARGE,
            f"{expected} bytes uncompressed, over the limit of {max_bytes}",
            offset=body_start + 4,
        )
    stream_start = body_start + 8
    available = len(data) - stream_start
    if available < compressed_size:
        raise PointCloudFormatError(
            CloudProblem.TRUNCATED,
            f"the LZF stream is {compressed_size} bytes long; the data ends after {available}",
            offset=len(data),
        )
    if available > compressed_size:
        raise PointCloudFormatError(
            CloudProblem.HEADER_MISMATCH,
            f"{available - compressed_size} bytes follow the {compressed_size}-byte LZF stream",
            offset=stream_start + compressed_size,
        )
    raw = _lzf_decompress(data[stream_start:], expected, stream_start)
    starts: dict[str, int] = {}
    position = 0
    for field in stored:
        starts[field.name] = position
        position += field.bytes * header.points
    xyz = np.empty((header.points, 3))
    for axis, field in enumerate(xyz_fields):
        xyz[:, axis] = np.frombuffer(
            raw, dtype=field.dtype, count=header.points, offset=starts[field.name]
        )
    packed = None
    if colour is not None:
        packed = np.frombuffer(raw, dtype="<u4", count=header.points, offset=starts[colour.name])
    return xyz, packed


# --------------------------------------------------------------------------- writing


class CloudWriteOptions(TypedDict, total=False):
    """The keywords of :func:`encode_cloud` and :func:`write_cloud`.

    ``format`` (required): the file format. ``organized_shape``: (width, height) with
    width × height = N, PCD only (an organized frame). ``viewpoint``: PCD's VIEWPOINT
    (default: the identity). ``precision``: the coordinate type of PLY and PCD
    (``"float32"``, the default, as PCL and scanners write; ``"float64"``; or ``"exact"``:
    float32 when every coordinate is exactly a float32, else float64, so that the file
    reads back exactly at the smaller size it can); text is written with the shortest
    decimals that read back exactly. ``properties``, PLY only: more per-point vertex
    properties, name → (N,) integers, written after the colours in the mapping's order,
    each as the smallest of ``uchar``, ``ushort``, ``uint`` (values >= 0) or ``char``,
    ``short``, ``int`` that holds all its values (:func:`read_cloud` returns them in
    ``ScannedCloud.properties``). ``comments``, PLY only: lines of text written as
    ``comment`` lines after the format line. ``pcd_colour_field``
    (``"rgb"``, default: 0x00RRGGBB; or ``"rgba"``: 0xFFRRGGBB) and ``pcd_colour_type``
    (``"F"``, default: in the bits of a float32, as PCL's binary files; or ``"U"``: a
    uint32); ascii PCD always writes a uint32, as PCL does (the float of an opaque
    ``rgba`` is a NaN, which text cannot carry). ``text_header``: a first line
    ``x,y,z[,r,g,b]`` in text files (default False).
    """

    format: Required[CloudFormat]
    organized_shape: tuple[int, int] | None
    viewpoint: Viewpoint | None
    precision: Literal["float32", "float64", "exact"]
    properties: Mapping[str, ArrayLike]
    comments: Sequence[str]
    pcd_colour_field: Literal["rgb", "rgba"]
    pcd_colour_type: Literal["F", "U"]
    text_header: bool


def encode_cloud(
    points: ArrayLike, colours: ArrayLike | None = None, **options: Unpack[CloudWriteOptions]
) -> bytes:
    """The bytes of a point-cloud file (see :class:`CloudWriteOptions` for the keywords).

    ``points``: (N, 3) metres; rows may hold NaN (the invalid pixels of an organized
    frame), written as they are. ``colours``: (N, 3) integers 0..255, or None.
    """
    fmt = options["format"]
    organized_shape = options.get("organized_shape")
    xyz = np.asarray(points, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"points must be (N, 3), got {xyz.shape}")
    precision = _coordinate_precision(xyz, options.get("precision", "float32"))
    rgb = None
    if colours is not None:
        rgb_values = np.asarray(colours)
        if rgb_values.shape != xyz.shape:
            raise ValueError(f"colours must be (N, 3) like points, got {rgb_values.shape}")
        if rgb_values.size and (rgb_values.min() < 0 or rgb_values.max() > 255):
            raise ValueError("colours must lie in 0..255")
        rgb = rgb_values.astype(np.uint8)
    if organized_shape is not None:
        if fmt not in _PCD_FORMATS:
            raise ValueError("organized_shape is written in PCD files only")
        width, height = organized_shape
        if width * height != len(xyz) or width < 1 or height < 1:
            raise ValueError(f"organized_shape {organized_shape} does not hold {len(xyz)} points")
    properties = options.get("properties") or {}
    comments = options.get("comments") or ()
    if (properties or comments) and fmt not in _PLY_WRITE:
        raise ValueError("properties and comments are written in PLY files only")
    if fmt in _PLY_WRITE:
        columns = [_ply_integer_property(name, v, len(xyz)) for name, v in properties.items()]
        return _encode_ply(xyz, rgb, fmt, precision, columns, _ply_comments(comments))
    if fmt in _PCD_FORMATS:
        return _encode_pcd(
            xyz,
            rgb,
            fmt,
            organized_shape or (len(xyz), 1),
            options.get("viewpoint") or Viewpoint(),
            precision,
            options.get("pcd_colour_field", "rgb"),
            options.get("pcd_colour_type", "F"),
        )
    return _encode_text(xyz, rgb, options.get("text_header", False))


def write_cloud(
    path: str | os.PathLike[str],
    points: ArrayLike,
    colours: ArrayLike | None = None,
    **options: Unpack[CloudWriteOptions],
) -> None:
    """Write :func:`encode_cloud`'s bytes to ``path``."""
    Path(path).write_bytes(encode_cloud(points, colours, **options))


_PLY_WRITE = {
    CloudFormat.PLY_ASCII: "ascii",
    CloudFormat.PLY_BINARY_LITTLE_ENDIAN: "binary_little_endian",
    CloudFormat.PLY_BINARY_BIG_ENDIAN: "binary_big_endian",
}
_PCD_FORMATS = {
    CloudFormat.PCD_ASCII: "ascii",
    CloudFormat.PCD_BINARY: "binary",
    CloudFormat.PCD_BINARY_COMPRESSED: "binary_compressed",
}
#: printf formats that read back exactly: 9 significant digits for float32, 17 for float64
_DECIMALS = {"float32": "%.9g", "float64": "%.17g"}
#: The PLY integer types written, smallest first; unsigned ones serve values >= 0.
_PLY_INTEGER_WRITE = ("uchar", "ushort", "uint", "char", "short", "int")
#: What a PLY header may name: printable ASCII, no space (the header splits on spaces).
_PLY_WORD = re.compile(r"[!-~]+")
_PLY_READ_AS_POINT = {"x", "y", "z", *(n for names in _COLOUR_NAMES for n in names)}


def _coordinate_precision(xyz: FloatArray, precision: str) -> Literal["float32", "float64"]:
    """``precision``, with ``"exact"`` resolved for these coordinates."""
    if precision == "float32":
        return "float32"
    if precision == "float64":
        return "float64"
    if precision != "exact":
        raise ValueError(f"precision is float32, float64 or exact, not {precision!r}")
    with np.errstate(over="ignore"):  # beyond float32's range: not exact, so float64
        narrowed = xyz.astype(np.float32).astype(np.float64)
    # a NaN stays a NaN in float32 (equal_nan is slow: only for clouds that hold a NaN)
    exact = np.array_equal(narrowed, xyz) or (
        bool(np.isnan(xyz).any()) and np.array_equal(narrowed, xyz, equal_nan=True)
    )
    return "float32" if exact else "float64"


@dataclass(frozen=True)
class _IntegerColumn:
    """A per-point integer vertex property to write: its name, PLY type and values."""

    name: str
    ply_type: str
    values: NDArray[np.integer]

    @property
    def dtype(self) -> str:
        return _PLY_TYPES[self.ply_type]


def _ply_integer_property(name: str, values: ArrayLike, n: int) -> _IntegerColumn:
    """Check a property of :class:`CloudWriteOptions` and choose its PLY type."""
    if not _PLY_WORD.fullmatch(name):
        raise ValueError(f"property name {name!r}: printable ASCII without spaces")
    if name in _PLY_READ_AS_POINT:
        raise ValueError(f"property name {name!r} is read as a coordinate or a colour")
    column = np.asarray(values)
    if column.shape != (n,):
        raise ValueError(f"property {name!r} must be ({n},) like the points, got {column.shape}")
    if column.dtype.kind not in "iu":
        raise ValueError(f"property {name!r} must hold integers, got {column.dtype}")
    low, high = (int(column.min()), int(column.max())) if n else (0, 0)
    for ply_type in _PLY_INTEGER_WRITE:
        limits = np.iinfo(_PLY_TYPES[ply_type])
        if limits.min <= low and high <= limits.max:
            return _IntegerColumn(name, ply_type, column)
    raise ValueError(f"property {name!r}: values {low}..{high} do not fit a 32-bit PLY integer")


def _ply_comments(comments: Sequence[str]) -> list[str]:
    if isinstance(comments, str):
        raise ValueError("comments is a sequence of lines, not one string")
    for text in comments:
        if not text.isascii() or "\n" in text or "\r" in text:
            raise ValueError(f"a PLY comment is one line of ASCII text, not {text!r}")
    return list(comments)


def _text_rows(columns: list[NDArray[np.generic]], formats: list[str]) -> str:
    buffer = io.StringIO()
    if columns and len(columns[0]):
        table = np.column_stack([c.astype(np.float64) for c in columns])
        np.savetxt(buffer, table, fmt=formats, delimiter=" ")
    return buffer.getvalue()


def _encode_ply(
    xyz: FloatArray,
    rgb: ColourArray | None,
    fmt: CloudFormat,
    precision: str,
    properties: list[_IntegerColumn],
    comments: list[str],
) -> bytes:
    type_name = "float" if precision == "float32" else "double"
    coordinate = "f4" if precision == "float32" else "f8"
    header = ["ply", f"format {_PLY_WRITE[fmt]} 1.0"]
    header += [f"comment {text}" for text in comments]
    header.append(f"element vertex {len(xyz)}")
    header += [f"property {type_name} {axis}" for axis in "xyz"]
    if rgb is not None:
        header += [f"property uchar {name}" for name in ("red", "green", "blue")]
    header += [f"property {p.ply_type} {p.name}" for p in properties]
    header.append("end_header")
    head = ("\n".join(header) + "\n").encode("ascii")
    values = xyz.astype(coordinate)
    if fmt is CloudFormat.PLY_ASCII:
        columns: list[NDArray[np.generic]] = [values[:, i] for i in range(3)]
        formats = [_DECIMALS[precision]] * 3
        if rgb is not None:
            columns += [rgb[:, i] for i in range(3)]
            formats += ["%d"] * 3
        columns += [p.values for p in properties]
        formats += ["%d"] * len(properties)
        return head + _text_rows(columns, formats).encode("ascii")
    order = "<" if fmt is CloudFormat.PLY_BINARY_LITTLE_ENDIAN else ">"
    fields = [(axis, order + coordinate) for axis in "xyz"]
    if rgb is not None:
        fields += [(name, "u1") for name in ("red", "green", "blue")]
    fields += [(p.name, order + p.dtype) for p in properties]
    records = np.empty(len(xyz), dtype=fields)
    for i, axis in enumerate("xyz"):
        records[axis] = values[:, i]
    if rgb is not None:
        for i, name in enumerate(("red", "green", "blue")):
            records[name] = rgb[:, i]
    for p in properties:
        records[p.name] = p.values
    return head + records.tobytes()


def _encode_pcd(
    xyz: FloatArray,
    rgb: ColourArray | None,
    fmt: CloudFormat,
    shape: tuple[int, int],
    viewpoint: Viewpoint,
    precision: str,
    colour_field: str,
    colour_type: str,
) -> bytes:
    size = 4 if precision == "float32" else 8
    coordinate = f"<f{size}"
    names, sizes, types = ["x", "y", "z"], [size] * 3, ["F"] * 3
    if fmt is CloudFormat.PCD_ASCII:
        colour_type = "U"  # as PCL: text cannot carry a float whose bits are a NaN (alpha 0xFF)
    packed = None
    if rgb is not None:
        alpha = np.uint32(0xFF000000) if colour_field == "rgba" else np.uint32(0)
        packed = (
            alpha
            | (rgb[:, 0].astype(np.uint32) << 16)
            | (rgb[:, 1].astype(np.uint32) << 8)
            | rgb[:, 2].astype(np.uint32)
        )
        names.append(colour_field)
        sizes.append(4)
        types.append(colour_type)
    (ox, oy, oz), (qx, qy, qz, qw) = viewpoint.origin, viewpoint.rotation
    header = [
        "# .PCD v0.7 - Point Cloud Data file format",
        "VERSION 0.7",
        "FIELDS " + " ".join(names),
        "SIZE " + " ".join(map(str, sizes)),
        "TYPE " + " ".join(types),
        "COUNT " + " ".join("1" for _ in names),
        f"WIDTH {shape[0]}",
        f"HEIGHT {shape[1]}",
        "VIEWPOINT " + " ".join(f"{v:.17g}" for v in (ox, oy, oz, qw, qx, qy, qz)),
        f"POINTS {len(xyz)}",
        f"DATA {_PCD_FORMATS[fmt]}",
    ]
    head = ("\n".join(header) + "\n").encode("ascii")
    values = xyz.astype(coordinate)
    if fmt is CloudFormat.PCD_ASCII:
        columns: list[NDArray[np.generic]] = [values[:, i] for i in range(3)]
        formats = [_DECIMALS[precision]] * 3
        if packed is not None:
            columns.append(packed)
            formats.append("%d")
        return head + _text_rows(columns, formats).encode("ascii")
    colour_dtype = "<f4" if colour_type == "F" else "<u4"
    if fmt is CloudFormat.PCD_BINARY:
        fields = [(axis, coordinate) for axis in "xyz"]
        if packed is not None:
            fields.append((colour_field, colour_dtype))
        records = np.empty(len(xyz), dtype=fields)
        for i, axis in enumerate("xyz"):
            records[axis] = values[:, i]
        if packed is not None:
            records[colour_field] = packed.view(colour_dtype)
        return head + records.tobytes()
    blocks = [np.ascontiguousarray(values[:, i]).tobytes() for i in range(3)]
    if packed is not None:
        blocks.append(packed.astype("<u4").tobytes())
    raw = b"".join(blocks)
    # liblzf's worst case for incompressible input: one control byte per 32 literals
    compressed = lzf.compress(raw, len(raw) + len(raw) // 32 + 16) if raw else b""
    if compressed is None:  # pragma: no cover - the bound above always fits
        raise RuntimeError("LZF compression did not fit its worst-case bound")
    sizes_bytes = np.array([len(compressed), len(raw)], dtype="<u4").tobytes()
    return head + sizes_bytes + compressed


def _encode_text(xyz: FloatArray, rgb: ColourArray | None, header: bool) -> bytes:
    head = ("x,y,z,r,g,b\n" if rgb is not None else "x,y,z\n") if header else ""
    if rgb is None:
        body = "".join(f"{x!r},{y!r},{z!r}\n" for x, y, z in xyz.tolist())
    else:
        body = "".join(
            f"{x!r},{y!r},{z!r},{r},{g},{b}\n"
            for (x, y, z), (r, g, b) in zip(xyz.tolist(), rgb.tolist(), strict=True)
        )
    return (head + body).encode("ascii")
