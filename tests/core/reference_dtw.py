"""A plain, obviously correct pure-Python DTW-MT, the yardstick of the compiled kernel.

Written straight from the definition in DESIGN.md ("Core concepts", DTW-MT), with
full D and path-length matrices and no tricks; the tests check the kernel against
it and ``benchmarks/dtw.py`` times the kernel against it.
"""

from __future__ import annotations

import math

from robobarista_core.config import DTWConfig
from robobarista_core.dtw import TIE_TOLERANCE
from robobarista_core.interpolation import smooth
from robobarista_core.trajectory import Trajectory

Pose = tuple[int, tuple[float, float, float], tuple[float, float, float, float]]


def rotation_angle(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """Angle (radians, in [0, π]) of the rotation between unit quaternions a and b.

    q and −q are the same rotation, so b is flipped to make a·b >= 0; then the angle
    is 4·atan2(‖a − b‖, ‖a + b‖) (exact 0 for equal rotations, accurate near 0).
    """
    if sum(x * y for x, y in zip(a, b, strict=True)) < 0.0:
        b = tuple(-y for y in b)
    minus = math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b, strict=True)))
    plus = math.sqrt(sum((x + y) ** 2 for x, y in zip(a, b, strict=True)))
    return 4.0 * math.atan2(minus, plus)


def local_cost(a: Pose, b: Pose, config: DTWConfig) -> float:
    """c(a, b) = w(a)·w(b)·(d_T/α_T + d_R/α_R)·(1 + β·d_G), w(x) = exp(−γ·‖t_x‖)."""
    (ga, ta, qa), (gb, tb, qb) = a, b
    d_t = math.dist(ta, tb)
    d_r = rotation_angle(qa, qb)
    d_g = 1.0 if ga != gb else 0.0
    w_a = math.exp(-config.gamma * math.hypot(*ta))
    w_b = math.exp(-config.gamma * math.hypot(*tb))
    mismatch = 1.0 + config.beta * d_g
    return w_a * w_b * (d_t / config.alpha_t_m + d_r / config.alpha_r_rad) * mismatch


def poses(trajectory: Trajectory) -> list[Pose]:
    """The waypoints as plain tuples, quaternions normalised."""
    out: list[Pose] = []
    for g, t, q in zip(
        trajectory.gripper.tolist(),
        trajectory.translations.tolist(),
        trajectory.rotations.tolist(),
        strict=True,
    ):
        norm = math.sqrt(sum(v * v for v in q))
        out.append((g, (t[0], t[1], t[2]), (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)))
    return out


def dtw_mt_reference(a: Trajectory, b: Trajectory, config: DTWConfig | None = None) -> float:
    """DTW-MT of a and b, made smooth first: D(m−1, n−1) / (length of the chosen path)."""
    return dtw_mt_reference_detail(a, b, config)[0]


def dtw_mt_reference_detail(
    a: Trajectory, b: Trajectory, config: DTWConfig | None = None
) -> tuple[float, float]:
    """``(DTW-MT, closest call)``: the value, and over every cell the least relative gap
    between the chosen candidate and a rival of another path length (0 for an exact tie;
    ties of zeros, as on a shared start, are left out).

    A closest call below :data:`TIE_TOLERANCE` is a tie, decided by the tie rule; there
    DTW-MT(a, b) and DTW-MT(b, a) may differ, since swapping a and b swaps the
    preferences of (i−1, j) and (i, j−1).
    """
    config = config or DTWConfig()
    closest = math.inf
    pa = poses(smooth(a, config.interpolation))
    pb = poses(smooth(b, config.interpolation))
    m, n = len(pa), len(pb)
    D = [[0.0] * n for _ in range(m)]
    L = [[0] * n for _ in range(m)]  # waypoint pairs on the chosen path to (i, j)
    for i in range(m):
        for j in range(n):
            c = local_cost(pa[i], pb[j], config)
            if i == 0 and j == 0:
                D[i][j], L[i][j] = c, 1
            elif i == 0:  # first row: cumulative, from the left
                D[i][j], L[i][j] = D[i][j - 1] + c, L[i][j - 1] + 1
            elif j == 0:  # first column: cumulative, from above
                D[i][j], L[i][j] = D[i - 1][j] + c, L[i - 1][j] + 1
            else:
                diag, up, left = D[i - 1][j - 1], D[i - 1][j], D[i][j - 1]
                candidates = [(diag, L[i - 1][j - 1]), (up, L[i - 1][j]), (left, L[i][j - 1])]
                low, l_low = min(candidates)
                for value, length in candidates:  # rivals that would change the length
                    if length != l_low and low != 0.0:
                        closest = min(closest, (value - low) / max(abs(value), 1e-300))
                # Tie rule: the diagonal wins ties, then (i−1, j), then (i, j−1); a
                # candidate within a relative TIE_TOLERANCE of another ties with it.
                if diag <= up * (1.0 + TIE_TOLERANCE):
                    best, l_best = diag, L[i - 1][j - 1]
                else:
                    best, l_best = up, L[i - 1][j]
                if best <= left * (1.0 + TIE_TOLERANCE):
                    D[i][j], L[i][j] = best + c, l_best + 1
                else:
                    D[i][j], L[i][j] = left + c, L[i][j - 1] + 1
    return D[m - 1][n - 1] / L[m - 1][n - 1], closest
