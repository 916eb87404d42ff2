"""Hypothesis strategies for trajectories, shared by the core tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from robobarista_core.trajectory import GripperState, Trajectory, Waypoint

coordinates = st.floats(min_value=-0.4, max_value=0.4, allow_nan=False, width=64)
quaternion_parts = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False, width=64)


@st.composite
def unit_quaternions(draw: st.DrawFn) -> tuple[float, float, float, float]:
    q = np.array([draw(quaternion_parts) for _ in range(4)])
    norm = float(np.linalg.norm(q))
    if norm < 1e-3:
        q, norm = np.array([0.0, 0.0, 0.0, 1.0]), 1.0
    q = q / norm
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


@st.composite
def waypoints(draw: st.DrawFn) -> Waypoint:
    state = draw(st.sampled_from(list(GripperState)))
    t = [draw(coordinates) for _ in range(3)]
    return Waypoint.make(state, t, draw(unit_quaternions()))


def trajectories(min_size: int = 1, max_size: int = 8) -> st.SearchStrategy[Trajectory]:
    """Trajectories with gripper changes (held poses inserted where the state changes)."""
    return st.lists(waypoints(), min_size=min_size, max_size=max_size).map(
        Trajectory.from_waypoints
    )
