"""The part frame, in which trajectories are stored and transferred.

Origin at the centroid of the part's points; z up (−z along gravity, world z is
up); x along the principal axis of the points projected on the horizontal plane,
signed to point towards the viewpoint (the sensor, at the world origin by
default); y = z × x. A trajectory in the part frame needs no change when the part
moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robobarista_core import rotations
from robobarista_core.errors import RobobaristaError
from robobarista_core.trajectory import Trajectory

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PartFrame:
    """A rigid frame: ``origin`` (3,) metres and ``rotation`` (3, 3) whose columns are
    the frame's x, y, z axes in world coordinates."""

    origin: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...]

    @classmethod
    def make(cls, origin: ArrayLike, rotation: ArrayLike) -> PartFrame:
        o = np.asarray(origin, dtype=np.float64).reshape(3)
        R = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise RobobaristaError("a part frame rotation must be a proper orthonormal matrix")
        rows = R.tolist()
        return cls(
            (o[0].item(), o[1].item(), o[2].item()),
            tuple((row[0], row[1], row[2]) for row in rows),
        )

    @classmethod
    def identity(cls) -> PartFrame:
        return cls.make(np.zeros(3), np.eye(3))

    @property
    def origin_array(self) -> FloatArray:
        return np.asarray(self.origin, dtype=np.float64)

    @property
    def matrix(self) -> FloatArray:
        return np.asarray(self.rotation, dtype=np.float64)

    @property
    def quaternion(self) -> FloatArray:
        return rotations.from_matrix(self.matrix)

    # -- points ----------------------------------------------------------------------
    def points_to_part(self, points: ArrayLike) -> FloatArray:
        """World points (N, 3) → part-frame points (N, 3)."""
        return (np.asarray(points, dtype=np.float64) - self.origin_array) @ self.matrix

    def points_to_world(self, points: ArrayLike) -> FloatArray:
        """Part-frame points (N, 3) → world points (N, 3)."""
        return np.asarray(points, dtype=np.float64) @ self.matrix.T + self.origin_array

    # -- trajectories ------------------------------------------------------------------
    def trajectory_to_part(self, trajectory: Trajectory) -> Trajectory:
        inverse = rotations.conjugate(self.quaternion)
        return trajectory.with_poses(
            self.points_to_part(trajectory.translations),
            rotations.multiply(inverse, trajectory.rotations),
        )

    def trajectory_to_world(self, trajectory: Trajectory) -> Trajectory:
        return trajectory.with_poses(
            self.points_to_world(trajectory.translations),
            rotations.multiply(self.quaternion, trajectory.rotations),
        )


def part_frame_from_points(
    points: ArrayLike, *, viewpoint: ArrayLike = (0.0, 0.0, 0.0)
) -> PartFrame:
    """The part frame of a part's world-frame points (N, 3), N >= 1.

    x lies along the principal axis of the points projected on the horizontal plane;
    of its two directions, the one that puts the viewpoint at a bearing in (−135°, 45°]
    of the part frame's xy-plane: a part seen end-on (its axis within 45° of the line
    of sight) has x towards the viewer, and a part seen broadside (a button, a dial, a
    handle facing the sensor) has the viewer on its −y side. Either way the sign is
    stable under the small changes of pose between two scans of the same kind of part;
    "x towards the viewer" alone flips a broadside part's frame by a half turn with a
    few degrees of yaw. With fewer than two distinct horizontal positions the principal
    axis is undefined and x points at the viewpoint (or along world x).
    """
    xyz = np.asarray(points, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3 or len(xyz) == 0:
        raise RobobaristaError(f"a part needs points of shape (N, 3), N >= 1; got {xyz.shape}")
    if not np.all(np.isfinite(xyz)):
        raise RobobaristaError("part points contain NaN or infinite values")
    origin = xyz.mean(axis=0)
    horizontal = xyz[:, :2] - origin[:2]
    towards_view = np.asarray(viewpoint, dtype=np.float64)[:2] - origin[:2]
    covariance = horizontal.T @ horizontal / max(len(xyz), 1)
    eigenvalues, eigenvectors = np.linalg.eigh(covariance)
    if eigenvalues[-1] <= 1e-12:
        axis = towards_view if np.linalg.norm(towards_view) > 1e-9 else np.array([1.0, 0.0])
    else:
        axis = eigenvectors[:, -1]
    axis = axis / np.linalg.norm(axis)
    # (x − y)·v with y = z × x: positive when the viewer's bearing lies in (−135°, 45°].
    bearing = float((axis[0] + axis[1]) * towards_view[0] + (axis[1] - axis[0]) * towards_view[1])
    if bearing < -1e-9 or (
        abs(bearing) <= 1e-9 and (axis[0] < 0 or (axis[0] == 0 and axis[1] < 0))
    ):
        axis = -axis
    x = np.array([axis[0], axis[1], 0.0])
    z = np.array([0.0, 0.0, 1.0])
    y = np.cross(z, x)
    return PartFrame.make(origin, np.column_stack([x, y, z]))
