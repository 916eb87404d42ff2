"""Trajectories as JSON rows ``[g, tx, ty, tz, qx, qy, qz, qw]`` (exact round-trip), and
whether a submission is its seed unchanged."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robobarista_core.errors import TrajectoryError
from robobarista_core.learning.features import training_problem
from robobarista_core.rotations import angle_between
from robobarista_core.trajectory import Trajectory

#: A submission is its seed *unchanged* (the ``unchanged_seed`` check) when it has the
#: same waypoints with the same gripper states, each within these of the seed's pose:
#: 1 mm and 0.5° absorb a browser's rounding and a nudge no one meant; anything more is
#: an edit. The editor gets them in the assignment's ``checks`` and makes the same test.
UNCHANGED_SEED_M = 0.001
UNCHANGED_SEED_DEG = 0.5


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


@dataclass(frozen=True)
class StoredPoses:
    """The arrays of a stored trajectory, not validated again (it was when stored): what
    the core's smoothing and DTW-MT read (:class:`robobarista_core.interpolation.Poses`)."""

    gripper: NDArray[np.int8]
    translations: NDArray[np.float64]
    rotations: NDArray[np.float64]


def poses_from_rows(rows: list[list[Any]]) -> StoredPoses:
    array = np.asarray(rows, dtype=np.float64).reshape(-1, 8)
    return StoredPoses(array[:, 0].astype(np.int8), array[:, 1:4], array[:, 4:8])


def trajectory_from_rows(rows: list[list[Any]]) -> Trajectory:
    array = np.asarray([row[1:] for row in rows], dtype=np.float64).reshape(-1, 7)
    return Trajectory(np.asarray([int(row[0]) for row in rows]), array[:, :3], array[:, 3:])


def stored_training_problem(rows: list[list[Any]]) -> str | None:
    """Why a model cannot learn from a stored trajectory (what retraining says when it
    leaves it out), or None."""
    try:
        return training_problem(trajectory_from_rows(rows))
    except TrajectoryError as error:
        return unreadable(error)


def unreadable(error: TrajectoryError) -> str:
    """The reason given for a stored trajectory that the core refuses to read."""
    return f"its stored trajectory cannot be read: {error}"


def unchanged_seed(rows: Sequence[Sequence[float]], seed: Sequence[Sequence[float]]) -> bool:
    """Whether trajectory ``rows`` are the ``seed``'s, to :data:`UNCHANGED_SEED_M` and
    :data:`UNCHANGED_SEED_DEG` per waypoint (rows as :func:`trajectory_rows`)."""
    if len(rows) != len(seed) or any(len(row) != 8 for row in (*rows, *seed)):
        return False
    a = np.asarray(rows, dtype=np.float64).reshape(-1, 8)
    b = np.asarray(seed, dtype=np.float64).reshape(-1, 8)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))) or np.any(a[:, 0] != b[:, 0]):
        return False
    moved = np.linalg.norm(a[:, 1:4] - b[:, 1:4], axis=1)
    turned = angle_between(a[:, 4:8], b[:, 4:8])
    return bool(
        np.all(moved <= UNCHANGED_SEED_M) and np.all(turned <= math.radians(UNCHANGED_SEED_DEG))
    )
