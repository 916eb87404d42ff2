"""Smooth interpolation and length normalisation of trajectories.

Both work segment by segment, where a *segment* is a maximal run of waypoints in
one gripper state; consecutive segments share the pose at which the gripper
changes. Nothing is ever interpolated across a change of gripper state.
"""

from __future__ import annotations

import itertools
import math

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
    distance = np.linalg.norm(np.diff(translations, axis=0), axis=1)
    angle = np.degrees(rotations.angle_between(quaternions[:-1], quaternions[1:]))
    return np.maximum(distance / config.max_step_m, angle / config.max_step_deg)


def smooth(trajectory: Trajectory, config: InterpolationConfig | None = None) -> Trajectory:
    """The smooth trajectory: at most 1 cm and 5° (by default) between waypoints.

    Between two consecutive waypoints of the same state,
    ``ceil(max(distance / 1 cm, angle / 5°))`` evenly spaced steps (start included,
    end excluded; translation lerp, rotation slerp); the last waypoint is appended;
    a change of gripper state is not interpolated across.
    """
    config = config or InterpolationConfig()
    t = trajectory.translations
    q = trajectory.rotations
    g = trajectory.gripper
    n = len(trajectory)
    if n == 1:
        return trajectory
    lengths = step_lengths(t, q, config)
    out_t: list[NDArray[np.float64]] = []
    out_q: list[NDArray[np.float64]] = []
    out_g: list[NDArray[np.int8]] = []
    for i in range(n - 1):
        steps = 1 if g[i] != g[i + 1] else max(1, math.ceil(lengths[i] - _STEP_SLACK))
        if steps == 1:
            out_t.append(t[i : i + 1])
            out_q.append(q[i : i + 1])
        else:
            fractions = np.arange(steps, dtype=np.float64) / steps
            out_t.append(t[i] + fractions[:, None] * (t[i + 1] - t[i]))
            out_q.append(rotations.slerp(q[i], q[i + 1], fractions))
            out_q[-1][0] = q[i]
        out_g.append(np.full(steps, g[i], dtype=np.int8))
    out_t.append(t[-1:])
    out_q.append(q[-1:])
    out_g.append(g[-1:])
    return Trajectory(np.concatenate(out_g), np.concatenate(out_t), np.concatenate(out_q))


def segments(trajectory: Trajectory) -> list[tuple[int, int]]:
    """``[start, stop)`` index ranges of the maximal runs of one gripper state."""
    bounds = [0, *trajectory.gripper_changes, len(trajectory)]
    return list(itertools.pairwise(bounds))


def minimum_normalized_length(trajectory: Trajectory) -> int:
    """The fewest waypoints :func:`normalize_length` can keep every gripper change in."""
    total = 0
    t, q = trajectory.translations, trajectory.rotations
    for start, stop in segments(trajectory):
        moves = not (np.all(t[start:stop] == t[start]) and np.all(q[start:stop] == q[start]))
        total += 2 if moves else 1
    return total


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
        if j == count - 1:
            out_t[j], out_q[j] = t[-1], q[-1]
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
    needed = minimum_normalized_length(trajectory)
    if length < needed:
        raise TrajectoryError(
            f"cannot normalise to {length} waypoints: this trajectory needs at least {needed} "
            "to keep its gripper changes"
        )
    t, q, g = trajectory.translations, trajectory.rotations, trajectory.gripper
    spans = segments(trajectory)
    lengths = np.array(
        [float(step_lengths(t[a:b], q[a:b], config).sum()) if b - a > 1 else 0.0 for a, b in spans]
    )
    minimum = [2 if length_k > 0 else 1 for length_k in lengths.tolist()]
    counts = _allocate(lengths, minimum, length)
    out_t, out_q, out_g = [], [], []
    for (a, b), count in zip(spans, counts, strict=True):
        seg_t, seg_q = _resample_segment(t[a:b], q[a:b], count, config)
        out_t.append(seg_t)
        out_q.append(seg_q)
        out_g.append(np.full(count, g[a], dtype=np.int8))
    return Trajectory(np.concatenate(out_g), np.concatenate(out_t), np.concatenate(out_q))
