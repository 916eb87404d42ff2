"""The waypoint-by-waypoint smoothing (the definition, one segment at a time), the
yardstick of the vectorised :func:`robobarista_core.interpolation.smooth_batch`."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from robobarista_core import rotations
from robobarista_core.config import InterpolationConfig
from robobarista_core.interpolation import step_lengths
from robobarista_core.trajectory import Trajectory

#: The same slack on step counts as the core's.
STEP_SLACK = 1e-9


def smooth_reference(
    trajectory: Trajectory, config: InterpolationConfig | None = None
) -> Trajectory:
    config = config or InterpolationConfig()
    t, q, g = trajectory.translations, trajectory.rotations, trajectory.gripper
    n = len(trajectory)
    if n == 1:
        return trajectory
    lengths = step_lengths(t, q, config)
    out_t: list[NDArray[np.float64]] = []
    out_q: list[NDArray[np.float64]] = []
    out_g: list[NDArray[np.int8]] = []
    for i in range(n - 1):
        steps = 1 if g[i] != g[i + 1] else max(1, math.ceil(lengths[i] - STEP_SLACK))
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
