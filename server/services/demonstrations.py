"""Validate and store a submitted crowd demonstration.

Checks, each error naming the waypoint and field: the number of waypoints, finite
numbers (the schema), unit quaternions, the workspace bounds around the part, and
that the trajectory is one the core accepts. A retried POST with the same
idempotency key returns the stored demonstration; only the assigned worker may
submit, only while the assignment is open and unexpired, the tutorial first. The
submission that brings the new accepted demonstrations to ``retrain_every`` enqueues
a retrain job in its own transaction (:mod:`server.services.retraining`).
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Sequence
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from robobarista_core.errors import TrajectoryError
from robobarista_core.trajectory import QUATERNION_NORM_TOLERANCE, Trajectory, Waypoint
from server import models
from server.config import Settings
from server.errors import (
    ConflictError,
    FieldError,
    ForbiddenError,
    InvalidInputError,
    NotFoundError,
)
from server.schemas import DemonstrationStats, WaypointIn
from server.services.datasets import SUBMITTED_POSITION
from server.services.retraining import enqueue_retrain_if_due
from server.services.sessions import as_utc, utcnow
from server.services.trajectories import trajectory_rows

GRIPPER = {"open": "open", "closed": "close", "holding": "hold"}


def validate_waypoints(*, settings: Settings, waypoints: Sequence[WaypointIn]) -> Trajectory:
    """The trajectory of ``waypoints`` (part frame), or :class:`InvalidInputError`."""
    where = ("body", "waypoints")
    if len(waypoints) > settings.max_waypoints:
        raise InvalidInputError(
            [FieldError(where, f"{len(waypoints)} waypoints; at most {settings.max_waypoints}")]
        )
    errors: list[FieldError] = []
    bound = settings.workspace_half_extent_m
    for i, wp in enumerate(waypoints):
        values = [*wp.translation, *wp.rotation]
        if not all(math.isfinite(v) for v in values):
            errors.append(FieldError((*where, i), "numbers must be finite"))
            continue
        norm = math.sqrt(sum(v * v for v in wp.rotation))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            errors.append(
                FieldError(
                    (*where, i, "rotation"),
                    f"quaternion norm is {norm:.4f}; a rotation is a unit quaternion "
                    f"(x, y, z, w), norm 1 ± {QUATERNION_NORM_TOLERANCE}",
                )
            )
        outside = [axis for axis, v in zip("xyz", wp.translation, strict=True) if abs(v) > bound]
        if outside:
            errors.append(
                FieldError(
                    (*where, i, "translation"),
                    f"{', '.join(outside)} outside the workspace: within ±{bound} m of the part",
                )
            )
    if errors:
        raise InvalidInputError(errors)
    try:
        return Trajectory.from_waypoints(
            Waypoint.make(GRIPPER[wp.gripper], wp.translation, wp.rotation) for wp in waypoints
        )
    except TrajectoryError as error:
        raise InvalidInputError([FieldError(where, str(error))]) from None


@dataclass(frozen=True)
class Submitted:
    demonstration: models.CrowdDemonstration
    created: bool


def _by_key(db: Session, key: str, worker_id: int, assignment_id: int) -> Submitted | None:
    demo = db.scalar(
        select(models.CrowdDemonstration).where(models.CrowdDemonstration.idempotency_key == key)
    )
    if demo is None:
        return None
    if demo.worker_id != worker_id or demo.assignment_id != assignment_id:
        raise ConflictError("this idempotency key was already used for another submission")
    return Submitted(demo, created=False)


def submit_demonstration(
    *,
    db: Session,
    settings: Settings,
    worker_id: int,
    assignment_id: int,
    idempotency_key: str,
    waypoints: Sequence[WaypointIn],
    stats: DemonstrationStats,
) -> Submitted:
    """Store the demonstration of an assignment (commits), or return the stored one."""
    again = _by_key(db, idempotency_key, worker_id, assignment_id)
    if again is not None:
        return again
    assignment = db.get(models.Assignment, assignment_id)
    if assignment is None:
        raise NotFoundError(f"no assignment {assignment_id}")
    if assignment.worker_id != worker_id:
        raise ForbiddenError(f"assignment {assignment_id} belongs to another worker")
    if assignment.status != "open":
        again = _by_key(db, idempotency_key, worker_id, assignment_id)  # a retry just stored it
        if again is not None:
            return again
        raise ConflictError(f"assignment {assignment_id} is already submitted")
    if as_utc(assignment.expires_at) <= utcnow():
        raise ConflictError(f"assignment {assignment_id} has expired; start a new session")
    if assignment.kind == "task":
        tutorial_open = db.scalar(
            select(models.Assignment.id).where(
                models.Assignment.session_id == assignment.session_id,
                models.Assignment.kind == "tutorial",
                models.Assignment.status == "open",
            )
        )
        if tutorial_open is not None:
            raise ConflictError(f"submit the tutorial (assignment {tutorial_open}) first")
    if stats.duration_s > settings.max_duration_s:
        raise InvalidInputError(
            [FieldError(("body", "stats", "duration_s"), f"at most {settings.max_duration_s} s")]
        )
    trajectory = validate_waypoints(settings=settings, waypoints=waypoints)
    step = assignment.step
    demo = models.CrowdDemonstration(
        uuid=uuid.uuid4().hex,
        object_id=step.manual.object_id,
        part_id=step.part_id,
        step_id=step.id,
        names_step=True,
        position=SUBMITTED_POSITION,
        worker_id=worker_id,
        assignment_id=assignment.id,
        idempotency_key=idempotency_key,
        waypoints=trajectory_rows(trajectory),
        duration_s=stats.duration_s,
        edit_count=stats.edit_count,
        stats=stats.model_dump(),
    )
    db.add(demo)
    assignment.status = "submitted"
    try:
        db.flush()
        if assignment.kind == "task":  # in this transaction: enqueued exactly with it
            enqueue_retrain_if_due(db=db, settings=settings)
        db.commit()
    except IntegrityError:
        db.rollback()  # a concurrent retry stored it first
        again = _by_key(db, idempotency_key, worker_id, assignment_id)
        if again is not None:
            return again
        raise ConflictError(f"assignment {assignment_id} is already submitted") from None
    return Submitted(demo, created=True)
