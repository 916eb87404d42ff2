"""Sessions, assignment selection and submissions, through the services (no HTTP)."""

from __future__ import annotations

import datetime as dt

import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server import models
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import ConflictError, InvalidInputError, NotFoundError
from server.schemas import DemonstrationStats, WaypointIn
from server.services.demonstrations import Submitted, submit_demonstration, validate_waypoints
from server.services.sessions import (
    Entry,
    as_utc,
    complete_session,
    renew_lease,
    reservations,
    select_steps,
    start_session,
    utcnow,
)
from tests.server.helpers import good_waypoints

STATS = DemonstrationStats(duration_s=10.0, edit_count=3)


def _entry(name: str) -> Entry:
    return Entry("prolific", name, f"session-{name}", "study")


def _waypoints() -> list[WaypointIn]:
    return [WaypointIn.model_validate(w) for w in good_waypoints()]


def _submit(
    db: Session, settings: Settings, worker_id: int, assignment_id: int, key: str
) -> Submitted:
    """Submit the standard good waypoints as ``worker_id`` with idempotency key ``key``."""
    return submit_demonstration(
        db=db,
        blobs=BlobStore(settings.blob_path),
        settings=settings,
        worker_id=worker_id,
        assignment_id=assignment_id,
        idempotency_key=key,
        waypoints=_waypoints(),
        stats=STATS,
    )


def _demo_counts(db: Session) -> dict[int, int]:
    rows = db.execute(
        select(models.CrowdDemonstration.step_id, func.count()).group_by(
            models.CrowdDemonstration.step_id
        )
    ).all()
    return {int(step): int(n) for step, n in rows if step is not None}


def test_session_tutorial_first_then_distinct_steps(db: Session, settings: Settings) -> None:
    session = start_session(db=db, settings=settings, entry=_entry("w1"))
    kinds = [a.kind for a in session.assignments]
    assert kinds == ["tutorial"] + ["task"] * settings.assignments_per_session
    steps = [a.step_id for a in session.assignments]
    assert len(set(steps)) == len(steps)


def test_session_serves_least_demonstrated_first(db: Session, settings: Settings) -> None:
    counts = _demo_counts(db)
    chosen = select_steps(db=db, worker_id=-1, count=5, target=100, now=utcnow())
    loads = [counts.get(s.id, 0) for s in chosen]
    others = [counts.get(s, 0) for s in db.scalars(select(models.ManualStep.id))]
    assert loads == sorted(loads)
    assert max(loads) <= sorted(others)[4]


def test_session_never_exceeds_target(db: Session, settings: Settings) -> None:
    counts = _demo_counts(db)
    target = sorted(counts.values())[len(counts) // 2]
    chosen = select_steps(db=db, worker_id=-1, count=50, target=target, now=utcnow())
    assert chosen and all(counts.get(s.id, 0) < target for s in chosen)


def test_open_assignments_count_towards_coverage(db: Session, settings: Settings) -> None:
    first = start_session(db=db, settings=settings, entry=_entry("w1"))
    second = start_session(db=db, settings=settings, entry=_entry("w2"))
    tasks_1 = {a.step_id for a in first.assignments if a.kind == "task"}
    tasks_2 = {a.step_id for a in second.assignments if a.kind == "task"}
    # 17 steps; the second worker's 10 tasks favour the steps the first did not get.
    assert len(tasks_1 & tasks_2) < len(tasks_2)


def test_resumed_entry_returns_same_session(db: Session, settings: Settings) -> None:
    first = start_session(db=db, settings=settings, entry=_entry("w1"))
    again = start_session(db=db, settings=settings, entry=_entry("w1"))
    assert again.id == first.id


def test_submit_stores_once_and_retries_return_it(db: Session, settings: Settings) -> None:
    session = start_session(db=db, settings=settings, entry=_entry("w1"))
    tutorial = session.assignments[0]
    done = _submit(db, settings, session.worker_id, tutorial.id, "idem-key-0001")
    again = _submit(db, settings, session.worker_id, tutorial.id, "idem-key-0001")
    assert done.created and not again.created
    assert again.demonstration.id == done.demonstration.id
    # the gripper closes at a held pose: 5 waypoints in, 5 stored (poses already held)
    assert len(done.demonstration.waypoints) == 5


def test_submit_refuses_other_workers_as_not_found(db: Session, settings: Settings) -> None:
    mine = start_session(db=db, settings=settings, entry=_entry("w1"))
    theirs = start_session(db=db, settings=settings, entry=_entry("w2"))
    tutorial = mine.assignments[0]
    with pytest.raises(NotFoundError, match=f"no assignment {tutorial.id}"):
        _submit(db, settings, theirs.worker_id, tutorial.id, "idem-key-0002")


def test_complete_session_requires_every_submission(db: Session, settings: Settings) -> None:
    session = start_session(db=db, settings=settings, entry=_entry("w1"))
    with pytest.raises(ConflictError, match="11 assignment"):
        complete_session(
            db=db, settings=settings, worker_id=session.worker_id, session_id=session.id
        )


def test_validate_waypoints_inserts_held_pose_at_gripper_change(settings: Settings) -> None:
    moving = good_waypoints()
    del moving[2]  # closes while moving: the held pose is inserted
    trajectory = validate_waypoints(
        settings=settings, waypoints=[WaypointIn.model_validate(w) for w in moving]
    )
    assert len(trajectory) == 5
    assert trajectory.gripper_changes == [2, 4]


def test_validate_waypoints_collects_every_error(settings: Settings) -> None:
    bad = good_waypoints()
    bad[1]["rotation"] = [0, 0, 0, 3]
    bad[3]["translation"] = [5, 0, -5]
    with pytest.raises(InvalidInputError) as caught:
        validate_waypoints(settings=settings, waypoints=[WaypointIn.model_validate(w) for w in bad])
    locs = [e.loc for e in caught.value.errors]
    assert locs == [("body", "waypoints", 1, "rotation"), ("body", "waypoints", 3, "translation")]
    assert "x, z outside the workspace" in caught.value.errors[1].msg


def test_resuming_leaves_lapsed_leases_but_they_can_be_submitted(
    db: Session, settings: Settings
) -> None:
    session = start_session(db=db, settings=settings, entry=_entry("w-back"))
    tutorial, task = session.assignments[0], session.assignments[1]
    lapsed = utcnow() - dt.timedelta(hours=3)
    for assignment in session.assignments:
        assignment.reserved_until = lapsed
    db.commit()
    resumed = start_session(db=db, settings=settings, entry=_entry("w-back"))
    assert resumed.id == session.id
    # a visit renews nothing: an abandoned session holds no task ...
    assert all(as_utc(a.reserved_until) <= utcnow() for a in resumed.assignments)
    assert task.step_id not in reservations(db=db, now=utcnow())
    # ... but the worker who came back can still finish it
    for assignment, key in ((tutorial, "idem-key-back-1"), (task, "idem-key-back-2")):
        done = _submit(db, settings, session.worker_id, assignment.id, key)
        assert done.created


def test_editor_activity_renews_the_lease(db: Session, settings: Settings) -> None:
    session = start_session(db=db, settings=settings, entry=_entry("w-active"))
    task = session.assignments[1]
    task.reserved_until = utcnow() + dt.timedelta(seconds=10)
    db.commit()
    renew_lease(db=db, settings=settings, assignment=task)
    left = as_utc(task.reserved_until) - utcnow()
    assert left > dt.timedelta(seconds=settings.assignment_lease_s - 60)
    assert reservations(db=db, now=utcnow()).get(task.step_id, 0) >= 1
