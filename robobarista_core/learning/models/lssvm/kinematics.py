"""The kinematic structure a trajectory shows: fitting a rotation or a line to the
segment of a trajectory that operates the part (no learning)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from robobarista_core import rotations
from robobarista_core.trajectory import GripperState, Trajectory

FloatArray = NDArray[np.float64]
JointType = Literal["revolute", "prismatic", "fixed"]
JOINT_TYPES: tuple[JointType, ...] = ("revolute", "prismatic", "fixed")
REVOLUTE, PRISMATIC, FIXED = 0, 1, 2
_CONTACT_M = 0.03
_MIN_ROTATION = math.radians(8.0)
_MIN_MOTION_M = 0.01


@dataclass(frozen=True)
class KinematicJoint:
    """A latent joint: its type, a centre (3,) and a unit axis (3,), part frame."""

    type: JointType
    centre: tuple[float, float, float]
    axis: tuple[float, float, float]


@dataclass(frozen=True)
class MotionFit:
    """What the operating segment of a trajectory says about the joint.

    ``rotation`` (rad) and ``rotation_axis``: the gripper's relative rotation over the
    segment; ``centre``, ``revolute_axis``, ``sweep`` (rad) and ``revolute_residual``
    (m): the best rotation about an axis; ``direction``, ``displacement`` (m) and
    ``line_residual`` (m): the best line.
    """

    rotation: float
    centre: FloatArray
    revolute_axis: FloatArray
    sweep: float
    revolute_residual: float
    direction: FloatArray
    displacement: float
    line_residual: float


def operating_segment(trajectory: Trajectory) -> tuple[FloatArray, FloatArray]:
    """Positions (k, 3) and rotations (k, 4) of the waypoints that operate the part.

    The waypoints in the holding state if there are two or more; else the contiguous
    run around the waypoint nearest the part (origin) that stays within 3 cm of that
    nearest distance.
    """
    t, q = trajectory.translations, trajectory.rotations
    holding = np.flatnonzero(trajectory.gripper == GripperState.HOLDING)
    if len(holding) >= 2:
        return t[holding[0] : holding[-1] + 1], q[holding[0] : holding[-1] + 1]
    distance = np.linalg.norm(t, axis=1)
    nearest = int(np.argmin(distance))
    near = distance <= distance[nearest] + _CONTACT_M
    start = nearest
    while start > 0 and near[start - 1]:
        start -= 1
    end = nearest
    while end + 1 < len(t) and near[end + 1]:
        end += 1
    return t[start : end + 1], q[start : end + 1]


def _unit(v: FloatArray, fallback: FloatArray) -> FloatArray:
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 1e-9 else fallback


def canonical_axis(axis: FloatArray) -> FloatArray:
    """An axis with its largest component positive (axes are unsigned here)."""
    return axis if axis[int(np.argmax(np.abs(axis)))] >= 0 else -axis


def fit_motion(trajectory: Trajectory) -> MotionFit:
    """Fit a rotation about an axis and a line to the operating segment."""
    t, q = operating_segment(trajectory)
    z = np.array([0.0, 0.0, 1.0])
    start, end = t[0], t[-1]
    # Line: principal direction of the positions.
    centred = t - t.mean(axis=0)
    if len(t) >= 2 and float(np.abs(centred).max()) > 1e-9:
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        direction = canonical_axis(vt[0])
        along = centred @ direction
        line_residual = float(
            np.sqrt(np.mean(np.sum((centred - np.outer(along, direction)) ** 2, 1)))
        )
    else:
        direction, line_residual = z.copy(), 0.0
    displacement = float(np.linalg.norm(end - start))
    # Rotation of the gripper over the segment.
    relative = rotations.multiply(q, rotations.conjugate(q[0]))  # q_k q_s⁻¹ (k, 4)
    relative *= np.where(relative[:, 3:] < 0, -1.0, 1.0)
    angles = 2.0 * np.arctan2(np.linalg.norm(relative[:, :3], axis=1), relative[:, 3])
    k_max = int(np.argmax(angles))
    rotation = float(angles[k_max])
    if rotation >= _MIN_ROTATION:
        axis = canonical_axis(_unit(relative[k_max, :3], z))
        R = rotations.to_matrix(relative)  # (k, 3, 3)
        A = (np.eye(3)[None] - R).reshape(-1, 3)
        b = (t - np.einsum("kij,j->ki", R, start)).reshape(-1)
        centre = np.linalg.lstsq(A, b, rcond=None)[0]  # min-norm: nearest the part origin
        predicted = np.einsum("kij,j->ki", R, start - centre) + centre
        residual = float(np.sqrt(np.mean(np.sum((t - predicted) ** 2, axis=1))))
        sweep = rotation
    else:
        axis, centre, residual, sweep = _circle_fit(t, direction)
    return MotionFit(
        rotation=rotation,
        centre=centre,
        revolute_axis=axis,
        sweep=sweep,
        revolute_residual=residual,
        direction=direction,
        displacement=displacement,
        line_residual=line_residual,
    )


def _circle_fit(
    t: FloatArray, direction: FloatArray
) -> tuple[FloatArray, FloatArray, float, float]:
    """Axis, centre, sweep and residual of a circle through positions ``t`` (k, 3)."""
    if len(t) < 3:
        return _perpendicular(direction), t.mean(axis=0), 1.0, 0.0
    mean = t.mean(axis=0)
    centred = t - mean
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    if s[1] < 1e-4:  # collinear: a circle of infinite radius; say it fits badly
        return canonical_axis(vt[-1]) if len(vt) == 3 else _perpendicular(direction), mean, 1.0, 0.0
    u, v = vt[0], vt[1]
    xy = np.column_stack([centred @ u, centred @ v])
    # Kåsa fit: x² + y² = 2ax + 2by + c.
    M = np.column_stack([2 * xy, np.ones(len(xy))])
    a, b, c = np.linalg.lstsq(M, (xy**2).sum(1), rcond=None)[0]
    radius = math.sqrt(max(c + a * a + b * b, 0.0))
    residual = float(np.sqrt(np.mean((np.linalg.norm(xy - [a, b], axis=1) - radius) ** 2)))
    angles = np.unwrap(np.arctan2(xy[:, 1] - b, xy[:, 0] - a))
    sweep = float(abs(angles[-1] - angles[0]))
    axis = canonical_axis(np.cross(u, v))
    return axis, mean + a * u + b * v, residual, sweep


def _perpendicular(direction: FloatArray) -> FloatArray:
    other = np.array([0.0, 0.0, 1.0]) if abs(direction[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return canonical_axis(_unit(np.cross(direction, other), other))


def geometric_type(fit: MotionFit) -> int:
    """The joint type that explains the motion best, without learning."""
    if fit.rotation < _MIN_ROTATION and fit.displacement < _MIN_MOTION_M:
        return FIXED
    if fit.rotation >= _MIN_ROTATION:
        return REVOLUTE
    arc = fit.sweep >= math.radians(15.0) and fit.revolute_residual < 0.5 * fit.line_residual
    return REVOLUTE if arc else PRISMATIC


def fit_joint(trajectory: Trajectory) -> KinematicJoint:
    """The geometric best-guess joint of a trajectory's operating segment."""
    fit = fit_motion(trajectory)
    kind = geometric_type(fit)
    axis = fit.revolute_axis if kind == REVOLUTE else fit.direction
    centre = fit.centre if kind == REVOLUTE else operating_segment(trajectory)[0][0]
    return KinematicJoint(
        JOINT_TYPES[kind],
        (float(centre[0]), float(centre[1]), float(centre[2])),
        (float(axis[0]), float(axis[1]), float(axis[2])),
    )
