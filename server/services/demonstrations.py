"""Validate and store a submitted crowd demonstration.

Checks, each error naming the waypoint and field: the number of waypoints (at least
two distinct ones), finite numbers (the schema), unit quaternions, the workspace
bounds around the part, and that the trajectory is one the core accepts. A retried
POST with the same idempotency key and the same body returns the stored
demonstration; the same key with another body is a 409 naming the key. Only the
assigned worker may submit (another worker's assignment is "not found", as a missing
one), only while the assignment is open, the tutorial first. An assignment whose
lease lapsed (the worker went away, then came back) can still be submitted: the
target counts stored demonstrations, so a task may end with a few more. The
submission that brings the new accepted demonstrations to ``retrain_every`` enqueues
a retrain job in its own transaction (:mod:`server.services.retraining`).

Each stored submission keeps the checks the editor makes before submitting, made
again here so that reviewers can trust them (``CrowdDemonstration.checks``): the
seeded trajectory unchanged (to ``trajectories.UNCHANGED_SEED_M`` and ``_DEG``), the
gripper never within ``near_part_m`` of the target
part; and which warnings the worker saw and overrode.
"""

from __future__ import annotations

import hashlib
import json
import math
import uuid
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, joinedload

from robobarista_core.errors import TrajectoryError
from robobarista_core.interpolation import smooth
from robobarista_core.learning.features import training_problem
from robobarista_core.trajectory import QUATERNION_NORM_TOLERANCE, Trajectory, Waypoint
from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import (
    ConflictError,
    FieldError,
    InvalidInputError,
    NotFoundError,
)
from server.schemas import DemonstrationStats, SubmitWarning, WaypointIn
from server.services.datasets import SUBMITTED_POSITION
from server.services.payloads import part_points_tree
from server.services.retraining import enqueue_retrain_if_due
from server.services.trajectories import trajectory_rows, unchanged_seed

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
    distinct = {(wp.gripper, *wp.translation, *wp.rotation) for wp in waypoints}
    if len(distinct) < 2:
        raise InvalidInputError(
            [
                FieldError(
                    where,
                    f"{len(waypoints)} waypoint(s), {len(distinct)} distinct; a demonstration "
                    "needs at least two distinct waypoints",
                )
            ]
        )
    try:
        trajectory = Trajectory.from_waypoints(
            Waypoint.make(GRIPPER[wp.gripper], wp.translation, wp.rotation) for wp in waypoints
        )
    except TrajectoryError as error:
        raise InvalidInputError([FieldError(where, str(error))]) from None
    problem = training_problem(trajectory)
    if problem is not None:
        raise InvalidInputError([FieldError(where, f"a model cannot learn from it: {problem}")])
    return trajectory


def closest_approach(trajectory: Trajectory, points: cKDTree) -> float:
    """The smallest distance (metres) from the smooth trajectory's waypoints (the point
    between the fingertips, at most 1 cm apart) to the part's points (a k-d tree of
    (K, 3), :func:`~server.services.payloads.part_points_tree`: exact nearest points),
    both in the part frame; infinity without points."""
    if points.n == 0:
        return math.inf
    distances, _ = points.query(smooth(trajectory).translations, k=1)
    return float(np.min(distances))


def submission_checks(
    *,
    settings: Settings,
    rows: list[list[float]],
    seed_rows: list[list[float]],
    trajectory: Trajectory,
    part_points: cKDTree,
    overridden: Sequence[SubmitWarning],
) -> dict[str, object]:
    """The checks stored with a submission: the server's ``warnings``, the worker's
    ``overridden`` ones, and ``min_distance_to_part_m`` (None without part points)."""
    warnings: list[SubmitWarning] = []
    if unchanged_seed(rows, seed_rows):
        warnings.append("unchanged_seed")
    distance = closest_approach(trajectory, part_points)
    if distance > settings.near_part_m:
        warnings.append("far_from_part")
    return {
        "warnings": warnings,
        "overridden": sorted(overridden),
        "min_distance_to_part_m": None if math.isinf(distance) else round(distance, 6),
    }


@dataclass(frozen=True)
class Submitted:
    demonstration: models.CrowdDemonstration
    created: bool


def request_hash(
    waypoints: Sequence[WaypointIn],
    stats: DemonstrationStats,
    overridden_warnings: Sequence[SubmitWarning] = (),
) -> str:
    """SHA-256 of a submission's body (its parsed values, so formatting does not count)."""
    body: dict[str, object] = {
        "waypoints": [w.model_dump() for w in waypoints],
        "stats": stats.model_dump(),
    }
    if overridden_warnings:  # absent from older bodies: their hashes stay as they were
        body["overridden_warnings"] = sorted(overridden_warnings)
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _by_key(
    db: Session, key: str, worker_id: int, assignment_id: int, body_hash: str
) -> Submitted | None:
    demo = db.scalar(
        select(models.CrowdDemonstration).where(models.CrowdDemonstration.idempotency_key == key)
    )
    if demo is None:
        return None
    if demo.worker_id != worker_id or demo.assignment_id != assignment_id:
        raise ConflictError(f"idempotency key {key!r} was already used for another submission")
    if demo.request_hash is not None and demo.request_hash != body_hash:
        raise ConflictError(
            f"idempotency key {key!r} was already used with a different body: the stored "
            "demonstration is unchanged; a new demonstration needs a new key"
        )
    return Submitted(demo, created=False)


def submit_demonstration(
    *,
    db: Session,
    blobs: BlobStore,
    settings: Settings,
    worker_id: int,
    assignment_id: int,
    idempotency_key: str,
    waypoints: Sequence[WaypointIn],
    stats: DemonstrationStats,
    overridden_warnings: Sequence[SubmitWarning] = (),
) -> Submitted:
    """Store the demonstration of an assignment (commits), or return the stored one."""
    body_hash = request_hash(waypoints, stats, overridden_warnings)
    again = _by_key(db, idempotency_key, worker_id, assignment_id, body_hash)
    if again is not None:
        return again
    eager = joinedload(models.Assignment.step)  # one query for what the checks read
    assignment = db.get(
        models.Assignment,
        assignment_id,
        options=[
            eager.joinedload(models.ManualStep.part),
            eager.joinedload(models.ManualStep.manual),
        ],
    )
    if assignment is None or assignment.worker_id != worker_id:
        raise NotFoundError(f"no assignment {assignment_id}")
    if assignment.status != "open":
        again = _by_key(db, idempotency_key, worker_id, assignment_id, body_hash)  # a retry
        if again is not None:
            return again
        raise ConflictError(f"assignment {assignment_id} is already {assignment.status}")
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
    rows = trajectory_rows(trajectory)
    checks = submission_checks(
        settings=settings,
        rows=rows,
        seed_rows=assignment.seed_trajectory,
        trajectory=trajectory,
        part_points=part_points_tree(blobs, step.part.points_hash, settings.part_max_points),
        overridden=overridden_warnings,
    )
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
        request_hash=body_hash,
        waypoints=rows,
        duration_s=stats.duration_s,
        edit_count=stats.edit_count,
        stats=stats.model_dump(),
        checks=checks,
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
        again = _by_key(db, idempotency_key, worker_id, assignment_id, body_hash)
        if again is not None:
            return again
        raise ConflictError(f"assignment {assignment_id} is already submitted") from None
    return Submitted(demo, created=True)
