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
Per row of the DP the local costs are computed first, in a branch-free loop over a
structure-of-arrays layout that LLVM vectorises; the rotation angle there is a
polynomial asin (~1 ulp, exactly 0 for equal rotations) instead of the atan2 of
:func:`robobarista_core.rotations.angle_between` (a library call, not vectorisable).
Only FMA contraction is allowed (deterministic for identical inputs on one machine).

Ties. Candidates of different path lengths are often equal in exact arithmetic
(a pose held twice at one trajectory's gripper change while the other is in a third
state), and exact float comparison would let rounding pick the winner, so that two
correct implementations whose costs differ by one ulp follow paths a step apart (a
few per cent of the value; 0.05 % of the default set's pairs). So a candidate counts
as tied when it is within a relative :data:`TIE_TOLERANCE` of the other: the diagonal
wins over (i−1, j) when ``diag <= up·(1 + tol)``, and the better of the two wins over
(i, j−1) when ``best <= left·(1 + tol)``. DTW-MT is symmetric except at such ties,
where swapping A and B swaps the (i−1, j) and (i, j−1) preferences.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from tqdm import tqdm

from robobarista_core.config import DTWConfig
from robobarista_core.interpolation import Poses, smooth_batch
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]

# OpenMP first: the TBB layer, where an old libtbb is installed, warns and is disabled,
# and the workqueue layer is not safe for calls from several threads at once.
numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]  # type: ignore[attr-defined]

#: Relative gap below which two DP candidates count as tied (see the module notes).
TIE_TOLERANCE = 1e-10
TIE_SCALE = 1.0 + TIE_TOLERANCE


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


def pack(trajectories: Sequence[Poses], config: DTWConfig | None = None) -> PackedTrajectories:
    """Smooth each trajectory once and pack them for :func:`dtw_mt_matrix` and friends
    (trajectories, or the arrays of stored ones: see ``interpolation.Poses``)."""
    config = config or DTWConfig()
    smoothed = smooth_batch(trajectories, config.interpolation)
    offsets = smoothed.offsets
    translations = np.ascontiguousarray(smoothed.translations)
    quaternions = smoothed.rotations
    if len(quaternions):
        quaternions = quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)
    quaternions = np.ascontiguousarray(quaternions)
    gripper = np.ascontiguousarray(smoothed.gripper)
    weights = np.exp(-config.gamma * np.linalg.norm(translations, axis=1))
    return PackedTrajectories(translations, quaternions, gripper, weights, offsets)


#: Rows of the structure-of-arrays layout the kernels read (see :func:`_columns`).
_TX, _TY, _TZ, _QX, _QY, _QZ, _QW, _W, _G = range(9)
_N_COLUMNS = 9
#: The cost loop runs over whole blocks of this many waypoints (the SIMD width times
#: LLVM's interleave), so that no scalar remainder iterations are left; the columns
#: carry this many padding waypoints at the end for the last trajectory's block.
_BLOCK = 8


def _columns(packed: PackedTrajectories) -> FloatArray:
    """``packed`` as one (9, M) float64 array, a row per quantity, for vectorised loops.

    Rows: tx, ty, tz (m), qx, qy, qz, qw (unit), weight exp(−γ‖t‖), gripper state.
    """
    size = int(packed.offsets[-1])
    columns = np.zeros((_N_COLUMNS, size + _BLOCK))
    columns[_TX : _TZ + 1, :size] = packed.translations.T
    columns[_QX : _QW + 1, :size] = packed.quaternions.T
    columns[_QW, size:] = 1.0
    columns[_W, :size] = packed.weights
    columns[_G, :size] = packed.gripper
    return columns


@numba.njit(cache=True, nogil=True, inline="always", fastmath={"contract"})
def _asin_times_4(e2: float) -> float:  # pragma: no cover - compiled
    """Rotation angle 4·asin(‖a − b‖ / 2) of unit quaternions with a·b >= 0, e2 = ‖a − b‖².

    asin(x) = x + x·z·Q(z), z = x² ∈ [0, 1/2] (a·b >= 0 keeps x <= sin(π/4)), with Q a
    degree-18 Chebyshev fit of (asin(x)/x − 1)/z (mpmath ``chebyfit``, 60 digits).
    Max error ~1 ulp over the whole range; exactly 0 for e2 = 0; branch-free, so
    the cost loop vectorises (acos/atan2 are library calls that block it).
    """
    z = 0.25 * e2
    p = 0.8387674099544927
    p = p * z - 3.0948547605199717
    p = p * z + 5.436384462318588
    p = p * z - 5.883233416999023
    p = p * z + 4.3847119392409954
    p = p * z - 2.3535297860232123
    p = p * z + 0.952265420570822
    p = p * z - 0.2809947932275328
    p = p * z + 0.07377343868679113
    p = p * z - 0.0032941927380090922
    p = p * z + 0.011310924828955462
    p = p * z + 0.01139924601483468
    p = p * z + 0.013975730180211136
    p = p * z + 0.017352221539201188
    p = p * z + 0.0223721770065477
    p = p * z + 0.030381944084994415
    p = p * z + 0.04464285714665563
    p = p * z + 0.07499999999998412
    p = p * z + 0.16666666666666669
    x = 0.5 * np.sqrt(e2)
    return 4.0 * (x + (x * z) * p)


@numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False, fastmath={"contract"})
def _cost_row(
    ax: float,
    ay: float,
    az: float,
    qx: float,
    qy: float,
    qz: float,
    qw: float,
    wi: float,
    gi: float,
    b: FloatArray,
    start: int,
    n: int,
    inv_alpha_t: float,
    inv_alpha_r: float,
    mismatch: float,
    cost: FloatArray,
) -> None:  # pragma: no cover - compiled
    """``cost[j]`` = c(a, b_j) for j < n: one waypoint a against trajectory b (vectorised).

    Runs on to a whole number of blocks: ``cost[n:]`` holds the costs of whatever
    waypoints follow (the next trajectory, or padding), never read by the recursion.
    """
    stop = (n + _BLOCK - 1) // _BLOCK * _BLOCK
    bx = b[_TX, start : start + stop]
    by = b[_TY, start : start + stop]
    bz = b[_TZ, start : start + stop]
    bqx = b[_QX, start : start + stop]
    bqy = b[_QY, start : start + stop]
    bqz = b[_QZ, start : start + stop]
    bqw = b[_QW, start : start + stop]
    bw = b[_W, start : start + stop]
    bg = b[_G, start : start + stop]
    for j in range(stop):
        dx = ax - bx[j]
        dy = ay - by[j]
        dz = az - bz[j]
        d_t = np.sqrt(dx * dx + dy * dy + dz * dz)
        # q and −q are one rotation: flip b so that a·b >= 0 (a select, not a branch).
        dot = qx * bqx[j] + qy * bqy[j] + qz * bqz[j] + qw * bqw[j]
        sign = -1.0 if dot < 0.0 else 1.0
        ex = qx - sign * bqx[j]
        ey = qy - sign * bqy[j]
        ez = qz - sign * bqz[j]
        ew = qw - sign * bqw[j]
        d_r = _asin_times_4(ex * ex + ey * ey + ez * ez + ew * ew)
        factor = mismatch if gi != bg[j] else 1.0
        cost[j] = wi * bw[j] * (d_t * inv_alpha_t + d_r * inv_alpha_r) * factor


@numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def _dtw_kernel(
    a: FloatArray,
    a_start: int,
    m: int,
    b: FloatArray,
    b_start: int,
    n: int,
    inv_alpha_t: float,
    inv_alpha_r: float,
    beta: float,
    cost: FloatArray,
    d_prev: FloatArray,
    d_cur: FloatArray,
    l_prev: NDArray[np.int64],
    l_cur: NDArray[np.int64],
) -> float:  # pragma: no cover - compiled
    """DTW-MT of rows ``a_start:a_start+m`` of ``a`` and ``b_start:b_start+n`` of ``b``.

    ``a``, ``b``: (9, M) from :func:`_columns`; ``cost`` is scratch of >= n + _BLOCK,
    the others of >= n.
    Per row of the DP: the n local costs first (a vectorised loop), then the recursion.
    """
    mismatch = 1.0 + beta
    for i in range(m):
        k = a_start + i
        _cost_row(
            a[_TX, k],
            a[_TY, k],
            a[_TZ, k],
            a[_QX, k],
            a[_QY, k],
            a[_QZ, k],
            a[_QW, k],
            a[_W, k],
            a[_G, k],
            b,
            b_start,
            n,
            inv_alpha_t,
            inv_alpha_r,
            mismatch,
            cost,
        )
        if i == 0:
            total = 0.0
            for j in range(n):
                total += cost[j]
                d_cur[j] = total
                l_cur[j] = j + 1
        else:
            left = d_prev[0] + cost[0]
            l_left = l_prev[0] + 1
            d_cur[0] = left
            l_cur[0] = l_left
            for j in range(1, n):
                diag = d_prev[j - 1]
                up = d_prev[j]
                # Ties: the diagonal, then (i−1, j), then (i, j−1). The better of diag
                # and up (diag on a tie) wins over left when <= left: the same choice
                # as "diag if diag <= up and diag <= left, elif up <= left up, else
                # left". Selects, not branches: the choices are hard to predict.
                take_diag = diag <= up * TIE_SCALE
                best = diag if take_diag else up
                l_best = l_prev[j - 1] if take_diag else l_prev[j]
                take_best = best <= left * TIE_SCALE
                left = (best if take_best else left) + cost[j]
                l_left = (l_best if take_best else l_left) + 1
                d_cur[j] = left
                l_cur[j] = l_left
        d_prev, d_cur = d_cur, d_prev
        l_prev, l_cur = l_cur, l_prev
    return d_prev[n - 1] / l_prev[n - 1]


@numba.njit(cache=True, parallel=True, nogil=True)
def _dtw_pairs_kernel(
    a: FloatArray,
    oa: NDArray[np.int64],
    b: FloatArray,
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
        cost = np.empty(max_len + _BLOCK)
        d_prev = np.empty(max_len)
        d_cur = np.empty(max_len)
        l_prev = np.empty(max_len, dtype=np.int64)
        l_cur = np.empty(max_len, dtype=np.int64)
        for k in range(c * per_chunk, min(n_pairs, (c + 1) * per_chunk)):
            i = pairs[k, 0]
            j = pairs[k, 1]
            out[k] = _dtw_kernel(
                a,
                oa[i],
                oa[i + 1] - oa[i],
                b,
                ob[j],
                ob[j + 1] - ob[j],
                inv_alpha_t,
                inv_alpha_r,
                beta,
                cost,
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
    columns_a = _columns(a)
    columns_b = columns_a if b is a else _columns(b)
    return np.asarray(
        _dtw_pairs_kernel(
            columns_a,
            a.offsets,
            columns_b,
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


def dtw_mt_paired(
    a: Sequence[Trajectory] | PackedTrajectories,
    b: Sequence[Trajectory] | PackedTrajectories,
    config: DTWConfig | None = None,
) -> FloatArray:
    """DTW-MT of ``a[k]`` and ``b[k]`` for every k: (K,). The two must be as long."""
    config = config or DTWConfig()
    pa = a if isinstance(a, PackedTrajectories) else pack(a, config)
    pb = b if isinstance(b, PackedTrajectories) else pack(b, config)
    if len(pa) != len(pb):
        raise ValueError(
            f"paired DTW-MT needs as many trajectories in a ({len(pa)}) as in b ({len(pb)})"
        )
    index = np.arange(len(pa), dtype=np.int64)
    return _run_in_chunks(pa, pb, np.column_stack([index, index]), config, False)


def dtw_mt_pairs(
    a: Sequence[Trajectory] | PackedTrajectories,
    b: Sequence[Trajectory] | PackedTrajectories,
    pairs: ArrayLike,
    config: DTWConfig | None = None,
) -> FloatArray:
    """DTW-MT of ``a[i]`` and ``b[j]`` for each row (i, j) of ``pairs`` (P, 2): (P,).

    One compiled call for any set of pairs (the within-task pairs of many tasks at once,
    say), on every core. ``a`` and ``b`` may be the same packed set.
    """
    config = config or DTWConfig()
    pa = a if isinstance(a, PackedTrajectories) else pack(a, config)
    pb = pa if b is a else (b if isinstance(b, PackedTrajectories) else pack(b, config))
    index = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(index) and (
        index.min() < 0 or index[:, 0].max() >= len(pa) or index[:, 1].max() >= len(pb)
    ):
        raise ValueError(f"pairs index outside a ({len(pa)}) or b ({len(pb)})")
    return _run_in_chunks(pa, pb, index, config, False)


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
