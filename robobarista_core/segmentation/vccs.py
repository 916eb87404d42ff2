"""Supervoxel over-segmentation of a scene (VCCS), for picking object parts by hand.

The seed paper's expert tool over-segments each scene into thousands of small patches
that an expert clicks into parts. This is Voxel Cloud Connectivity Segmentation
(Papon et al., CVPR 2013), as PCL's ``SupervoxelClustering`` implements it:

1. a voxel grid of ``voxel_size`` (each voxel: centroid, mean colour in CIELAB, the
   normal of its neighbourhood, open3d's ``estimate_normals``) and its 26-neighbour
   adjacency graph;
2. seeds on a regular grid of ``seed_size``: in each seed cell that holds enough
   surface, a voxel near the cell's mean on flat surface (not on a crease; no two seeds
   closer than half the spacing);
3. k-means-like growth through the adjacency graph, all supervoxels one ring at a
   time: a voxel goes to the supervoxel whose centre is nearest in the distance
   ``D = w_n·(1 − |n·n_c|) + w_c·‖Lab − Lab_c‖/100 + w_s·‖p − p_c‖/seed_size``
   (PCL's weighted sum); the centres are then recomputed from their voxels and the
   growth repeated (``iterations`` rounds);
4. voxels that no seed reached (islands, thin bits) are seeded and grown again, so
   every point gets a label;
5. connectivity is enforced: a piece of a supervoxel that growth cut off from the rest
   (a neighbour took the voxels between them) joins the neighbouring supervoxel it
   shares the most faces with, so every supervoxel is one connected set of voxels.

The growth and connectivity kernels are compiled with numba; voxels, adjacency and
statistics are vectorised numpy. The result is deterministic for a given input.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from robobarista_core.errors import ConfigError, SegmentationError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: ``progress(stage, fraction)``: the stage's name and the share of the work done, 0..1.
Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class SupervoxelConfig:
    """Parameters of :func:`supervoxels` (lengths in metres).

    ``voxel_size``: the voxel grid (5–8 mm for Kinect scans). ``seed_size``: the seed
    spacing, about the diameter of a supervoxel (2–3 cm). ``colour_weight``,
    ``spatial_weight``, ``normal_weight``: the terms of the distance (PCL's 0.4 and 1.0
    for space and normals; colour 0.5 for CIELAB ΔE/100, which kept supervoxels within
    one of two touching, differently coloured boxes best on the synthetic test scenes).
    ``normal_radius``: neighbourhood of the normals (default 2.5 voxels). ``iterations``:
    rounds of growth and re-centring. ``min_seed_fill``: the share of a flat seed cell's
    voxels, (seed_size / voxel_size)², that a cell needs for a seed.
    """

    voxel_size: float = 0.006
    seed_size: float = 0.025
    colour_weight: float = 0.5
    spatial_weight: float = 0.4
    normal_weight: float = 1.0
    normal_radius: float | None = None
    iterations: int = 2
    min_seed_fill: float = 0.1

    def __post_init__(self) -> None:
        for name in ("voxel_size", "seed_size"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be a positive number of metres, got {value!r}")
        if self.seed_size < 2 * self.voxel_size:
            raise ConfigError(
                f"seed_size ({self.seed_size}) must be at least twice voxel_size "
                f"({self.voxel_size})"
            )
        for name in ("colour_weight", "spatial_weight", "normal_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.spatial_weight == 0:
            raise ConfigError("spatial_weight must be > 0 (it keeps supervoxels compact)")
        if self.normal_radius is not None and not (
            math.isfinite(self.normal_radius) and self.normal_radius > 0
        ):
            raise ConfigError(f"normal_radius must be positive, got {self.normal_radius!r}")
        if self.iterations < 1:
            raise ConfigError(f"iterations must be at least 1, got {self.iterations!r}")
        if not (0 <= self.min_seed_fill <= 1):
            raise ConfigError(f"min_seed_fill must lie in 0..1, got {self.min_seed_fill!r}")

    @property
    def effective_normal_radius(self) -> float:
        return self.normal_radius if self.normal_radius is not None else 2.5 * self.voxel_size

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Supervoxels:
    """A scene's supervoxels. S supervoxels over N points.

    ``labels``: (N,) int64, the supervoxel 0..S−1 of each input point (every point has one).
    ``centroids``: (S, 3) float64 metres, the mean of each supervoxel's points.
    ``normals``: (S, 3) float64 unit normals (towards ``viewpoint`` when one was given,
    else towards the side most of its voxel normals point to).
    ``colours``: (S, 3) uint8 mean colour, or None for a cloud without colours.
    ``sizes``: (S,) int64 points per supervoxel.
    ``adjacency_indptr`` (S + 1,) and ``adjacency_indices`` (2E,): the supervoxel
    adjacency graph in CSR form (two supervoxels are adjacent when voxels of theirs
    touch); :meth:`neighbours` reads it, :attr:`edges` lists it once per pair.
    ``voxel_labels``: (V,) int64 supervoxel of each voxel; ``point_voxels``: (N,) int64
    voxel of each point. ``config``: the parameters used.
    """

    labels: IntArray
    centroids: FloatArray
    normals: FloatArray
    colours: NDArray[np.uint8] | None
    sizes: IntArray
    adjacency_indptr: IntArray
    adjacency_indices: IntArray
    voxel_labels: IntArray
    point_voxels: IntArray
    config: SupervoxelConfig

    def __len__(self) -> int:
        return int(self.centroids.shape[0])

    def neighbours(self, label: int) -> IntArray:
        """(k,) int64 the supervoxels adjacent to supervoxel ``label``, ascending."""
        if not 0 <= label < len(self):
            raise IndexError(f"no supervoxel {label}; there are {len(self)}")
        return self.adjacency_indices[
            self.adjacency_indptr[label] : self.adjacency_indptr[label + 1]
        ]

    @property
    def edges(self) -> IntArray:
        """(E, 2) int64 adjacent pairs (i, j), i < j, sorted."""
        counts = np.diff(self.adjacency_indptr)
        first = np.repeat(np.arange(len(self), dtype=np.int64), counts)
        pairs = np.stack([first, self.adjacency_indices], axis=1)
        return pairs[pairs[:, 0] < pairs[:, 1]]

    def points_of(self, label: int) -> IntArray:
        """(k,) int64 indices of the input points of supervoxel ``label``."""
        return np.flatnonzero(self.labels == label).astype(np.int64)

    def transformed(self, transform: ArrayLike) -> Supervoxels:
        """The same supervoxels after a rigid ``transform`` (4, 4) of the points (e.g. a
        flipped support plane's): centroids moved, normals turned; labels, sizes, colours
        and adjacency unchanged (a rigid motion changes no neighbourhood)."""
        matrix = np.asarray(transform, dtype=np.float64)
        rotation = matrix[:3, :3] if matrix.shape == (4, 4) else np.zeros((3, 3))
        if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-9) or (
            np.linalg.det(rotation) < 0
        ):
            raise SegmentationError("a rigid transform is a (4, 4) matrix with a rotation")
        translation = matrix[:3, 3]
        centroids = self.centroids @ rotation.T + translation
        normals = self.normals @ rotation.T
        centroids.setflags(write=False)
        normals.setflags(write=False)
        return dataclasses.replace(self, centroids=centroids, normals=normals)


# --------------------------------------------------------------------------- the pipeline


def supervoxels(
    points: ArrayLike,
    colours: ArrayLike | None = None,
    *,
    config: SupervoxelConfig | None = None,
    viewpoint: ArrayLike | None = None,
    progress: Progress | None = None,
) -> Supervoxels:
    """Over-segment a scene into supervoxels (VCCS, see the module's description).

    ``points``: (N, 3) metres, finite, N >= 1. ``colours``: (N, 3) uint8 r, g, b, or None
    (then colour plays no part). ``viewpoint``: (3,) the sensor's position, to orient the
    normals towards it. ``progress``: called with each stage's name and fraction done.

    Raises :class:`SegmentationError` for an empty or non-finite cloud or colours of the
    wrong shape.
    """
    config = config or SupervoxelConfig()
    report = progress or (lambda _stage, _fraction: None)
    xyz = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if len(xyz) == 0:
        raise SegmentationError("no points to segment")
    if not np.all(np.isfinite(xyz)):
        raise SegmentationError("the points hold NaN or infinite coordinates")
    rgb = None
    if colours is not None:
        rgb = np.asarray(colours)
        if rgb.shape != xyz.shape:
            raise SegmentationError(f"colours must be (N, 3) like the points, got {rgb.shape}")
        rgb = rgb.astype(np.float64)

    report("voxels", 0.0)
    grid = _voxelize(xyz, rgb, config.voxel_size)
    report("normals", 0.15)
    normals, variation = _voxel_geometry(grid.centroids, config.effective_normal_radius, viewpoint)
    report("adjacency", 0.35)
    indptr, indices = _voxel_adjacency(grid.codes, grid.dims)
    lab = _srgb_to_lab(grid.colours) if grid.colours is not None else np.zeros_like(grid.centroids)
    colour_weight = config.colour_weight if grid.colours is not None else 0.0
    weights = np.array([config.spatial_weight, colour_weight, config.normal_weight])
    features = np.ascontiguousarray(np.hstack([grid.centroids, lab, normals]))

    report("growth", 0.45)
    depth = max(2, math.ceil(1.8 * config.seed_size / config.voxel_size))
    n_voxels = len(grid.centroids)
    voxel_labels = np.full(n_voxels, -1, dtype=np.int64)
    min_fill = config.min_seed_fill * (config.seed_size / config.voxel_size) ** 2
    next_label = 0
    round_number = 0
    while True:
        free = voxel_labels < 0
        if not free.any():
            break
        seeds = _select_seeds(
            grid.centroids,
            variation,
            np.flatnonzero(free),
            config.seed_size,
            min_fill if round_number == 0 else 0,
        )
        blocked = np.where(free, -1, -2).astype(np.int64)
        owner = blocked
        centres = features[seeds]
        for _ in range(config.iterations):
            owner = _grow(
                indptr, indices, features, seeds, centres, weights, config.seed_size, depth, blocked
            )
            centres, seeds = _recentre(features, owner, len(seeds), seeds)
        grown = owner >= 0
        voxel_labels[grown] = owner[grown] + next_label
        next_label += len(seeds)
        round_number += 1
        labelled = 1.0 - float(np.count_nonzero(voxel_labels < 0)) / n_voxels
        report("growth", min(0.85, 0.45 + 0.4 * labelled))

    report("connectivity", 0.85)
    voxel_labels = _enforce_connectivity(indptr, indices, voxel_labels)
    _, voxel_labels = np.unique(voxel_labels, return_inverse=True)
    voxel_labels = voxel_labels.astype(np.int64)

    report("statistics", 0.95)
    result = _summarise(
        xyz, rgb, grid.point_voxels, voxel_labels, normals, indptr, indices, viewpoint, config
    )
    report("done", 1.0)
    return result


# --------------------------------------------------------------------------- voxels


@dataclass(frozen=True)
class _VoxelGrid:
    codes: IntArray  # (V,) sorted linear cell codes
    dims: tuple[int, int, int]  # the padded grid's extent, for neighbour codes
    centroids: FloatArray  # (V, 3)
    colours: FloatArray | None  # (V, 3) mean r, g, b 0..255
    point_voxels: IntArray  # (N,)


def _voxelize(xyz: FloatArray, rgb: FloatArray | None, size: float) -> _VoxelGrid:
    """The occupied cells of a grid of ``size`` metres: centroids and mean colours.

    numpy's ``unique`` gives the point → voxel map directly (open3d's
    ``voxel_down_sample_and_trace`` returns it as a Python list of vectors, far slower).
    """
    cells = np.floor(xyz / size).astype(np.int64)
    cells -= cells.min(axis=0) - 1  # a free layer around, so neighbour codes never wrap
    extent = cells.max(axis=0) + 2
    dims = (int(extent[0]), int(extent[1]), int(extent[2]))
    codes = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
    unique, inverse, counts = np.unique(codes, return_inverse=True, return_counts=True)
    inverse = inverse.astype(np.int64).reshape(-1)
    centroids = _group_sums(inverse, xyz, len(unique))
    centroids /= counts[:, None]
    colours = None
    if rgb is not None:
        colours = _group_sums(inverse, rgb, len(unique))
        colours /= counts[:, None]
    return _VoxelGrid(unique.astype(np.int64), dims, centroids, colours, inverse)


def _group_sums(groups: IntArray, values: FloatArray, n_groups: int) -> FloatArray:
    """(n_groups, 3) sums of the rows of ``values`` (K, 3) by their group ``groups`` (K,)."""
    sums = np.zeros((n_groups, 3))
    for i in range(3):
        sums[:, i] = np.bincount(groups, values[:, i], n_groups)
    return sums


def _voxel_geometry(
    centroids: FloatArray, radius: float, viewpoint: ArrayLike | None
) -> tuple[FloatArray, FloatArray]:
    """(V, 3) unit normals and (V,) surface variation λ₀/(λ₀+λ₁+λ₂) (0 on a plane, up to
    1/3 at a corner) of the voxel centroids, from the covariance of their neighbours within
    ``radius`` (at most 30; open3d). The normal's sign faces ``viewpoint`` when given."""
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centroids))
    cloud.estimate_covariances(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=30))
    values, vectors = np.linalg.eigh(np.asarray(cloud.covariances, dtype=np.float64))
    normals = np.ascontiguousarray(vectors[:, :, 0])
    total = values.sum(axis=1)
    flat = total <= 0  # an isolated voxel: no neighbours, no shape
    variation = np.where(flat, 0.0, values[:, 0] / np.where(flat, 1.0, total))
    normals[flat] = (0.0, 0.0, 1.0)
    if viewpoint is not None:
        towards = np.asarray(viewpoint, dtype=np.float64).reshape(3) - centroids
        normals[np.einsum("ij,ij->i", normals, towards) < 0] *= -1
    return normals, np.ascontiguousarray(variation)


#: The 13 "forward" neighbour offsets of the 26-neighbourhood (the others are their negatives).
_FORWARD = np.array(
    [
        (dx, dy, dz)
        for dx in (-1, 0, 1)
        for dy in (-1, 0, 1)
        for dz in (-1, 0, 1)
        if (dx, dy, dz) > (0, 0, 0)
    ],
    dtype=np.int64,
)


def _voxel_adjacency(codes: IntArray, dims: tuple[int, int, int]) -> tuple[IntArray, IntArray]:
    """The 26-neighbour graph of occupied cells as CSR (indptr (V + 1,), indices)."""
    steps = (_FORWARD[:, 0] * dims[1] + _FORWARD[:, 1]) * dims[2] + _FORWARD[:, 2]
    sources: list[IntArray] = []
    targets: list[IntArray] = []
    for step in steps:
        wanted = codes + step
        found = np.searchsorted(codes, wanted)
        found = np.minimum(found, len(codes) - 1)
        hit = codes[found] == wanted
        sources.append(np.flatnonzero(hit))
        targets.append(found[hit])
    a = np.concatenate(sources + targets)
    b = np.concatenate(targets + sources)
    order = np.lexsort((b, a))
    a, b = a[order], b[order]
    indptr = np.zeros(len(codes) + 1, dtype=np.int64)
    np.cumsum(np.bincount(a, minlength=len(codes)), out=indptr[1:])
    return indptr, b.astype(np.int64)


def _srgb_to_lab(rgb: FloatArray) -> FloatArray:
    """(V, 3) CIELAB (D65) of sRGB colours 0..255."""
    c = np.clip(rgb / 255.0, 0.0, 1.0)
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    matrix = np.array(
        [
            [0.4124564, 0.3575761, 0.1804375],
            [0.2126729, 0.7151522, 0.0721750],
            [0.0193339, 0.1191920, 0.9503041],
        ]
    )
    xyz = linear @ matrix.T / np.array([0.95047, 1.0, 1.08883])
    eps, kappa = 216 / 24389, 24389 / 27
    f = np.where(xyz > eps, np.cbrt(xyz), (kappa * xyz + 16) / 116)
    return np.stack(
        [116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], axis=1
    )


#: How much a seed avoids curved voxels: its score in a seed cell is the distance to the
#: cell's mean in seed spacings plus this times the voxel's surface variation (0 flat,
#: 0.1–0.3 on a crease), so seeds sit on flat surface, not on an edge between two faces.
_SEED_FLATNESS = 10.0


def _select_seeds(
    centroids: FloatArray,
    variation: FloatArray,
    candidates: IntArray,
    seed_size: float,
    min_fill: float,
) -> IntArray:
    """Seed voxels among ``candidates``, ascending.

    Per seed cell with at least ``min_fill`` voxels (at least one), the voxel of the best
    score (near the cell's mean, on flat surface: see ``_SEED_FLATNESS``); then, fullest
    cells first, a seed closer than half a seed spacing to one already kept is dropped (a
    surface that runs along a cell boundary fills the cells on both sides: it would get
    two seeds a few millimetres apart).
    """
    from scipy.spatial import cKDTree

    cells = np.floor(centroids[candidates] / seed_size).astype(np.int64)
    _, cell_of, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
    cell_of = cell_of.reshape(-1)
    means = _group_sums(cell_of, centroids[candidates], len(counts)) / counts[:, None]
    distance = np.linalg.norm(centroids[candidates] - means[cell_of], axis=1) / seed_size
    score = distance + _SEED_FLATNESS * variation[candidates]
    order = np.lexsort((candidates, score, cell_of))  # per cell: best first, then index
    first = order[np.r_[True, cell_of[order][1:] != cell_of[order][:-1]]]
    fill = counts[cell_of[first]]
    keep = fill >= max(min_fill, 1.0)
    if not keep.any():  # no cell is full enough: seed the fullest
        keep[np.argmax(fill)] = True
    seeds, fill = candidates[first[keep]], fill[keep]
    ranked = np.lexsort((seeds, -fill))
    seeds = seeds[ranked]
    close = cKDTree(centroids[seeds]).query_ball_point(centroids[seeds], 0.5 * seed_size)
    dropped = np.zeros(len(seeds), dtype=np.bool_)
    for i in range(len(seeds)):
        if not dropped[i]:
            for j in close[i]:
                if j > i:
                    dropped[j] = True
    return np.sort(seeds[~dropped]).astype(np.int64)


# --------------------------------------------------------------------------- kernels


@numba.njit(cache=True, nogil=True, inline="always")
def _distance(
    features: FloatArray, voxel: int, centre: FloatArray, weights: FloatArray, seed_size: float
) -> float:  # pragma: no cover - compiled
    dp = 0.0
    dc = 0.0
    dot = 0.0
    for i in range(3):
        d = features[voxel, i] - centre[i]
        dp += d * d
        e = features[voxel, 3 + i] - centre[3 + i]
        dc += e * e
        dot += features[voxel, 6 + i] * centre[6 + i]
    return (
        weights[0] * math.sqrt(dp) / seed_size
        + weights[1] * math.sqrt(dc) / 100.0
        + weights[2] * (1.0 - abs(dot))
    )


@numba.njit(cache=True, nogil=True)
def _grow(
    indptr: IntArray,
    indices: IntArray,
    features: FloatArray,
    seeds: IntArray,
    centres: FloatArray,
    weights: FloatArray,
    seed_size: float,
    depth: int,
    blocked: IntArray,
) -> IntArray:  # pragma: no cover - compiled
    """Owner (supervoxel index, or ``blocked``'s −1 free / −2 taken) of each voxel after
    ``depth`` rings of parallel growth from ``seeds`` (S,) with centre features (S, 9)."""
    n = len(indptr) - 1
    owner = blocked.copy()
    best = np.full(n, np.inf)
    stamp = np.full(n, -1, dtype=np.int64)
    frontier = np.empty(n, dtype=np.int64)
    count = 0
    for s in range(len(seeds)):
        v = seeds[s]
        owner[v] = s
        best[v] = 0.0
        frontier[count] = v
        count += 1
    following = np.empty(n, dtype=np.int64)
    for ring in range(depth):
        grown = 0
        for k in range(count):
            u = frontier[k]
            s = owner[u]
            for e in range(indptr[u], indptr[u + 1]):
                w = indices[e]
                if owner[w] == s or owner[w] == -2:
                    continue
                d = _distance(features, w, centres[s], weights, seed_size)
                if d < best[w]:
                    best[w] = d
                    owner[w] = s
                    if stamp[w] != ring:
                        stamp[w] = ring
                        following[grown] = w
                        grown += 1
        if grown == 0:
            break
        frontier, following = following, frontier
        count = grown
    return owner


@numba.njit(cache=True, nogil=True)
def _recentre(
    features: FloatArray, owner: IntArray, n_seeds: int, seeds: IntArray
) -> tuple[FloatArray, IntArray]:  # pragma: no cover - compiled
    """New centre features (S, 9) — mean position and colour, principal normal sign-aligned
    to the seed's — and new seeds (the owned voxel nearest the mean position)."""
    sums = np.zeros((n_seeds, 9))
    counts = np.zeros(n_seeds)
    for v in range(len(owner)):
        s = owner[v]
        if s < 0:
            continue
        sign = 1.0
        dot = 0.0
        for i in range(3):
            dot += features[v, 6 + i] * features[seeds[s], 6 + i]
        if dot < 0:
            sign = -1.0
        for i in range(6):
            sums[s, i] += features[v, i]
        for i in range(3):
            sums[s, 6 + i] += sign * features[v, 6 + i]
        counts[s] += 1
    centres = np.empty((n_seeds, 9))
    for s in range(n_seeds):
        c = max(counts[s], 1.0)
        for i in range(6):
            centres[s, i] = sums[s, i] / c
        norm = math.sqrt(sums[s, 6] ** 2 + sums[s, 7] ** 2 + sums[s, 8] ** 2)
        for i in range(3):
            centres[s, 6 + i] = sums[s, 6 + i] / norm if norm > 0 else features[seeds[s], 6 + i]
        if counts[s] == 0:
            for i in range(9):
                centres[s, i] = features[seeds[s], i]
    new_seeds = seeds.copy()
    nearest = np.full(n_seeds, np.inf)
    for v in range(len(owner)):
        s = owner[v]
        if s < 0:
            continue
        d = 0.0
        for i in range(3):
            d += (features[v, i] - centres[s, i]) ** 2
        if d < nearest[s]:
            nearest[s] = d
            new_seeds[s] = v
    return centres, new_seeds


@numba.njit(cache=True, nogil=True)
def _enforce_connectivity(
    indptr: IntArray, indices: IntArray, labels: IntArray
) -> IntArray:  # pragma: no cover - compiled
    """Labels with every label one connected set of voxels: of each label's connected
    pieces the largest stays; every other piece joins the neighbouring settled piece it
    shares the most edges with (pieces next only to unsettled pieces wait for a later
    pass; a piece with no neighbour at all becomes a label of its own)."""
    n = len(labels)
    piece = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    starts = np.empty(n + 1, dtype=np.int64)  # members of piece p: members[starts[p]:starts[p+1]]
    members = np.empty(n, dtype=np.int64)
    piece_label = np.empty(n, dtype=np.int64)
    n_pieces = 0
    filled = 0
    for v in range(n):
        if piece[v] >= 0:
            continue
        starts[n_pieces] = filled
        piece[v] = n_pieces
        queue[0] = v
        head, tail = 0, 1
        while head < tail:
            u = queue[head]
            head += 1
            members[filled] = u
            filled += 1
            for e in range(indptr[u], indptr[u + 1]):
                w = indices[e]
                if piece[w] < 0 and labels[w] == labels[v]:
                    piece[w] = n_pieces
                    queue[tail] = w
                    tail += 1
        piece_label[n_pieces] = labels[v]
        n_pieces += 1
    starts[n_pieces] = filled
    max_label = 0
    for v in range(n):
        max_label = max(max_label, labels[v])
    biggest = np.full(max_label + 1, -1, dtype=np.int64)
    for p in range(n_pieces):
        size = starts[p + 1] - starts[p]
        b = biggest[piece_label[p]]
        if b < 0 or size > starts[b + 1] - starts[b]:
            biggest[piece_label[p]] = p
    settled = np.zeros(n_pieces, dtype=np.bool_)
    for label in range(max_label + 1):
        if biggest[label] >= 0:
            settled[biggest[label]] = True
    out = labels.copy()
    next_label = max_label + 1
    candidate_labels = np.empty(64, dtype=np.int64)
    candidate_counts = np.empty(64, dtype=np.int64)
    changed = True
    while changed:
        changed = False
        waiting = False
        for p in range(n_pieces):
            if settled[p]:
                continue
            k = 0
            for m in range(starts[p], starts[p + 1]):
                u = members[m]
                for e in range(indptr[u], indptr[u + 1]):
                    q = piece[indices[e]]
                    if q == p or not settled[q]:
                        continue
                    target = out[indices[e]]
                    found = False
                    for j in range(k):
                        if candidate_labels[j] == target:
                            candidate_counts[j] += 1
                            found = True
                            break
                    if not found and k < 64:
                        candidate_labels[k] = target
                        candidate_counts[k] = 1
                        k += 1
            if k == 0:
                waiting = True
                continue
            best = 0
            for j in range(1, k):
                if candidate_counts[j] > candidate_counts[best] or (
                    candidate_counts[j] == candidate_counts[best]
                    and candidate_labels[j] < candidate_labels[best]
                ):
                    best = j
            for m in range(starts[p], starts[p + 1]):
                out[members[m]] = candidate_labels[best]
            settled[p] = True
            changed = True
        if not changed and waiting:  # pieces with no settled neighbour: own labels
            for p in range(n_pieces):
                if not settled[p]:
                    for m in range(starts[p], starts[p + 1]):
                        out[members[m]] = next_label
                    next_label += 1
                    settled[p] = True
    return out


# --------------------------------------------------------------------------- summary


def _summarise(
    xyz: FloatArray,
    rgb: FloatArray | None,
    point_voxels: IntArray,
    voxel_labels: IntArray,
    voxel_normals: FloatArray,
    indptr: IntArray,
    indices: IntArray,
    viewpoint: ArrayLike | None,
    config: SupervoxelConfig,
) -> Supervoxels:
    n_labels = int(voxel_labels.max()) + 1
    labels = voxel_labels[point_voxels]
    sizes = np.bincount(labels, minlength=n_labels).astype(np.int64)
    centroids = _group_sums(labels, xyz, n_labels)
    centroids /= sizes[:, None]
    colours = None
    if rgb is not None:
        sums = _group_sums(labels, rgb, n_labels)
        colours = np.clip(np.rint(sums / sizes[:, None]), 0, 255).astype(np.uint8)

    # normal: the principal direction of the voxel normals' scatter (sign-free), then a sign
    scatter = np.empty((n_labels, 3, 3))
    for i in range(3):
        for j in range(i, 3):
            weights = voxel_normals[:, i] * voxel_normals[:, j]
            scatter[:, i, j] = scatter[:, j, i] = np.bincount(voxel_labels, weights, n_labels)
    _, vectors = np.linalg.eigh(scatter)
    normals = np.ascontiguousarray(vectors[:, :, 2])
    if viewpoint is not None:
        towards = np.asarray(viewpoint, dtype=np.float64).reshape(3) - centroids
        flip = np.einsum("ij,ij->i", normals, towards) < 0
    else:
        agreement = np.sign(np.einsum("ij,ij->i", voxel_normals, normals[voxel_labels]))
        flip = np.bincount(voxel_labels, agreement, n_labels) < 0
    normals[flip] *= -1

    # adjacency of supervoxels: voxel edges whose ends differ in label
    sources = np.repeat(np.arange(len(voxel_labels), dtype=np.int64), np.diff(indptr))
    a, b = voxel_labels[sources], voxel_labels[indices]
    cross = a != b
    pair_codes = np.unique(a[cross] * n_labels + b[cross])
    first, second = pair_codes // n_labels, pair_codes % n_labels
    adjacency_indptr = np.zeros(n_labels + 1, dtype=np.int64)
    np.cumsum(np.bincount(first, minlength=n_labels), out=adjacency_indptr[1:])

    result = Supervoxels(
        labels=labels.astype(np.int64),
        centroids=centroids,
        normals=np.ascontiguousarray(normals),
        colours=colours,
        sizes=sizes,
        adjacency_indptr=adjacency_indptr,
        adjacency_indices=second.astype(np.int64),
        voxel_labels=voxel_labels,
        point_voxels=point_voxels,
        config=config,
    )
    for array in (
        result.labels,
        result.centroids,
        result.normals,
        result.sizes,
        result.adjacency_indptr,
        result.adjacency_indices,
        result.voxel_labels,
        result.point_voxels,
    ):
        array.setflags(write=False)
    if result.colours is not None:
        result.colours.setflags(write=False)
    return result
