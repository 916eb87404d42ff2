"""Trajectories as JSON rows ``[g, tx, ty, tz, qx, qy, qz, qw]`` (exact round-trip)."""

from __future__ import annotations

from typing import Any

import numpy as np

from robobarista_core.trajectory import Trajectory


def trajectory_rows(trajectory: Trajectory) -> list[list[Any]]:
    rows: list[list[Any]] = []
    for g, t, q in zip(
        trajectory.gripper.tolist(),
        trajectory.translations.tolist(),
        trajectory.rotations.tolist(),
        strict=True,
    ):
        rows.append([int(g), *t, *q])
    return rows


def trajectory_from_rows(rows: list[list[Any]]) -> Trajectory:
    array = np.asarray([row[1:] for row in rows], dtype=np.float64).reshape(-1, 7)
    return Trajectory(np.asarray([int(row[0]) for row in rows]), array[:, :3], array[:, 3:])
