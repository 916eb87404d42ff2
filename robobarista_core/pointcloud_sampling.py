"""Large scene files read in bounded memory: a binary PLY on disk, downsampled in chunks.

:func:`read_scene_file` is :func:`~robobarista_core.pointcloud_io.read_cloud` with a
budget of points: a file with more valid points than ``keep_points`` comes back as a
uniform random subset of them (in file order, the same subset for the same file) and
``ScannedCloud.downsampled_from`` says how many there were. A binary PLY read from a
path (what scanners and CloudCompare write for big clouds) is never held whole: its
vertex records are read ``chunk_points`` at a time, twice — once to count each chunk's
valid points, once to keep each chunk's share of the subset — so that memory is the
chunk plus the points kept, not the file as float64 and colours. Every other file goes to
``read_cloud`` (which holds it whole, up to ``max_bytes``) and is downsampled the same way.

Faults are the reader's :class:`~robobarista_core.errors.PointCloudFormatError`, with the
same messages (a vertex index counts from the start of the file).
"""

from __future__ import annotations

import mmap
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robobarista_core.errors import CloudProblem, PointCloudFormatError
from robobarista_core.pointcloud_io import (
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_POINTS,
    MAX_HEADER_BYTES,
    SAMPLE_SEED,
    CloudFormat,
    ScannedCloud,
    _coordinates,
    _extra_properties,
    _finish,
    _header_end,
    _Limits,
    _parse_ply_header,
    _ply_colour_columns,
    _ply_colours,
    _PlyElement,
    _skip_list_element,
    _trailing_bytes,
    _truncated_records,
    _valid_rows,
    detect_format_family,
    read_cloud,
    sample_rows,
    sample_sizes,
)

#: Vertex records read at a time (a chunk of float64 xyz is 24 MB).
CHUNK_POINTS = 1 << 20


def read_scene_file(
    source: bytes | str | os.PathLike[str],
    *,
    keep_points: int,
    max_points: int = DEFAULT_MAX_POINTS,
    max_bytes: int = DEFAULT_MAX_BYTES,
    chunk_points: int = CHUNK_POINTS,
) -> ScannedCloud:
    """A scene file's valid points, at most ``keep_points`` of them (see the module).

    ``max_points`` bounds the points the file may declare, ``max_bytes`` its size;
    invalid points (NaN, infinite) are dropped and counted, as ``read_cloud`` does.
    """
    if isinstance(source, bytes):
        return read_cloud(
            source, max_points=max_points, max_bytes=max_bytes, keep_points=keep_points
        )
    path = Path(source)
    size = path.stat().st_size
    with path.open("rb") as handle:
        head = handle.read(MAX_HEADER_BYTES)
    if size > max_bytes or detect_format_family(head) != "ply":
        return read_cloud(path, max_points=max_points, max_bytes=max_bytes, keep_points=keep_points)
    limits = _Limits(max_points, max_bytes, "drop", keep_points)
    try:
        lines, body_start = _header_end(head, b"end_header", "PLY")
        fmt, elements = _parse_ply_header(lines)
        if fmt is CloudFormat.PLY_ASCII or not any(e.name == "vertex" for e in elements):
            return read_cloud(
                path, max_points=max_points, max_bytes=max_bytes, keep_points=keep_points
            )
        with path.open("rb") as handle:
            fd = handle.fileno()
            return _read_binary_ply(fd, size, body_start, fmt, elements, limits, chunk_points)
    except PointCloudFormatError as error:
        raise error.with_source(str(path)) from None


def _read_binary_ply(
    fd: int,
    size: int,
    body_start: int,
    fmt: CloudFormat,
    elements: list[_PlyElement],
    limits: _Limits,
    chunk_points: int,
) -> ScannedCloud:
    vertex_index = next(i for i, e in enumerate(elements) if e.name == "vertex")
    vertex = elements[vertex_index]
    if vertex.count > limits.max_points:
        raise PointCloudFormatError(
            CloudProblem.TOO_LARGE,
            f"{vertex.count} points, over the limit of {limits.max_points}",
            line=vertex.line,
        )
    colour_names = _ply_colour_columns(vertex)
    order = "<" if fmt is CloudFormat.PLY_BINARY_LITTLE_ENDIAN else ">"
    start = _vertex_offset(fd, size, body_start, elements, vertex_index, order)
    dtype = np.dtype([(p.name, order + p.dtype) for p in vertex.properties])
    extra = _extra_properties(vertex, colour_names)

    chunks = _chunks(fd, start, vertex.count, dtype, chunk_points)
    counts = [int(np.count_nonzero(_valid_rows(_xyz(records)))) for _, records in chunks]
    total = sum(counts)
    if total == 0:
        what = "no point" if vertex.count == 0 else f"all {vertex.count} points are NaN or infinite"
        raise PointCloudFormatError(CloudProblem.NO_VALID_POINT, f"no valid point: {what}")
    keep = limits.keep_points if limits.keep_points is not None else total
    sizes = sample_sizes(counts, keep)
    rng = np.random.default_rng(SAMPLE_SEED)
    xyz_parts: list[NDArray[np.float64]] = []
    rgb_parts: list[NDArray[np.uint8]] = []
    extra_parts: dict[str, list[NDArray[np.generic]]] = {p.name: [] for p in extra}
    for (first, records), share in zip(
        _chunks(fd, start, vertex.count, dtype, chunk_points), sizes, strict=True
    ):
        xyz = _xyz(records)
        valid = _valid_rows(xyz)
        if colour_names is not None:
            values = np.stack([records[n].astype(np.float64) for n in colour_names], axis=1)
            float_type = records.dtype[colour_names[0]].kind == "f"
            try:
                rgb = _ply_colours(values, float_type, valid, numbers=None)
            except PointCloudFormatError as error:
                raise _shifted(error, first) from None
        chosen = sample_rows(valid, int(share), rng)
        xyz_parts.append(xyz[chosen])
        if colour_names is not None:
            rgb_parts.append(rgb[chosen])
        for prop in extra:
            extra_parts[prop.name].append(records[prop.name][chosen].astype(prop.dtype))
    cloud = _finish(
        np.concatenate(xyz_parts),
        np.concatenate(rgb_parts) if colour_names is not None else None,
        fmt,
        _Limits(limits.max_points, limits.max_bytes, "drop"),
        element="vertex",
        properties={name: np.concatenate(parts) for name, parts in extra_parts.items()},
    )
    return ScannedCloud(
        points=cloud.points,
        colours=cloud.colours,
        dropped=vertex.count - total,
        organized_shape=None,
        format=fmt,
        properties=cloud.properties,
        downsampled_from=total if total > keep else None,
    )


def _xyz(records: NDArray[np.void]) -> NDArray[np.float64]:
    with np.errstate(all="ignore"):
        return _coordinates(records, ("x", "y", "z"))


def _chunks(
    fd: int, start: int, count: int, dtype: np.dtype[np.void], chunk_points: int
) -> Iterator[tuple[int, NDArray[np.void]]]:
    """(index of the first record, records) of the vertex element, ``chunk_points`` at a time."""
    for first in range(0, count, chunk_points):
        n = min(chunk_points, count - first)
        data = os.pread(fd, n * dtype.itemsize, start + first * dtype.itemsize)
        yield first, np.frombuffer(data, dtype=dtype, count=n)


def _vertex_offset(
    fd: int, size: int, body_start: int, elements: list[_PlyElement], vertex_index: int, order: str
) -> int:
    """The byte offset of the vertex records, once every element is checked to fit the
    file exactly (list elements are walked in a read-only map of the file)."""
    offset = body_start
    start = -1
    buffer: NDArray[np.uint8] | None = None
    view: mmap.mmap | None = None
    try:
        for index, element in enumerate(elements):
            if element.has_lists:
                if buffer is None:
                    view = mmap.mmap(fd, 0, access=mmap.ACCESS_READ)
                    buffer = np.frombuffer(view, dtype=np.uint8)
                offset = _skip_list_element(buffer, offset, element, order)
                continue
            needed = element.record_size * element.count
            if offset + needed > size:
                raise _truncated_records(
                    element.name, element.count, element.record_size, size - offset, size
                )
            if index == vertex_index:
                start = offset
            offset += needed
    finally:
        del buffer
        if view is not None:
            view.close()
    if offset != size:
        raise _trailing_bytes(size - offset, offset, "the elements the header declares")
    return start


def _shifted(error: PointCloudFormatError, first: int) -> PointCloudFormatError:
    """``error`` of a chunk, its ``vertex i`` counted from the start of the file."""
    element = error.element
    if element is not None and element.startswith("vertex "):
        element = f"vertex {int(element.split()[1]) + first}"
    return PointCloudFormatError(error.problem, error.reason, element=element)
