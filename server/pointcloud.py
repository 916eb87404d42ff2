"""Point arrays as blobs (``.npy`` bytes) and as binary little-endian PLY for the browser."""

from __future__ import annotations

import gzip
import io

import numpy as np
from numpy.typing import NDArray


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
    """A binary little-endian PLY: ``xyz`` (N, 3) metres as float32, ``rgb`` (N, 3) uint8."""
    n = len(xyz)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {n}"]
    header += ["property float x", "property float y", "property float z"]
    if rgb is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
        header += ["property uchar red", "property uchar green", "property uchar blue"]
    header.append("end_header")
    vertices = np.empty(n, dtype=fields)
    vertices["x"], vertices["y"], vertices["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
    if rgb is not None:
        vertices["red"], vertices["green"], vertices["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    return ("\n".join(header) + "\n").encode("ascii") + vertices.tobytes()


def gzip_bytes(data: bytes) -> bytes:
    return gzip.compress(data, compresslevel=6, mtime=0)
