"""The floor or table plane of a scene, hence gravity, and the z-up world frame it gives.

A scanned appliance stands on a counter or a floor. :func:`estimate_support_plane` finds
that plane with open3d's RANSAC (``segment_plane``), refits it to its inliers by least
squares, and orients its normal *up*: away from the support, towards the bulk of the
points that are not on the plane (the appliance), or towards an ``up_hint`` when the
caller knows roughly where up is. The :class:`SupportPlane` it returns carries the rigid
transform to the world frame of the platform: z up (against gravity), the plane at
z = 0. A person who sees it upside down calls :meth:`SupportPlane.flipped`; one who
knows better gives the plane with :meth:`SupportPlane.from_coefficients`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robobarista_core.errors import ConfigError, SegmentationError

FloatArray = NDArray[np.float64]
#: Up in a depth sensor's own frame (x right, y down, z forward, as PCL, ROS optical frames
#: and this project's simulated Kinect store a frame) when the sensor is held upright:
#: the ``up_hint`` for a single frame that is not yet in a world frame. (A wall facing a
#: sensor is often a larger plane than the counter it looks down on.)
SENSOR_FRAME_UP = (0.0, -1.0, 0.0)
#: What decided the direction of the normal (up).
Orientation = Literal["points", "sensor", "hint", "given", "flipped"]


@dataclass(frozen=True)
class PlaneConfig:
    """RANSAC parameters of :func:`estimate_support_plane`.

    ``distance_threshold``: metres from the plane that count as inliers (a Kinect's
    depth noise at 1–2 m is a few mm). ``iterations``: RANSAC trials. ``max_tilt_deg``:
    with an ``up_hint``, the largest angle between a plane's normal and the hint that is
    accepted. ``candidates``: planes tried, largest first, before giving up on the hint.
    ``seed``: the random seed of the sample and of open3d (with the refit to a fixed
    point, the result is deterministic for a given input). ``sample_points``: RANSAC runs
    on at most this many points, drawn at random; the plane is then refit to its inliers
    among all points.
    """

    distance_threshold: float = 0.01
    iterations: int = 1000
    max_tilt_deg: float = 45.0
    candidates: int = 4
    seed: int = 0
    sample_points: int = 50_000

    def __post_init__(self) -> None:
        if not (math.isfinite(self.distance_threshold) and self.distance_threshold > 0):
            raise ConfigError(
                f"distance_threshold must be a positive number of metres, "
                f"got {self.distance_threshold!r}"
            )
        if self.iterations < 1 or self.candidates < 1:
            raise ConfigError("iterations and candidates must be at least 1")
        if self.sample_points < 3:
            raise ConfigError(f"sample_points must be at least 3, got {self.sample_points!r}")
        if not (0 < self.max_tilt_deg <= 90):
            raise ConfigError(f"max_tilt_deg must lie in (0, 90], got {self.max_tilt_deg!r}")


@dataclass(frozen=True, eq=False)
class SupportPlane:
    """The support plane of a scene and the world frame it defines.

    ``coefficients``: (4,) float64 (a, b, c, d) with (a, b, c) the unit normal pointing
    up and ``a·x + b·y + c·z + d = 0`` on the plane (input frame, metres).
    ``inliers``: (K,) int64 indices of the input points within the RANSAC threshold.
    ``rotation`` (3, 3) and ``translation`` (3,) metres map input points to the world
    frame, ``world = rotation @ p + translation``: z along the normal, the plane at z = 0,
    the input origin (a depth sensor's position) straight above (or below) the world
    origin. ``orientation``: what decided the normal's direction.
    """

    coefficients: FloatArray
    inliers: NDArray[np.int64]
    rotation: FloatArray
    translation: FloatArray
    orientation: Orientation
    config: PlaneConfig = field(default_factory=PlaneConfig)

    @property
    def normal(self) -> FloatArray:
        """(3,) unit normal, up (against gravity), in the input frame."""
        return self.coefficients[:3]

    @property
    def gravity(self) -> FloatArray:
        """(3,) unit direction of gravity in the input frame (the normal, negated)."""
        return -self.coefficients[:3]

    @property
    def inlier_count(self) -> int:
        return int(self.inliers.shape[0])

    @property
    def transform(self) -> FloatArray:
        """(4, 4) homogeneous world-from-input transform."""
        matrix = np.eye(4)
        matrix[:3, :3] = self.rotation
        matrix[:3, 3] = self.translation
        return matrix

    def to_world(self, points: ArrayLike) -> FloatArray:
        """(N, 3) metres in the world frame (z up, the plane at z = 0) of input points (N, 3)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return p @ self.rotation.T + self.translation

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """(N,) metres above (positive) or below the plane of input points (N, 3)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return p @ self.coefficients[:3] + self.coefficients[3]

    def flipped(self) -> SupportPlane:
        """The same plane with up and down exchanged (normal and world z negated)."""
        return _make(-self.coefficients, self.inliers, "flipped", self.config)

    @classmethod
    def from_coefficients(
        cls,
        coefficients: ArrayLike,
        inliers: ArrayLike | None = None,
        *,
        orientation: Orientation = "given",
    ) -> SupportPlane:
        """A plane given as (a, b, c, d), (a, b, c) pointing up (normalised here)."""
        values = np.asarray(coefficients, dtype=np.float64).reshape(-1)
        if values.shape != (4,) or not np.all(np.isfinite(values)):
            raise SegmentationError("a plane is four finite numbers a, b, c, d")
        norm = float(np.linalg.norm(values[:3]))
        if norm < 1e-12:
            raise SegmentationError("a plane's normal (a, b, c) must not be zero")
        indices = np.zeros(0, dtype=np.int64) if inliers is None else np.asarray(inliers)
        return _make(values / norm, indices.astype(np.int64), orientation, PlaneConfig())

    def tilt_deg(self, other: SupportPlane) -> float:
        """Angle in degrees between this plane's normal and ``other``'s."""
        cosine = float(np.clip(self.normal @ other.normal, -1.0, 1.0))
        return math.degrees(math.acos(cosine))


def rotation_to_z(normal: ArrayLike) -> FloatArray:
    """(3, 3) the smallest rotation taking the unit vector ``normal`` (3,) to +z
    (for ``normal`` = −z: half a turn about x)."""
    n = np.asarray(normal, dtype=np.float64)
    n = n / np.linalg.norm(n)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(n, z)
    s, c = float(np.linalg.norm(axis)), float(n @ z)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * cross + (1.0 - c) * (cross @ cross)


def _make(
    coefficients: FloatArray,
    inliers: NDArray[np.int64],
    orientation: Orientation,
    config: PlaneConfig,
) -> SupportPlane:
    n, d = coefficients[:3], float(coefficients[3])
    rotation = rotation_to_z(n)
    foot = -d * n  # the point of the plane nearest the input origin
    translation = -(rotation @ foot)
    for array in (coefficients, inliers, rotation, translation):
        array.setflags(write=False)
    return SupportPlane(
        coefficients=coefficients,
        inliers=inliers,
        rotation=rotation,
        translation=translation,
        orientation=orientation,
        config=config,
    )


def estimate_support_plane(
    points: ArrayLike,
    *,
    up_hint: ArrayLike | None = None,
    sensor_origin: ArrayLike = (0.0, 0.0, 0.0),
    config: PlaneConfig | None = None,
) -> SupportPlane:
    """The floor or table plane of a scene, its normal pointing up.

    ``points``: (N, 3) metres, finite, N >= 3. The largest plane (open3d RANSAC) is
    taken — or, with ``up_hint`` (3,), the largest of up to ``config.candidates`` planes
    whose normal lies within ``config.max_tilt_deg`` of the hint. The plane is refit to
    its inliers among all points by least squares until they no longer change. Its
    normal points along the hint when one is given; else towards the side of the plane
    that holds more of the other points (the appliance stands on its support); on a tie,
    towards ``sensor_origin`` (the depth sensor, the input origin for a single frame).

    Raises :class:`SegmentationError` for too few points or when no plane fits the hint.
    """
    import open3d as o3d

    config = config or PlaneConfig()
    p = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    if len(p) < 3:
        raise SegmentationError(f"a plane needs at least 3 points, got {len(p)}")
    if not np.all(np.isfinite(p)):
        raise SegmentationError("the points hold NaN or infinite coordinates")
    hint = None
    if up_hint is not None:
        hint = np.asarray(up_hint, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(hint)) and np.linalg.norm(hint) > 0):
            raise SegmentationError("up_hint must be a finite, non-zero vector")
        hint = hint / np.linalg.norm(hint)

    o3d.utility.random.seed(config.seed)
    remaining = np.arange(len(p))
    if len(p) > config.sample_points:
        rng = np.random.default_rng(config.seed)
        remaining = np.sort(rng.choice(len(p), config.sample_points, replace=False))
    chosen: NDArray[np.int64] | None = None
    for _ in range(config.candidates if hint is not None else 1):
        if len(remaining) < 3:
            break
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p[remaining]))
        model, picked_list = cloud.segment_plane(
            distance_threshold=config.distance_threshold,
            ransac_n=3,
            num_iterations=config.iterations,
        )
        picked = np.asarray(picked_list, dtype=np.int64)
        if len(picked) < 3:
            break
        normal = np.asarray(model[:3], dtype=np.float64)
        normal /= np.linalg.norm(normal)
        if hint is None or _angle_deg(abs(float(normal @ hint))) <= config.max_tilt_deg:
            # the inliers among all points, then among them those near the refit plane
            offset = float(model[3]) / float(np.linalg.norm(model[:3]))
            near = np.abs(p @ normal + offset) <= config.distance_threshold
            chosen = np.flatnonzero(near)
            break
        remaining = np.delete(remaining, picked)
    if chosen is None:
        raise SegmentationError(
            f"no plane with a normal within {config.max_tilt_deg:g}° of the up hint "
            f"among the {config.candidates} largest planes"
        )

    # Least squares on the inliers, repeated until the inlier set no longer changes: open3d
    # runs its RANSAC trials on several threads, so its model varies in the last digits
    # from run to run; the fixed point of the refit does not.
    inliers = chosen
    for _ in range(_REFITS):
        normal, offset = _fit_plane(p[inliers])
        distances = p @ normal + offset
        refit = np.flatnonzero(np.abs(distances) <= config.distance_threshold).astype(np.int64)
        if len(refit) < 3 or np.array_equal(refit, inliers):
            break
        inliers = refit
    orientation: Orientation
    if hint is not None:
        sign, orientation = (1.0 if normal @ hint >= 0 else -1.0), "hint"
    else:
        above = int(np.count_nonzero(distances > config.distance_threshold))
        below = int(np.count_nonzero(distances < -config.distance_threshold))
        if above != below:
            sign, orientation = (1.0 if above > below else -1.0), "points"
        else:
            origin = np.asarray(sensor_origin, dtype=np.float64).reshape(3)
            sign, orientation = (1.0 if origin @ normal + offset >= 0 else -1.0), "sensor"
    coefficients = sign * np.append(normal, offset)
    return _make(coefficients, inliers, orientation, config)


#: At most this many least-squares refits of the RANSAC plane.
_REFITS = 10


def _fit_plane(points: FloatArray) -> tuple[FloatArray, float]:
    """Least-squares plane (unit normal, offset) of (K, 3) points: the smallest principal axis."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[-1] / np.linalg.norm(vt[-1])
    return normal, -float(normal @ centre)


def _angle_deg(cosine: float) -> float:
    return math.degrees(math.acos(min(1.0, max(-1.0, cosine))))
