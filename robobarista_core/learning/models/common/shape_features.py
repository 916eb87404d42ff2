"""Hand-coded point-cloud descriptors and small helpers shared by the baselines.

:func:`shape_descriptor` summarises a part's point cloud (part frame) in a fixed
vector of :data:`DESCRIPTOR_DIM` numbers: global extent and PCA shape (eigenvalue
ratios, verticality of the principal directions), the distribution of points
(height and radial histograms), local shape from a PCA of each point's
neighbourhood (curvature, linearity and normal-direction histograms) and the mean
FPFH histogram (open3d). Colours are not used: they are optional in the dataset.

Clouds are first voxel-downsampled (:func:`downsample`), so that the descriptor
depends little on sensor density and costs a few milliseconds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from robobarista_core.dataset.model import PointCloud

FloatArray = NDArray[np.float64]

#: Voxel of the downsampling (m) and the most points kept.
VOXEL_M = 0.004
MAX_POINTS = 600
#: Neighbours of the local PCA.
NEIGHBOURS = 16
_HEIGHT_BINS = 8
_RADIAL_EDGES = np.array([0.0, 0.01, 0.02, 0.03, 0.045, 0.06, 0.08, 0.1, 0.15, np.inf])
_CURVATURE_EDGES = np.linspace(0.0, 1.0 / 3.0, 9)
_UNIT_EDGES = np.linspace(0.0, 1.0, 7)
_FPFH_BINS = 33

DESCRIPTOR_DIM = (
    3  # PCA standard deviations
    + 3  # linearity, planarity, sphericity
    + 3  # |e_k · z| of the principal directions
    + 3  # 5–95 % extents along the part-frame axes
    + 3  # mean of x, y, z (centroid offset after downsampling)
    + _HEIGHT_BINS
    + len(_RADIAL_EDGES)
    - 1
    + len(_CURVATURE_EDGES)
    - 1
    + len(_UNIT_EDGES)
    - 1  # local linearity
    + 3 * (len(_UNIT_EDGES) - 1)  # |n · x|, |n · y|, |n · z|
    + _FPFH_BINS
)


def downsample(xyz: FloatArray, voxel: float = VOXEL_M, max_points: int = MAX_POINTS) -> FloatArray:
    """Voxel-grid centroids of ``xyz`` (N, 3), at most ``max_points`` (deterministic)."""
    xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if len(xyz) == 0:
        return xyz.copy()
    keys = np.floor(xyz / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, xyz)
    out = sums / counts[:, None]
    if len(out) > max_points:
        pick = np.linspace(0, len(out) - 1, max_points).round().astype(np.int64)
        out = out[pick]
    return out


def _local_pca(xyz: FloatArray, k: int) -> tuple[FloatArray, FloatArray]:
    """Per point: sorted eigenvalues (N, 3) ascending and the normal (N, 3)."""
    k = min(k, len(xyz))
    _, index = cKDTree(xyz).query(xyz, k=k)
    index = np.asarray(index).reshape(len(xyz), k)
    neighbourhoods = xyz[index]  # (N, k, 3)
    centred = neighbourhoods - neighbourhoods.mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", centred, centred) / k
    values, vectors = np.linalg.eigh(covariance)
    return np.maximum(values, 0.0), vectors[:, :, 0]


def _histogram(values: FloatArray, edges: FloatArray) -> FloatArray:
    counts, _ = np.histogram(np.clip(values, edges[0], edges[-1]), bins=edges)
    return counts / max(len(values), 1)


def _fpfh_mean(xyz: FloatArray) -> FloatArray:
    if len(xyz) < 5:
        return np.zeros(_FPFH_BINS)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.array(xyz)))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=0.015, max_nn=20))
    feature = o3d.pipelines.registration.compute_fpfh_feature(  # type: ignore[call-arg]
        cloud, o3d.geometry.KDTreeSearchParamHybrid(radius=0.025, max_nn=40)
    )
    data = np.asarray(feature.data)  # (33, N), each of 3 sub-histograms sums to 100
    return data.mean(axis=1) / 100.0


def shape_descriptor(points: PointCloud | FloatArray) -> FloatArray:
    """(DESCRIPTOR_DIM,) hand-coded descriptor of a part-frame point cloud."""
    raw = points.xyz if isinstance(points, PointCloud) else np.asarray(points)
    xyz = downsample(raw)
    out = np.zeros(DESCRIPTOR_DIM)
    if len(xyz) < 4:
        return out
    centroid = xyz.mean(axis=0)
    centred = xyz - centroid
    values, vectors = np.linalg.eigh(centred.T @ centred / len(xyz))
    values = np.maximum(values[::-1], 1e-12)  # descending
    vectors = vectors[:, ::-1]
    l1, l2, l3 = values
    parts: list[FloatArray] = [
        np.sqrt(values),
        np.array([(l1 - l2) / l1, (l2 - l3) / l1, l3 / l1]),
        np.abs(vectors[2, :]),
        np.percentile(xyz, 95, axis=0) - np.percentile(xyz, 5, axis=0),
        centroid,
    ]
    z = xyz[:, 2]
    span = max(float(z.max() - z.min()), 1e-6)
    parts.append(_histogram((z - z.min()) / span, np.linspace(0.0, 1.0, _HEIGHT_BINS + 1)))
    parts.append(_histogram(np.linalg.norm(centred, axis=1), _RADIAL_EDGES))
    local_values, normals = _local_pca(xyz, NEIGHBOURS)
    total = np.maximum(local_values.sum(axis=1), 1e-18)
    parts.append(_histogram(local_values[:, 0] / total, _CURVATURE_EDGES))
    largest = np.maximum(local_values[:, 2], 1e-18)
    parts.append(_histogram((local_values[:, 2] - local_values[:, 1]) / largest, _UNIT_EDGES))
    for axis in range(3):
        parts.append(_histogram(np.abs(normals[:, axis]), _UNIT_EDGES))
    parts.append(_fpfh_mean(xyz))
    out[:] = np.concatenate(parts)
    return out


def descriptor_matrix(clouds: Sequence[PointCloud]) -> FloatArray:
    """Stacked :func:`shape_descriptor`: (K, DESCRIPTOR_DIM)."""
    if not clouds:
        return np.zeros((0, DESCRIPTOR_DIM))
    return np.stack([shape_descriptor(c) for c in clouds])


def standardizer(features: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean and (floored) standard deviation of the columns of ``features``."""
    mean = features.mean(axis=0)
    std = features.std(axis=0)
    return mean, np.where(std > 1e-9, std, 1.0)


def pack_clouds(clouds: Sequence[FloatArray]) -> tuple[FloatArray, NDArray[np.int64]]:
    """Clouds end to end with offsets, for ``arrays.npz``."""
    lengths = np.array([len(c) for c in clouds], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    data = np.concatenate(list(clouds)) if clouds else np.zeros((0, 3))
    return data, offsets


def unpack_clouds(data: FloatArray, offsets: NDArray[np.int64]) -> list[FloatArray]:
    return [data[a:b] for a, b in zip(offsets[:-1].tolist(), offsets[1:].tolist(), strict=True)]
