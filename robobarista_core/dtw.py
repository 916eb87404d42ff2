"""DTW-MT: dynamic time warping for manipulation trajectories.

The distance of two trajectories A (m waypoints) and B (n waypoints), both made
smooth first (:func:`robobarista_core.interpolation.smooth`)::

    c(a, b) = w(a)·w(b)·(d_T/α_T + d_R/α_R)·(1 + β·d_G),   w(x) = exp(−γ·‖t_x‖)
    D(0, 0) = c(0, 0);  D(i, 0), D(0, j) cumulative along the first column / row
    D(i, j) = c(i, j) + min(D(i−1, j−1), D(i−1, j), D(i, j−1))
    DTW-MT(A, B) = D(m−1, n−1) / (length of the chosen warping path)

with d_T the distance of the translations (m), d_R the rotation angle between the
orientations, d_G = 1 where the gripper states differ. Ties prefer the diagonal,
then (i−1, j), then (i, j−1); the path length follows the chosen predecessors.

The kernels are compiled with numba; the all-pairs matrix runs on every core.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from robobarista_core.config import DTWConfig
from robobarista_core.interpolation import smooth
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PackedTrajectories:
    """Smooth trajectories packed end to end for the compiled kernels.

    ``translations`` (M, 3), ``quaternions`` (M, 4), ``gripper`` (M,) int8,
    ``weights`` (M,) = exp(−γ·‖t‖); trajectory k is rows ``offsets[k]:offsets[k+1]``.
    """

    translations: FloatArray
    quaternions: FloatArray
    gripper: NDArray[np.int8]
    weights: FloatArray
    offsets: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.offsets.size - 1)

    @property
    def lengths(self) -> NDArray[np.int64]:
        return np.diff(self.offsets)


def pack(trajectories: Sequence[Trajectory], config: DTWConfig | None = None) -> PackedTrajectories:
    """Smooth each trajectory once and pack them for :func:`dtw_mt_matrix` and friends."""
    config = config or DTWConfig()
    smoothed = [smooth(traj, config.interpolation) for traj in trajectories]
    lengths = np.array([len(s) for s in smoothed], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    if smoothed:
        translations = np.ascontiguousarray(np.concatenate([s.translations for s in smoothed]))
        quaternions = np.concatenate([s.rotations for s in smoothed])
        quaternions = np.ascontiguousarray(
            quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)
        )
        gripper = np.ascontiguousarray(np.concatenate([s.gripper for s in smoothed]))
    else:
        translations, quaternions = np.zeros((0, 3)), np.zeros((0, 4))
        gripper = np.zeros(0, dtype=np.int8)
    weights = np.exp(-config.gamma * np.linalg.norm(translations, axis=1))
    return PackedTrajectories(translations, quaternions, gripper, weights, offsets)


@numba.njit(cache=True, nogil=True, fastmath=False)
def _dtw_kernel(
    ta: FloatArray,
    qa: FloatArray,
    ga: NDArray[np.int8],
    wa: FloatArray,
    tb: FloatArray,
    qb: FloatArray,
    gb: NDArray[np.int8],
    wb: FloatArray,
    inv_alpha_t: float,
    inv_alpha_r: float,
    beta: float,
    d_prev: FloatArray,
    d_cur: FloatArray,
    l_prev: NDArray[np.int64],
    l_cur: NDArray[np.int64],
) -> float:  # pragma: no cover - compiled
    m = ta.shape[0]
    n = tb.shape[0]
    for i in range(m):
        ax = ta[i, 0]
        ay = ta[i, 1]
        az = ta[i, 2]
        qx = qa[i, 0]
        qy = qa[i, 1]
        qz = qa[i, 2]
        qw = qa[i, 3]
        wi = wa[i]
        gi = ga[i]
        for j in range(n):
            dx = ax - tb[j, 0]
            dy = ay - tb[j, 1]
            dz = az - tb[j, 2]
            d_t = np.sqrt(dx * dx + dy * dy + dz * dz)
            # Rotation angle 4·atan2(‖a − b‖, ‖a + b‖), b's sign chosen so a·b >= 0:
            # exact 0 for equal rotations and accurate at small angles (unlike acos).
            bx = qb[j, 0]
            by = qb[j, 1]
            bz = qb[j, 2]
            bw = qb[j, 3]
            if qx * bx + qy * by + qz * bz + qw * bw < 0.0:
                bx = -bx
                by = -by
                bz = -bz
                bw = -bw
            ex = qx - bx
            ey = qy - by
            ez = qz - bz
            ew = qw - bw
            sx = qx + bx
            sy = qy + by
            sz = qz + bz
            sw = qw + bw
            d_r = 4.0 * np.arctan2(
                np.sqrt(ex * ex + ey * ey + ez * ez + ew * ew),
                np.sqrt(sx * sx + sy * sy + sz * sz + sw * sw),
            )
            cost = wi * wb[j] * (d_t * inv_alpha_t + d_r * inv_alpha_r)
            if gi != gb[j]:
                cost *= 1.0 + beta
            if i == 0:
                if j == 0:
                    d_cur[0] = cost
                    l_cur[0] = 1
                else:
                    d_cur[j] = d_cur[j - 1] + cost
                    l_cur[j] = l_cur[j - 1] + 1
            elif j == 0:
                d_cur[0] = d_prev[0] + cost
                l_cur[0] = l_prev[0] + 1
            else:
                diag = d_prev[j - 1]
                up = d_prev[j]
                left = d_cur[j - 1]
                if diag <= up and diag <= left:
                    d_cur[j] = diag + cost
                    l_cur[j] = l_prev[j - 1] + 1
                elif up <= left:
                    d_cur[j] = up + cost
                    l_cur[j] = l_prev[j] + 1
                else:
                    d_cur[j] = left + cost
                    l_cur[j] = l_cur[j - 1] + 1
        for j in range(n):
            d_prev[j] = d_cur[j]
            l_prev[j] = l_cur[j]
    return d_prev[n - 1] / l_prev[n - 1]


@numba.njit(cache=True, parallel=True, nogil=True)
def _dtw_pairs_kernel(
    ta: FloatArray,
    qa: FloatArray,
    ga: NDArray[np.int8],
    wa: FloatArray,
    oa: NDArray[np.int64],
    tb: FloatArray,
    qb: FloatArray,
    gb: NDArray[np.int8],
    wb: FloatArray,
    ob: NDArray[np.int64],
    pairs: NDArray[np.int64],
    inv_alpha_t: float,
    inv_alpha_r: float,
    beta: float,
    max_len: int,
    n_chunks: int,
) -> FloatArray:  # pragma: no cover - compiled
    n_pairs = pairs.shape[0]
    out = np.empty(n_pairs)
    per_chunk = (n_pairs + n_chunks - 1) // n_chunks
    for c in numba.prange(n_chunks):
        d_prev = np.empty(max_len)
        d_cur = np.empty(max_len)
        l_prev = np.empty(max_len, dtype=np.int64)
        l_cur = np.empty(max_len, dtype=np.int64)
        for k in range(c * per_chunk, min(n_pairs, (c + 1) * per_chunk)):
            a = pairs[k, 0]
            b = pairs[k, 1]
            out[k] = _dtw_kernel(
                ta[oa[a] : oa[a + 1]],
                qa[oa[a] : oa[a + 1]],
                ga[oa[a] : oa[a + 1]],
                wa[oa[a] : oa[a + 1]],
                tb[ob[b] : ob[b + 1]],
                qb[ob[b] : ob[b + 1]],
                gb[ob[b] : ob[b + 1]],
                wb[ob[b] : ob[b + 1]],
                inv_alpha_t,
                inv_alpha_r,
                beta,
                d_prev,
                d_cur,
                l_prev,
                l_cur,
            )
    return out


def _dtw_pairs(
    a: PackedTrajectories, b: PackedTrajectories, pairs: NDArray[np.int64], config: DTWConfig
) -> FloatArray:
    if len(pairs) == 0:
        return np.zeros(0)
    max_len = int(max(b.lengths.max(initial=1), 1))
    return np.asarray(
        _dtw_pairs_kernel(
            a.translations,
            a.quaternions,
            a.gripper,
            a.weights,
            a.offsets,
            b.translations,
            b.quaternions,
            b.gripper,
            b.weights,
            b.offsets,
            np.ascontiguousarray(pairs, dtype=np.int64),
            1.0 / config.alpha_t_m,
            1.0 / config.alpha_r_rad,
            config.beta,
            max_len,
            min(len(pairs), 16 * numba.get_num_threads()),
        )
    )


def _run_in_chunks(
    a: PackedTrajectories,
    b: PackedTrajectories,
    pairs: NDArray[np.int64],
    config: DTWConfig,
    progress: bool | str,
) -> FloatArray:
    """All ``pairs`` in chunks, so that a progress bar can follow long runs."""
    if not progress or len(pairs) < 50_000:
        return _dtw_pairs(a, b, pairs, config)
    chunk = 100_000
    out = np.empty(len(pairs))
    label = progress if isinstance(progress, str) else "DTW-MT"
    with tqdm(total=len(pairs), desc=label, unit="pair", unit_scale=True) as bar:
        for start in range(0, len(pairs), chunk):
            stop = min(start + chunk, len(pairs))
            out[start:stop] = _dtw_pairs(a, b, pairs[start:stop], config)
            bar.update(stop - start)
    return out


def dtw_mt(a: Trajectory, b: Trajectory, config: DTWConfig | None = None) -> float:
    """DTW-MT of two trajectories (smoothed first). Symmetric, >= 0, 0 on equal ones."""
    config = config or DTWConfig()
    packed = pack([a, b], config)
    pairs = np.array([[0, 1]], dtype=np.int64)
    return float(_dtw_pairs(packed, packed, pairs, config)[0])


def dtw_mt_matrix(
    trajectories: Sequence[Trajectory] | PackedTrajectories,
    config: DTWConfig | None = None,
    *,
    progress: bool | str = False,
) -> FloatArray:
    """All-pairs DTW-MT as a symmetric (K, K) matrix with a zero diagonal, on every core."""
    config = config or DTWConfig()
    packed = (
        trajectories if isinstance(trajectories, PackedTrajectories) else pack(trajectories, config)
    )
    k = len(packed)
    rows, cols = np.triu_indices(k, 1)
    pairs = np.column_stack([rows, cols]).astype(np.int64)
    values = _run_in_chunks(packed, packed, pairs, config, progress)
    matrix = np.zeros((k, k))
    matrix[rows, cols] = values
    matrix[cols, rows] = values
    return matrix


def dtw_mt_cross(
    a: Sequence[Trajectory] | PackedTrajectories,
    b: Sequence[Trajectory] | PackedTrajectories,
    config: DTWConfig | None = None,
    *,
    progress: bool | str = False,
) -> FloatArray:
    """DTW-MT between every trajectory of ``a`` and every one of ``b``: (len(a), len(b))."""
    config = config or DTWConfig()
    pa = a if isinstance(a, PackedTrajectories) else pack(a, config)
    pb = b if isinstance(b, PackedTrajectories) else pack(b, config)
    rows, cols = np.meshgrid(np.arange(len(pa)), np.arange(len(pb)), indexing="ij")
    pairs = np.column_stack([rows.ravel(), cols.ravel()]).astype(np.int64)
    return _run_in_chunks(pa, pb, pairs, config, progress).reshape(len(pa), len(pb))


def consensus_index(distances: FloatArray) -> int:
    """Index of the consensus of a crowd set: the least mean DTW-MT to the others.

    ``distances`` is the set's (K, K) DTW-MT matrix; ties go to the lower index.
    """
    k = distances.shape[0]
    if k == 1:
        return 0
    mean = distances.sum(axis=1) / (k - 1)
    return int(np.argmin(mean))


def consensus_trajectory(
    trajectories: Sequence[Trajectory], config: DTWConfig | None = None
) -> Trajectory:
    """τ* = argmin over τ in the set of the mean DTW-MT to the others."""
    if not trajectories:
        raise ValueError("the consensus of an empty set of trajectories is undefined")
    return trajectories[consensus_index(dtw_mt_matrix(trajectories, config))]
