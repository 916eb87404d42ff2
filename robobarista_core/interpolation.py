"""Smooth interpolation and length normalisation of trajectories.

Both work segment by segment, where a *segment* is a maximal run of waypoints in
one gripper state; consecutive segments share the pose at which the gripper
changes. Nothing is ever interpolated across a change of gripper state.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from robobarista_core import rotations
from robobarista_core.config import InterpolationConfig
from robobarista_core.errors import TrajectoryError
from robobarista_core.trajectory import Trajectory

#: Slack on step counts so that re-interpolating a smooth trajectory is the identity.
_STEP_SLACK = 1e-9


def step_lengths(
    translations: NDArray[np.float64],
    quaternions: NDArray[np.float64],
    config: InterpolationConfig,
) -> NDArray[np.float64]:
    """Length of each move between consecutive poses, in steps of the interpolation.

    ``translations`` (N, 3) metres, ``quaternions`` (N, 4). Returns (N−1,):
    ``max(distance / max_step_m, angle / max_step_deg)``.
    """
    return step_lengths_between(
        translations[:-1], translations[1:], quaternions[:-1], quaternions[1:], config
    )


def step_lengths_between(
    t0: NDArray[np.float64],
    t1: NDArray[np.float64],
    q0: NDArray[np.float64],
    q1: NDArray[np.float64],
    config: InterpolationConfig,
) -> NDArray[np.float64]:
    """:func:`step_lengths` of the moves from poses (t0, q0) to (t1, q1), (K, 3) and (K, 4)."""
    distance = np.linalg.norm(t1 - t0, axis=1)
    angle = np.degrees(rotations.angle_between(q0, q1))
    return np.maximum(distance / config.max_step_m, angle / config.max_step_deg)


class Poses(Protocol):
    """What smoothing reads of a trajectory: a :class:`Trajectory`, or the same arrays of
    one already validated (e.g. read back from storage): ``gripper`` (N,), ``translations``
    (N, 3), ``rotations`` (N, 4) unit quaternions."""

    @property
    def gripper(self) -> NDArray[np.int8]: ...
    @property
    def translations(self) -> NDArray[np.float64]: ...
    @property
    def rotations(self) -> NDArray[np.float64]: ...


@dataclass(frozen=True)
class SmoothBatch:
    """Smooth trajectories end to end: trajectory k is rows ``offsets[k]:offsets[k+1]`` of
    ``translations`` (M, 3) metres, ``rotations`` (M, 4) unit quaternions, ``gripper`` (M,)
    int8; ``offsets`` (K + 1,) int64."""

    translations: NDArray[np.float64]
    rotations: NDArray[np.float64]
    gripper: NDArray[np.int8]
    offsets: NDArray[np.int64]

    def __len__(self) -> int:
        return int(self.offsets.size - 1)

    def trajectory(self, k: int) -> Trajectory:
        a, b = int(self.offsets[k]), int(self.offsets[k + 1])
        return Trajectory(self.gripper[a:b], self.translations[a:b], self.rotations[a:b])


def smooth_batch(
    trajectories: Sequence[Poses], config: InterpolationConfig | None = None
) -> SmoothBatch:
    """:func:`smooth` of every trajectory at once, vectorised over all of them (the
    per-element arithmetic is :func:`smooth`'s, so the results are the same bits).

    Between two consecutive waypoints of the same state,
    ``ceil(max(distance / 1 cm, angle / 5°))`` evenly spaced steps (start included, end
    excluded; translation lerp, rotation slerp on the shorter arc); each trajectory's
    last waypoint is appended; a change of gripper state is not interpolated across.
    """
    config = config or InterpolationConfig()
    if not trajectories:
        return SmoothBatch(
            np.zeros((0, 3)), np.zeros((0, 4)), np.zeros(0, np.int8), np.zeros(1, np.int64)
        )
    sizes = np.array([len(traj.gripper) for traj in trajectories], dtype=np.int64)
    t = np.concatenate([traj.translations for traj in trajectories])
    q = np.concatenate([traj.rotations for traj in trajectories])
    g = np.concatenate([traj.gripper for traj in trajectories])
    ends = np.cumsum(sizes)
    last = np.zeros(len(t), dtype=bool)
    last[ends - 1] = True
    pairs = np.flatnonzero(~last)  # waypoint i and i + 1 of one trajectory
    lengths = step_lengths_between(t[pairs], t[pairs + 1], q[pairs], q[pairs + 1], config)
    rows = np.ones(len(t), dtype=np.int64)  # output rows from each waypoint
    same = g[pairs] == g[pairs + 1]
    rows[pairs[same]] = np.maximum(1, np.ceil(lengths[same] - _STEP_SLACK)).astype(np.int64)
    source = np.repeat(np.arange(len(t)), rows)
    step = np.arange(len(source)) - (np.cumsum(rows) - rows)[source]
    count = rows[source]
    fractions = step / count
    after = np.minimum(source + 1, len(t) - 1)
    out_t = t[source] + fractions[:, None] * (t[after] - t[source])
    kept = count == 1
    out_t[kept] = t[source[kept]]  # exactly (a lerp by 0 would turn -0.0 into 0.0)
    out_q = q[source].copy()
    inner = np.flatnonzero(step > 0)
    if len(inner):
        starts = np.flatnonzero(rows > 1)
        which = np.searchsorted(starts, source[inner])
        out_q[inner] = _slerp_rows(q[starts], q[starts + 1], which, fractions[inner])
    offsets = np.concatenate([[0], np.cumsum(np.add.reduceat(rows, ends - sizes))]).astype(np.int64)
    return SmoothBatch(out_t, out_q, g[source].astype(np.int8), offsets)


def _slerp_rows(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    which: NDArray[np.int64],
    fractions: NDArray[np.float64],
) -> NDArray[np.float64]:
    """:func:`rotations.slerp` from ``a[which[r]]`` to ``b[which[r]]`` at ``fractions[r]``,
    for every row r at once (the same operations, element by element)."""
    qa = rotations.normalize(a)
    qb = rotations.normalize(b)
    # np.dot per pair, as slerp takes it (a summed reduction could round differently)
    dots = np.array([float(np.dot(x, y)) for x, y in zip(qa, qb, strict=True)])
    sign = np.where(dots < 0.0, -1.0, 1.0)
    qb = qb * sign[:, None]
    dots = dots * sign
    qa, qb, dot = qa[which], qb[which], dots[which]
    f = fractions[:, None]
    out = np.empty((len(which), 4))
    near = dot > 0.9995  # nearly the same rotation: lerp then normalise is exact to rounding
    if near.any():
        out[near] = rotations.normalize(qa[near] + f[near] * (qb[near] - qa[near]))
    far = ~near
    if far.any():
        theta = np.arccos(dot[far])[:, None]
        sin_theta = np.sin(theta)
        wa = np.sin((1.0 - f[far]) * theta) / sin_theta
        wb = np.sin(f[far] * theta) / sin_theta
        out[far] = rotations.normalize(wa * qa[far] + wb * qb[far])
    return out


def smooth(trajectory: Trajectory, config: InterpolationConfig | None = None) -> Trajectory:
    """The smooth trajectory: at most 1 cm and 5° (by default) between waypoints
    (see :func:`smooth_batch`, which smooths many at once)."""
    if len(trajectory) == 1:
        return trajectory
    return smooth_batch([trajectory], config).trajectory(0)


def segments(trajectory: Trajectory) -> list[tuple[int, int]]:
    """``[start, stop)`` index ranges of the maximal runs of one gripper state."""
    bounds = [0, *trajectory.gripper_changes, len(trajectory)]
    return list(itertools.pairwise(bounds))


def _runs(
    trajectory: Trajectory, config: InterpolationConfig
) -> tuple[NDArray[np.float64], list[int]]:
    """Each run of one gripper state: its length (in interpolation steps) and the
    fewest samples that keep its ends: 1 for a run whose poses are all written alike,
    else 2 (a run may move and have no length, as from q to -q: both ends are kept)."""
    t, q = trajectory.translations, trajectory.rotations
    lengths, minimum = [], []
    for a, b in segments(trajectory):
        lengths.append(float(step_lengths(t[a:b], q[a:b], config).sum()) if b - a > 1 else 0.0)
        holds = np.all(t[a:b] == t[a]) and np.all(q[a:b] == q[a])
        minimum.append(1 if holds else 2)
    return np.array(lengths), minimum


def minimum_normalized_length(
    trajectory: Trajectory, config: InterpolationConfig | None = None
) -> int:
    """The fewest waypoints :func:`normalize_length` can keep every gripper change in."""
    return sum(_runs(trajectory, config or InterpolationConfig())[1])


def _allocate(lengths: NDArray[np.float64], minimum: list[int], total: int) -> list[int]:
    """Split ``total`` samples over segments: each its minimum, the rest by length.

    Largest-remainder rounding; ties go to the earlier segment, so it is deterministic.
    """
    counts = list(minimum)
    spare = total - sum(counts)
    weights = lengths.copy()
    if weights.sum() <= 0:
        weights = np.ones_like(weights)
    share = spare * weights / weights.sum()
    whole = np.floor(share + 1e-12).astype(int)
    for k, extra in enumerate(whole.tolist()):
        counts[k] += extra
    remainder = share - whole
    left = total - sum(counts)
    order = sorted(range(len(counts)), key=lambda k: (-remainder[k], k))
    for k in order[:left]:
        counts[k] += 1
    return counts


def _resample_segment(
    t: NDArray[np.float64],
    q: NDArray[np.float64],
    count: int,
    config: InterpolationConfig,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``count`` poses evenly spaced by step length along one segment, ends included."""
    if count == 1 or len(t) == 1:
        return np.repeat(t[:1], count, axis=0), np.repeat(q[:1], count, axis=0)
    cumulative = np.concatenate([[0.0], np.cumsum(step_lengths(t, q, config))])
    targets = np.linspace(0.0, cumulative[-1], count)
    out_t = np.empty((count, 3))
    out_q = np.empty((count, 4))
    for j, s in enumerate(targets.tolist()):
        if j in (0, count - 1):  # the ends as written (a run's first poses may not move)
            out_t[j], out_q[j] = (t[0], q[0]) if j == 0 else (t[-1], q[-1])
            continue
        k = int(np.searchsorted(cumulative, s, side="right") - 1)
        k = min(max(k, 0), len(t) - 2)
        span = cumulative[k + 1] - cumulative[k]
        f = 0.0 if span <= 0 else (s - cumulative[k]) / span
        out_t[j] = t[k] + f * (t[k + 1] - t[k])
        out_q[j] = q[k] if f == 0.0 else rotations.slerp(q[k], q[k + 1], [f])[0]
    return out_t, out_q


def normalize_length(
    trajectory: Trajectory, length: int, config: InterpolationConfig | None = None
) -> Trajectory:
    """Resample to exactly ``length`` waypoints, keeping every gripper change.

    Each segment keeps its first and last pose (one pose if it does not move), so the
    sequence of gripper states and the poses at which the gripper changes are kept;
    the other samples are spread over segments in proportion to their length and
    evenly along each segment.
    """
    config = config or InterpolationConfig()
    lengths, minimum = _runs(trajectory, config)
    if length < sum(minimum):
        raise TrajectoryError(
            f"cannot normalise to {length} waypoints: this trajectory needs at least "
            f"{sum(minimum)} to keep its gripper changes"
        )
    t, q, g = trajectory.translations, trajectory.rotations, trajectory.gripper
    counts = _allocate(lengths, minimum, length)
    out_t: list[NDArray[np.float64]] = []
    out_q: list[NDArray[np.float64]] = []
    out_g: list[NDArray[np.int8]] = []
    for (a, b), count in zip(segments(trajectory), counts, strict=True):
        seg_t, seg_q = _resample_segment(t[a:b], q[a:b], count, config)
        out_t.append(seg_t)
        out_q.append(seg_q)
        out_g.append(np.full(count, g[a], dtype=np.int8))
    return Trajectory(np.concatenate(out_g), np.concatenate(out_t), np.concatenate(out_q))
