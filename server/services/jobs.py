"""Background jobs in the database: enqueued, claimed with a lease, renewed, finished.

A worker *claims* the oldest claimable job: a queued one, or a running one whose
lease has expired (its worker was killed or lost the database). On PostgreSQL
``FOR UPDATE SKIP LOCKED`` lets several workers on several hosts claim at once without
blocking each other; the claim itself is a compare-and-set on the job's status and
attempt count, so a job goes to one claimer also where there are no row locks
(SQLite). Each claim gets a fresh ``claim_token``: heartbeats, progress and the end of
the job are written only while the token is the job's, so a worker that lost its
lease (paused, cut off) cannot overwrite what the next one does.

A job whose lease expires ``max_attempts`` times fails with the reason; a job asked to
stop is cancelled (at once when queued; at the worker's next heartbeat when running).
Hosts' clocks are compared (leases are UTC instants), so keep them synchronised (NTP).

Claim order: by ``priority`` (:class:`JobPriority`: what someone waits for on a page
first, the learning loop's own work last), then oldest first, so a pile of background
jobs never holds up a segmentation by more than the one job a worker is running.
Jobs enqueued ``one_at_a_time`` (retraining) run one of their kind at a time, and at
most one of them waits: a request while one is queued *joins* it
(:func:`enqueue_or_join`). A partial unique index on (kind, status) of such jobs,
queued or running, holds both on SQLite and on PostgreSQL, whatever the races.
"""

from __future__ import annotations

import datetime as dt
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Literal

from sqlalchemy import Text, and_, cast, exists, func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server import models
from server.errors import ConflictError
from server.services import audit
from server.services.rows import get_row
from server.services.sessions import utcnow

FINISHED = ("succeeded", "failed", "cancelled")


class JobPriority(IntEnum):
    """The claim order of jobs (lower first; oldest first within one)."""

    #: Someone waits for it on a page: a scene's segmentation.
    INTERACTIVE = 0
    #: Asked for by hand: an evaluation of a stored version.
    ON_REQUEST = 1
    #: The learning loop's own work: a retrain (each takes a minute or more).
    BACKGROUND = 2


@dataclass(frozen=True)
class Claim:
    """A worker's hold on a running job: valid while ``token`` is the job's claim token."""

    job_id: int
    kind: str
    payload: dict[str, Any]
    token: str
    attempt: int
    worker_name: str


def _update() -> Any:
    """An UPDATE of jobs that leaves the session's objects alone (they are re-read with
    ``populate_existing``; SQLite's naive datetimes cannot be compared in Python)."""
    return update(models.Job).execution_options(synchronize_session=False)


def enqueue_job(
    *,
    db: Session,
    kind: str,
    payload: dict[str, Any] | None = None,
    max_attempts: int = 3,
    dedupe_key: str | None = None,
    admin: models.Admin | None = None,
    commit: bool = True,
    priority: JobPriority = JobPriority.ON_REQUEST,
) -> models.Job:
    """A queued job. ``commit=False`` adds it to the caller's transaction.

    With a ``dedupe_key`` that another job holds, the job is not added:
    :class:`ConflictError` (the caller's transaction is left as it was).
    """
    job = models.Job(
        kind=kind,
        status="queued",
        payload=payload or {},
        max_attempts=max_attempts,
        dedupe_key=dedupe_key,
        priority=int(priority),
    )
    if dedupe_key is None:
        db.add(job)
        db.flush()
    else:  # in a savepoint, so that a clash leaves the caller's transaction usable
        try:
            with db.begin_nested():
                db.add(job)
        except IntegrityError:
            raise ConflictError(f"a {kind} job with key {dedupe_key!r} exists already") from None
    if admin is not None:
        audit.record(
            db=db, admin=admin, action="job.create", target=f"job:{job.id}", after={"kind": kind}
        )
    if commit:
        db.commit()
    return job


#: How a queued job takes a request that joins it: the new payload from the queued
#: job's and the request's (may raise :class:`ConflictError`: they cannot be one job).
JoinPayload = Callable[[dict[str, Any], dict[str, Any]], dict[str, Any]]
#: Reads of the queued job before a request gives up joining it (each failed one means
#: that another request joined or a worker claimed it meanwhile).
JOIN_ATTEMPTS = 50


@dataclass(frozen=True)
class Enqueued:
    job: models.Job
    #: True: the request joined a job that was queued already (nothing new was added).
    joined: bool


def _queued_one_at_a_time(kind: str) -> Any:
    return and_(models.Job.kind == kind, models.Job.one_at_a_time, models.Job.status == "queued")


def enqueue_or_join(
    *,
    db: Session,
    kind: str,
    payload: dict[str, Any],
    join: JoinPayload,
    max_attempts: int = 3,
    priority: JobPriority = JobPriority.ON_REQUEST,
    admin: models.Admin | None = None,
    commit: bool = True,
) -> Enqueued:
    """The queued job of ``kind`` with this request joined into it (its payload becomes
    ``join(queued, payload)``), else a new queued job that runs one of its kind at a time.

    Safe under concurrent requests: the queued job is updated under its row lock
    (PostgreSQL) and only while it is still queued with the payload read (a
    compare-and-set on its stored text: SQLite has no row locks; a worker may claim it
    meanwhile, then a new one is queued); a new job is added in a savepoint, and the
    partial unique index refuses a second queued one, whose request then joins the
    first. ``commit=False`` leaves it in the caller's transaction.
    """
    stored = cast(models.Job.payload, Text)
    for _ in range(JOIN_ATTEMPTS):
        queued = db.execute(
            select(models.Job.id, models.Job.payload, stored.label("stored"))
            .where(_queued_one_at_a_time(kind))
            .with_for_update()
        ).first()
        if queued is not None:
            merged = join(dict(queued.payload), payload)
            joined = db.execute(
                _update()
                .where(
                    models.Job.id == queued.id,
                    models.Job.status == "queued",
                    stored == queued.stored,
                )
                .values(payload=merged)
            )
            if joined.rowcount != 1:  # type: ignore[attr-defined]
                continue  # joined or claimed meanwhile: read it again
            job = db.get(models.Job, queued.id, populate_existing=True)
            assert job is not None
            if admin is not None:
                audit.record(db=db, admin=admin, action="job.join", target=f"job:{job.id}")
            if commit:
                db.commit()
            return Enqueued(job, joined=True)
        job = models.Job(
            kind=kind,
            status="queued",
            payload=payload,
            max_attempts=max_attempts,
            priority=int(priority),
            one_at_a_time=True,
        )
        try:
            with db.begin_nested():
                db.add(job)
        except IntegrityError:
            continue  # a concurrent request queued one first: join it
        if admin is not None:
            audit.record(
                db=db, admin=admin, action="job.create", target=f"job:{job.id}",
                after={"kind": kind},
            )  # fmt: skip
        if commit:
            db.commit()
        return Enqueued(job, joined=False)
    raise ConflictError(
        f"the {kind} queue changed under {JOIN_ATTEMPTS} attempts to join it; try again"
    )


def _expire_leases(db: Session, now: dt.datetime) -> None:
    """Finish the running jobs whose lease expired and that may not be claimed again:
    cancelled ones (a stop was asked) and those out of attempts (failed, with why)."""
    expired = and_(models.Job.status == "running", models.Job.lease_until < now)
    stale = db.execute(
        select(
            models.Job.id, models.Job.attempts, models.Job.claimed_by, models.Job.cancel_requested
        ).where(
            expired,
            or_(models.Job.cancel_requested, models.Job.attempts >= models.Job.max_attempts),
        )
    ).all()
    for row in stale:
        values: dict[str, Any] = {"finished_at": now, "lease_until": None, "claim_token": None}
        if row.cancel_requested:
            values["status"] = "cancelled"
        else:
            values["status"] = "failed"
            values["error"] = (
                f"the lease expired on each of {row.attempts} attempts: the worker stopped "
                f"without finishing (killed or cut off); last claimed by {row.claimed_by}"
            )
        # Only if nothing changed since (a late heartbeat may have renewed the lease).
        db.execute(
            _update()
            .where(models.Job.id == row.id, models.Job.attempts == row.attempts, expired)
            .values(**values)
        )
    if stale:
        db.commit()


def _claimable(now: dt.datetime) -> Any:
    """Queued jobs, and running ones whose lease expired; but not a queued
    one-at-a-time job while one of its kind is running (its lease not expired: a
    running one whose worker died is claimed again first, being older)."""
    running = models.Job.__table__.alias("running")
    busy = exists().where(
        running.c.kind == models.Job.kind,
        running.c.one_at_a_time,
        running.c.status == "running",
    )
    return or_(
        and_(models.Job.status == "queued", ~and_(models.Job.one_at_a_time, busy)),
        and_(models.Job.status == "running", models.Job.lease_until < now),
    )


def claim_next_job(
    *, db: Session, worker_name: str, lease_s: float, kinds: set[str] | None = None
) -> Claim | None:
    """The first claimable job by priority, then age, now ``running`` under a new lease
    for ``worker_name`` (commits), or None when there is none."""
    now = utcnow()
    _expire_leases(db, now)
    while True:
        query = select(models.Job.id, models.Job.status, models.Job.attempts).where(_claimable(now))
        if kinds:
            query = query.where(models.Job.kind.in_(kinds))
        row = db.execute(
            query.order_by(models.Job.priority, models.Job.id)
            .limit(1)
            .with_for_update(skip_locked=True, of=models.Job)
        ).first()
        if row is None:
            db.rollback()
            return None
        token = uuid.uuid4().hex
        try:
            claimed = db.execute(
                _update()
                .where(
                    models.Job.id == row.id,
                    models.Job.status == row.status,
                    models.Job.attempts == row.attempts,
                )
                .values(
                    status="running",
                    claimed_by=worker_name,
                    claimed_at=now,
                    heartbeat_at=now,
                    lease_until=now + dt.timedelta(seconds=lease_s),
                    claim_token=token,
                    attempts=models.Job.attempts + 1,
                )
            )
            db.commit()
        except IntegrityError:
            # Another worker started one of this one-at-a-time kind meanwhile: the
            # next look sees it running and passes this job by.
            db.rollback()
            continue
        if claimed.rowcount == 1:  # type: ignore[attr-defined]
            job = db.get(models.Job, row.id, populate_existing=True)
            assert job is not None
            return Claim(job.id, job.kind, dict(job.payload), token, job.attempts, worker_name)


def _held(claim: Claim) -> Any:
    return and_(
        models.Job.id == claim.job_id,
        models.Job.claim_token == claim.token,
        models.Job.status == "running",
    )


HeartbeatState = Literal["running", "cancel", "lost"]


def heartbeat(
    *, db: Session, claim: Claim, lease_s: float, progress: dict[str, Any] | None = None
) -> HeartbeatState:
    """Renew the lease (and write ``progress``) while the claim holds (commits).

    "cancel": an admin asked the job to stop; "lost": the claim no longer holds (the
    lease expired and another worker took the job, or it was finished elsewhere).
    """
    now = utcnow()
    values: dict[str, Any] = {"lease_until": now + dt.timedelta(seconds=lease_s)}
    values["heartbeat_at"] = now
    if progress is not None:
        values["progress"] = progress
    renewed = db.execute(_update().where(_held(claim)).values(**values))
    cancel = db.scalar(select(models.Job.cancel_requested).where(models.Job.id == claim.job_id))
    db.commit()
    if renewed.rowcount != 1:  # type: ignore[attr-defined]
        return "lost"
    return "cancel" if cancel else "running"


def holds(*, db: Session, claim: Claim) -> bool:
    """Whether ``claim`` still holds its job (for a check inside a caller's transaction)."""
    return db.scalar(select(models.Job.id).where(_held(claim))) is not None


def finish_job(
    *,
    db: Session,
    claim: Claim,
    result: dict[str, Any] | None = None,
    error: str | None = None,
    status: Literal["succeeded", "failed", "cancelled"] | None = None,
    progress: dict[str, Any] | None = None,
) -> models.Job:
    """End a claimed job: ``succeeded`` (with ``result``), ``failed`` (with ``error``) or
    ``cancelled`` (commits), with its last ``progress``. :class:`ConflictError` when the
    claim no longer holds."""
    final = status or ("failed" if error is not None else "succeeded")
    values: dict[str, Any] = {
        "status": final,
        "result": result,
        "error": error,
        "finished_at": utcnow(),
        "lease_until": None,
    }
    if progress is not None:
        values["progress"] = progress
    done = db.execute(_update().where(_held(claim)).values(**values))
    db.commit()
    if done.rowcount != 1:  # type: ignore[attr-defined]
        raise ConflictError(
            f"job {claim.job_id} is no longer held by this claim (its lease expired and "
            "another worker took it, or it was finished)"
        )
    return get_job(db=db, job_id=claim.job_id)


def release_job(*, db: Session, claim: Claim, reason: str) -> bool:
    """Give a claimed job back to the queue, the attempt not counted (a worker stopping
    on SIGTERM). False when the claim no longer held.

    A one-at-a-time job released while another of its kind is queued is cancelled
    instead: the queued one (asked for later, reading the newest data) takes its place.
    """
    try:
        released = db.execute(
            _update()
            .where(_held(claim))
            .values(
                status="queued",
                claim_token=None,
                lease_until=None,
                attempts=models.Job.attempts - 1,
                progress={"message": reason},
            )
        )
        db.commit()
    except IntegrityError:
        db.rollback()
        follower = db.scalar(select(models.Job.id).where(_queued_one_at_a_time(claim.kind)))
        released = db.execute(
            _update()
            .where(_held(claim))
            .values(
                status="cancelled",
                claim_token=None,
                lease_until=None,
                finished_at=utcnow(),
                progress={"message": f"{reason}; job {follower}, queued, takes its place"},
            )
        )
        db.commit()
    return bool(released.rowcount == 1)  # type: ignore[attr-defined]


def get_job(*, db: Session, job_id: int) -> models.Job:
    job = get_row(db, models.Job, job_id, "job", populate_existing=True)
    return job


def list_jobs(
    *,
    db: Session,
    status: str | None = None,
    kind: str | None = None,
    skip: int = 0,
    limit: int = 100,
) -> tuple[list[models.Job], int]:
    """Newest first, filtered by status and kind; and how many match in all."""
    query = select(models.Job)
    if status:
        query = query.where(models.Job.status == status)
    if kind:
        query = query.where(models.Job.kind == kind)
    count = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.scalars(query.order_by(models.Job.id.desc()).offset(skip).limit(limit)).all()
    return list(rows), count


def cancel_job(*, db: Session, job_id: int, admin: models.Admin | None) -> models.Job:
    """Stop a job: a queued one is cancelled now, a running one at its worker's next
    heartbeat (commits; recorded in the audit log)."""
    job = get_job(db=db, job_id=job_id)
    if job.status in FINISHED:
        raise ConflictError(f"job {job_id} is already {job.status}")
    before = {"status": job.status}
    if job.status == "queued":
        job.status = "cancelled"
        job.finished_at = utcnow()
    else:
        job.cancel_requested = True
    audit.record(
        db=db,
        admin=admin,
        action="job.cancel",
        target=f"job:{job_id}",
        before=before,
        after={"status": job.status, "cancel_requested": job.cancel_requested},
    )
    db.commit()
    return job


#: The states a job may be retried from.
RETRYABLE = ("failed", "cancelled")


def retry_job(*, db: Session, job_id: int, admin: models.Admin | None) -> models.Job:
    """Run a failed or cancelled job again: a new queued job of the same kind with the
    same payload (plus ``retry_of``: the job retried) and attempts (commits; audited).

    A copy, not a reset: the failed job keeps its error, progress and skipped rows for
    the record, and the new one starts with none. It has no ``dedupe_key`` (the first
    job keeps its own). :class:`ConflictError` for a queued, running or succeeded job.
    """
    job = get_job(db=db, job_id=job_id)
    if job.status not in RETRYABLE:
        raise ConflictError(
            f"job {job_id} is {job.status}: only a failed or cancelled job can be retried"
        )
    copy = models.Job(
        kind=job.kind,
        status="queued",
        payload={**job.payload, "retry_of": job.id},
        max_attempts=job.max_attempts,
    )
    db.add(copy)
    db.flush()
    audit.record(
        db=db,
        admin=admin,
        action="job.retry",
        target=f"job:{job_id}",
        before={"status": job.status},
        after={"job": copy.id, "kind": copy.kind},
    )
    db.commit()
    return copy


def skipped_rows(*, db: Session, jobs: list[models.Job]) -> dict[int, list[dict[str, Any]]]:
    """For each job, the demonstrations it skipped with why and their task's step id
    (one query per source): ``{"demonstration": id, "source": "crowd" | "expert",
    "reason": text}`` entries (source "crowd" when absent) of its
    ``result["skipped"]``, or while it runs of ``progress["skipped"]``; entries of
    another shape are left out."""
    found: dict[int, list[tuple[str, int, str]]] = {}
    for job in jobs:
        source = (job.result or {}).get("skipped")
        if source is None:
            source = (job.progress or {}).get("skipped")
        found[job.id] = [
            (
                str(entry.get("source", "crowd")),
                entry["demonstration"],
                str(entry.get("reason", "")),
            )
            for entry in (source if isinstance(source, list) else [])
            if isinstance(entry, dict)
            and entry.get("source", "crowd") in ("crowd", "expert")
            and isinstance(entry.get("demonstration"), int)
            and not isinstance(entry.get("demonstration"), bool)
        ]
    steps: dict[tuple[str, int], int | None] = {}
    for kind, table in (
        ("crowd", models.CrowdDemonstration),
        ("expert", models.ExpertDemonstration),
    ):
        ids = {demo for rows in found.values() for k, demo, _ in rows if k == kind}
        if ids:
            query = select(table.id, table.step_id).where(table.id.in_(ids))
            steps |= {(kind, row.id): row.step_id for row in db.execute(query)}
    return {
        job_id: [
            {
                "demonstration": demo,
                "source": kind,
                "reason": reason,
                "step_id": steps.get((kind, demo)),
            }
            for kind, demo, reason in rows
        ]
        for job_id, rows in found.items()
    }
