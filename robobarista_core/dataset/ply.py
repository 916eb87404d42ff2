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

:mod:`robobarista_core.pointcloud_io` reads and writes the PLY itself (``ascii``,
``binary_little_endian`` and ``binary_big_endian``; float or double ``x``, ``y``, ``z``;
other vertex properties, normals or alpha, are ignored; other elements are skipped).
This module adds what a scene file requires on top: it is a PLY, it holds exactly its
points (a vertex with a NaN or infinite coordinate is an error, not dropped), and each
``part`` is a whole number >= 0. A malformed file raises :class:`DatasetFormatError`
naming the file and the header line (or, for an ASCII body, the line of the vertex;
for a binary body, and for a bad ``part``, the vertex number).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robobarista_core.errors import DatasetFormatError, PointCloudFormatError
from robobarista_core.pointcloud_io import (
    CloudFormat,
    detect_format_family,
    encode_cloud,
    read_cloud,
)

PART_PROPERTY = "part"
#: The comment line of the scene files the dataset writer writes.
SCENE_COMMENT = "Robobarista scene: world frame, z up, metres"


@dataclass(frozen=True)
class PlyCloud:
    """``xyz`` (N, 3) float64; ``rgb`` (N, 3) uint8 or None; ``part`` (N,) int64 or None."""

    xyz: NDArray[np.float64]
    rgb: NDArray[np.uint8] | None
    part: NDArray[np.int64] | None


def read_ply(path: Path) -> PlyCloud:
    """A PLY point cloud with optional colours and part numbers (see the module doc)."""
    data = path.read_bytes()
    if detect_format_family(data) != "ply":
        raise DatasetFormatError(path, "not a PLY file (no 'ply' ... 'end_header' header)", line=1)
    try:
        cloud = read_cloud(data, invalid_points="refuse")
    except PointCloudFormatError as error:
        raise _scene_file_error(path, error) from None
    part = None
    if PART_PROPERTY in cloud.properties:
        raw = cloud.properties[PART_PROPERTY].astype(np.float64)
        bad = np.flatnonzero((raw < 0) | (raw % 1 != 0))
        if bad.size:
            raise DatasetFormatError(
                path, f"vertex {int(bad[0])}: '{PART_PROPERTY}' must be a whole number >= 0"
            )
        part = raw.astype(np.int64)
    return PlyCloud(cloud.points, cloud.colours, part)


def _scene_file_error(path: Path, error: PointCloudFormatError) -> DatasetFormatError:
    """The reader's error, for the scene file at ``path``: its line stays the line; the
    vertex (binary bodies) and byte offset come before the message."""
    where = [error.element] if error.element else []
    if error.offset is not None:
        where.append(f"byte {error.offset}")
    message = ", ".join(where) + ": " + error.reason if where else error.reason
    return DatasetFormatError(path, message, line=error.line)


def ply_bytes(
    xyz: NDArray[np.float64],
    rgb: NDArray[np.uint8] | None = None,
    part: NDArray[np.int64] | None = None,
    *,
    comment: str | None = None,
) -> bytes:
    """Binary little-endian PLY of ``xyz`` (N, 3), float32 where exact (else float64)."""
    return encode_cloud(
        xyz,
        rgb,
        format=CloudFormat.PLY_BINARY_LITTLE_ENDIAN,
        precision="exact",
        properties={} if part is None else {PART_PROPERTY: part},
        comments=[comment] if comment else [],
    )
