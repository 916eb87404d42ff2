"""Waypoints and trajectories of a two-fingered gripper, in metres and unit quaternions.

A trajectory is a sequence of waypoints ``(g, tx, ty, tz, qx, qy, qz, qw)``. A change
of gripper state happens *at a pose*: the pose is held twice, once in each state,
then the motion goes on. :class:`Trajectory` keeps that invariant, so that it maps
one-to-one onto the Robobarista text format (a state line applies to the waypoints
after it, and a state line between waypoints changes the gripper at the last pose).
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robobarista_core.errors import TrajectoryError

#: Quaternions whose norm is within this of 1 are normalised; others are rejected.
QUATERNION_NORM_TOLERANCE = 1e-2
#: Within this of 1 a quaternion is unit to the precision of the dataset's files
#: (six decimals) and is kept as written, so that files round-trip exactly.
QUATERNION_KEEP_TOLERANCE = 1e-5


class GripperState(enum.IntEnum):
    """State of a two-fingered gripper. The value is the one-hot index in features."""

    OPEN = 0
    CLOSED = 1
    HOLDING = 2

    @property
    def token(self) -> str:
        """The word used in Robobarista trajectory files."""
        return _TOKENS[self]

    @classmethod
    def parse(cls, word: str) -> GripperState:
        """The state named by ``word`` (``open``, ``close``/``closed``, ``hold``/``holding``)."""
        try:
            return _BY_WORD[word.strip().lower()]
        except KeyError:
            known = ", ".join(sorted(_BY_WORD))
            raise TrajectoryError(
                f"unknown gripper state {word!r}; expected one of {known}"
            ) from None


_TOKENS = {GripperState.OPEN: "open", GripperState.CLOSED: "close", GripperState.HOLDING: "hold"}
_BY_WORD = {
    "open": GripperState.OPEN,
    "close": GripperState.CLOSED,
    "closed": GripperState.CLOSED,
    "hold": GripperState.HOLDING,
    "holding": GripperState.HOLDING,
}


def _check_quaternion(q: NDArray[np.float64], where: str) -> NDArray[np.float64]:
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise TrajectoryError(
            f"{where}: quaternion {q.tolist()} has norm {norm:.4f}; a rotation needs a unit "
            f"quaternion (x, y, z, w) (tolerance ±{QUATERNION_NORM_TOLERANCE})"
        )
    return q if abs(norm - 1.0) <= QUATERNION_KEEP_TOLERANCE else q / norm


@dataclass(frozen=True)
class Waypoint:
    """One gripper pose: ``translation`` (3,) in metres, ``rotation`` (4,) unit (x, y, z, w)."""

    gripper: GripperState
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]

    @classmethod
    def make(
        cls, gripper: GripperState | str, translation: ArrayLike, rotation: ArrayLike = (0, 0, 0, 1)
    ) -> Waypoint:
        state = gripper if isinstance(gripper, GripperState) else GripperState.parse(gripper)
        t = np.asarray(translation, dtype=np.float64).reshape(-1)
        q = np.asarray(rotation, dtype=np.float64).reshape(-1)
        if t.shape != (3,) or q.shape != (4,):
            raise TrajectoryError(
                f"a waypoint needs 3 translation and 4 rotation values, got {t.size} and {q.size}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise TrajectoryError(f"waypoint has a non-finite value: {t.tolist()} {q.tolist()}")
        q = _check_quaternion(q, "waypoint")
        return cls(
            state,
            (float(t[0]), float(t[1]), float(t[2])),
            (float(q[0]), float(q[1]), float(q[2]), float(q[3])),
        )


#: One entry of a trajectory file: a gripper state, or a pose ``(tx, ty, tz, qx, qy, qz, qw)``.
Entry = GripperState | tuple[float, float, float, float, float, float, float]


class Trajectory:
    """An immutable gripper trajectory.

    Attributes (read-only arrays):
        gripper: (N,) int8, :class:`GripperState` values
        translations: (N, 3) float64, metres
        rotations: (N, 4) float64, unit quaternions (x, y, z, w)

    Invariants, checked on construction: N >= 1; every number finite; quaternions
    of unit norm (normalised within :data:`QUATERNION_NORM_TOLERANCE`); where the
    gripper state changes between waypoints i−1 and i, their poses are equal.
    """

    __slots__ = ("gripper", "rotations", "translations")

    gripper: NDArray[np.int8]
    translations: NDArray[np.float64]
    rotations: NDArray[np.float64]

    def __init__(self, gripper: ArrayLike, translations: ArrayLike, rotations: ArrayLike) -> None:
        g = np.asarray(gripper)
        t = np.array(translations, dtype=np.float64, copy=True)
        q = np.array(rotations, dtype=np.float64, copy=True)
        if g.ndim != 1 or g.size == 0:
            raise TrajectoryError("a trajectory needs at least one waypoint")
        n = g.size
        if t.shape != (n, 3):
            raise TrajectoryError(f"translations must have shape ({n}, 3), got {t.shape}")
        if q.shape != (n, 4):
            raise TrajectoryError(f"rotations must have shape ({n}, 4), got {q.shape}")
        valid_states = {int(s) for s in GripperState}
        for i, value in enumerate(g.tolist()):
            if value not in valid_states:
                raise TrajectoryError(
                    f"waypoint {i}: unknown gripper state {value!r}; expected 0 (open), "
                    "1 (closed) or 2 (holding)"
                )
        for name, array in (("translation", t), ("rotation", q)):
            bad = np.flatnonzero(~np.all(np.isfinite(array), axis=1))
            if bad.size:
                i = int(bad[0])
                raise TrajectoryError(f"waypoint {i}: {name} {array[i].tolist()} is not finite")
        norms = np.linalg.norm(q, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE)
        if bad.size:
            i = int(bad[0])
            _check_quaternion(q[i], f"waypoint {i}")
        off_unit = np.abs(norms - 1.0) > QUATERNION_KEEP_TOLERANCE
        q[off_unit] /= norms[off_unit, None]
        g8 = g.astype(np.int8)
        changes = np.flatnonzero(g8[1:] != g8[:-1]) + 1
        for i in changes.tolist():
            if not (np.array_equal(t[i], t[i - 1]) and np.array_equal(q[i], q[i - 1])):
                before = GripperState(g8[i - 1]).name.lower()
                after = GripperState(g8[i]).name.lower()
                raise TrajectoryError(
                    f"waypoint {i}: the gripper changes from {before} "
                    f"to {after} while the pose moves; a gripper "
                    "change holds the pose (repeat the previous pose in the new state)"
                )
        g8.setflags(write=False)
        t.setflags(write=False)
        q.setflags(write=False)
        object.__setattr__(self, "gripper", g8)
        object.__setattr__(self, "translations", t)
        object.__setattr__(self, "rotations", q)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("Trajectory is immutable")

    def __reduce__(self) -> tuple[type[Trajectory], tuple[object, ...]]:
        return (Trajectory, (self.gripper, self.translations, self.rotations))

    # -- construction --------------------------------------------------------------
    @classmethod
    def from_waypoints(cls, waypoints: Iterable[Waypoint]) -> Trajectory:
        """Build from waypoints, inserting the held pose wherever the gripper changes."""
        states: list[int] = []
        poses: list[tuple[float, ...]] = []
        for wp in waypoints:
            pose = wp.translation + wp.rotation
            if states and states[-1] != wp.gripper and poses[-1] != pose:
                states.append(int(wp.gripper))
                poses.append(poses[-1])
            states.append(int(wp.gripper))
            poses.append(pose)
        if not poses:
            raise TrajectoryError("a trajectory needs at least one waypoint")
        array = np.asarray(poses, dtype=np.float64)
        return cls(np.asarray(states), array[:, :3], array[:, 3:])

    @classmethod
    def from_entries(cls, entries: Iterable[Entry]) -> Trajectory:
        """Build from file entries: gripper states and poses ``(tx, ty, tz, qx, qy, qz, qw)``.

        The first entry must be a state. A state after a pose changes the gripper at
        that pose. Raises :class:`TrajectoryError` naming the entry index.
        """
        state: GripperState | None = None
        states: list[int] = []
        poses: list[tuple[float, ...]] = []
        for k, entry in enumerate(entries):
            if isinstance(entry, GripperState):
                if poses and entry != state:
                    states.append(int(entry))
                    poses.append(poses[-1])
                state = entry
                continue
            if state is None:
                raise TrajectoryError(f"entry {k}: a trajectory must start with a gripper state")
            pose = tuple(float(v) for v in entry)
            if len(pose) != 7:
                raise TrajectoryError(f"entry {k}: a pose has 7 numbers, got {len(pose)}")
            states.append(int(state))
            poses.append(pose)
        if not poses:
            raise TrajectoryError("a trajectory needs at least one waypoint")
        array = np.asarray(poses, dtype=np.float64)
        return cls(np.asarray(states), array[:, :3], array[:, 3:])

    def entries(self) -> list[Entry]:
        """The file entries of this trajectory (inverse of :meth:`from_entries`)."""
        out: list[Entry] = [GripperState(int(self.gripper[0]))]
        poses = np.concatenate([self.translations, self.rotations], axis=1).tolist()
        for i, pose in enumerate(poses):
            if i > 0 and self.gripper[i] != self.gripper[i - 1]:
                out.append(GripperState(int(self.gripper[i])))
                continue
            out.append((pose[0], pose[1], pose[2], pose[3], pose[4], pose[5], pose[6]))
        return out

    # -- views -----------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.gripper.size)

    def __iter__(self) -> Iterator[Waypoint]:
        for i in range(len(self)):
            yield self[i]

    def __getitem__(self, i: int) -> Waypoint:
        t = self.translations[i]
        q = self.rotations[i]
        return Waypoint(
            GripperState(int(self.gripper[i])),
            (float(t[0]), float(t[1]), float(t[2])),
            (float(q[0]), float(q[1]), float(q[2]), float(q[3])),
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Trajectory):
            return NotImplemented
        return (
            np.array_equal(self.gripper, other.gripper)
            and np.array_equal(self.translations, other.translations)
            and np.array_equal(self.rotations, other.rotations)
        )

    def __hash__(self) -> int:
        return hash((self.gripper.tobytes(), self.translations.tobytes(), self.rotations.tobytes()))

    def __repr__(self) -> str:
        states = "".join("ocH"[int(g)] for g in self.gripper[:40])
        return f"Trajectory(n={len(self)}, gripper={states!r})"

    def allclose(self, other: Trajectory, *, atol: float = 1e-9) -> bool:
        """Same gripper sequence and poses equal within ``atol`` (q and −q are equal)."""
        if len(self) != len(other) or not np.array_equal(self.gripper, other.gripper):
            return False
        dots = np.abs(np.sum(self.rotations * other.rotations, axis=1))
        return bool(
            np.allclose(self.translations, other.translations, atol=atol, rtol=0)
            and np.all(dots >= 1.0 - atol)
        )

    @property
    def gripper_changes(self) -> list[int]:
        """Indices i where the state of waypoint i differs from that of waypoint i−1."""
        return (np.flatnonzero(self.gripper[1:] != self.gripper[:-1]) + 1).tolist()

    @property
    def gripper_sequence(self) -> list[GripperState]:
        """The run-length-collapsed sequence of gripper states, e.g. [OPEN, CLOSED, OPEN]."""
        return [GripperState(int(self.gripper[0]))] + [
            GripperState(int(self.gripper[i])) for i in self.gripper_changes
        ]

    def with_poses(self, translations: ArrayLike, rotations: ArrayLike) -> Trajectory:
        """The same gripper states with new poses (N, 3) and (N, 4)."""
        return Trajectory(self.gripper, translations, rotations)


def concatenate(trajectories: Sequence[Trajectory]) -> Trajectory:
    """Join trajectories end to end; a state change between them holds the last pose."""
    waypoints = [wp for traj in trajectories for wp in traj]
    return Trajectory.from_waypoints(waypoints)
