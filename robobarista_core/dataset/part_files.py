"""The files of a part in a Robobarista-format dataset: its point cloud and its grid.

::

    DATASET/objNNN/pointcloud_objNNN_part_K    x,y,z[,r,g,b] one point a line (text)
    DATASET/objNNN/grid_objNNN_part_K.npy      optional: the part as an occupancy grid,
                                               float64 (n, n, n), numpy's .npy format
    DATASET/objNNN/info.yaml                   grid_cell_m: 0.025  (with any grid file)

A grid file holds :attr:`OccupancyGrid.values` exactly (cell ``[i, j, k]`` covers x ∈
[(i − n/2)·c, (i − n/2 + 1)·c) and likewise y, z, in the part frame); every grid of an
object shares the cell side ``c`` in metres, ``grid_cell_m`` of its ``info.yaml``. The
public crowd arrays hold their parts this way (``robobarista dataset-from-arrays``);
a part that has a grid still has a point-cloud file (points resampled from the grid),
so that every tool that reads points reads it.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from robobarista_core.dataset.model import OccupancyGrid, PointCloud
from robobarista_core.errors import DatasetFormatError, RobobaristaError

#: The key of ``info.yaml`` that holds the side (m) of the cells of an object's grids.
GRID_CELL_KEY = "grid_cell_m"


def read_point_cloud(path: Path) -> PointCloud:
    """A part point cloud: ``x,y,z`` or ``x,y,z,r,g,b`` a line, colours 0..255."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DatasetFormatError(path, "not a UTF-8 text file") from None
    lines = text.splitlines()
    rows = [n for n, raw in enumerate(lines, start=1) if raw.strip()]
    if not rows:
        raise DatasetFormatError(path, "empty point cloud: a part needs at least one point")
    try:
        data = np.loadtxt(
            io.StringIO(text), delimiter=",", dtype=np.float64, ndmin=2, comments=None
        )
    except ValueError:
        raise _point_cloud_error(path, lines) from None
    if data.shape[1] not in (3, 6):
        raise DatasetFormatError(
            path,
            f"each line holds x,y,z or x,y,z,r,g,b; found {data.shape[1]} values",
            line=rows[0],
        )
    bad_rows = np.flatnonzero(~np.all(np.isfinite(data), axis=1))
    if bad_rows.size:
        raise DatasetFormatError(path, "non-finite value", line=rows[int(bad_rows[0])])
    rgb = None
    if data.shape[1] == 6:
        colours = data[:, 3:]
        bad = np.flatnonzero(np.any((colours < 0) | (colours > 255) | (colours % 1 != 0), axis=1))
        if bad.size:
            raise DatasetFormatError(
                path, "colours r,g,b must be whole numbers 0..255", line=rows[int(bad[0])]
            )
        rgb = colours.astype(np.uint8)
    return PointCloud.make(data[:, :3], rgb)


def _point_cloud_error(path: Path, lines: list[str]) -> DatasetFormatError:
    """The first line numpy could not read, found by a slow second pass."""
    width: int | None = None
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        fields = line.split(",")
        try:
            [float(f) for f in fields]
        except ValueError:
            return DatasetFormatError(
                path, f"expected comma-separated numbers, got {line[:80]!r}", line=number
            )
        if width is None:
            width = len(fields)
        elif len(fields) != width:
            return DatasetFormatError(
                path, f"{len(fields)} values where earlier lines have {width}", line=number
            )
    return DatasetFormatError(path, "unreadable point cloud")


def format_point_cloud(cloud: PointCloud) -> str:
    """Five decimals (as the dataset's files) where exact, else full precision."""
    columns = [cloud.xyz] if cloud.rgb is None else [cloud.xyz, cloud.rgb.astype(np.float64)]
    data = np.concatenate(columns, axis=1)
    fmt_xyz = "%.5f"
    buffer = io.StringIO()
    np.savetxt(buffer, cloud.xyz, fmt=fmt_xyz, delimiter=",")
    exact = np.array_equal(
        np.loadtxt(io.StringIO(buffer.getvalue()), delimiter=",", ndmin=2), cloud.xyz
    )
    if not exact:
        fmt_xyz = "%r"
    fmt = [fmt_xyz] * 3 + ["%d"] * (data.shape[1] - 3)
    buffer = io.StringIO()
    if fmt_xyz == "%r":
        rows = [
            ",".join([repr(float(v)) for v in row[:3]] + [str(int(v)) for v in row[3:]])
            for row in data.tolist()
        ]
        return "\n".join(rows) + "\n"
    np.savetxt(buffer, data, fmt=fmt, delimiter=",")
    return buffer.getvalue()


# -- grids --------------------------------------------------------------------------------
def grid_file_name(object_id: str, part_id: str) -> str:
    return f"grid_{object_id}_{part_id}.npy"


def read_grid(path: Path, cell_m: float) -> OccupancyGrid:
    """A part's grid file (float (n, n, n), non-negative), its cells ``cell_m`` metres."""
    try:
        loaded = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise DatasetFormatError(path, f"not a numpy .npy array ({error})") from None
    if not isinstance(loaded, np.ndarray):  # an .npz archive
        loaded.close()
        raise DatasetFormatError(path, "expected one .npy array, found an .npz archive")
    if loaded.dtype.kind not in "fiu":
        raise DatasetFormatError(path, f"expected float64 values, found dtype {loaded.dtype}")
    if loaded.ndim != 3 or len(set(loaded.shape)) != 1:
        raise DatasetFormatError(
            path, f"expected a cube of shape (n, n, n), found shape {loaded.shape}"
        )
    try:
        return OccupancyGrid.make(loaded, cell_m)
    except RobobaristaError as error:
        raise DatasetFormatError(path, str(error)) from None


def grid_bytes(grid: OccupancyGrid) -> bytes:
    """The .npy file of a grid's values (float64, exact)."""
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(grid.values, dtype=np.float64), allow_pickle=False)
    return buffer.getvalue()
