"""Point arrays as blobs (``.npy`` bytes) and as binary little-endian PLY for the browser."""

from __future__ import annotations

import gzip
import io

import numpy as np
from numpy.typing import NDArray

from robobarista_core.pointcloud_io import CloudFormat, encode_cloud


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
