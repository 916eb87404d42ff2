"""Background jobs in the database, claimed with row locks.

On PostgreSQL ``FOR UPDATE SKIP LOCKED`` lets several workers on several hosts claim
jobs at once without blocking each other or claiming one twice; SQLite serialises
writers, so the same statement (without the lock clause) is safe there too.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from server import models
from server.errors import ConflictError, NotFoundError
from server.services.sessions import utcnow


def enqueue_job(*, db: Session, kind: str, payload: dict[str, Any] | None = None) -> models.Job:
    job = models.Job(kind=kind, status="queued", payload=payload or {})
    db.add(job)
    db.commit()
    return job


def claim_next_job(
    *, db: Session, worker_name: str, kinds: set[str] | None = None
) -> models.Job | None:
    """The oldest queued job, now ``running`` and claimed by ``worker_name`` (commits).

    The claim is a compare-and-set (``UPDATE ... WHERE status = 'queued'``), so that a
    job goes to one claimer even where the database has no row locks (SQLite).
    """
    while True:
        query = select(models.Job.id).where(models.Job.status == "queued")
        if kinds:
            query = query.where(models.Job.kind.in_(kinds))
        job_id = db.scalar(query.order_by(models.Job.id).limit(1).with_for_update(skip_locked=True))
        if job_id is None:
            db.rollback()
            return None
        claimed = db.execute(
            update(models.Job)
            .where(models.Job.id == job_id, models.Job.status == "queued")
            .values(status="running", claimed_by=worker_name, claimed_at=utcnow())
        )
        db.commit()
        if claimed.rowcount == 1:  # type: ignore[attr-defined]
            return db.get(models.Job, job_id, populate_existing=True)


def finish_job(
    *, db: Session, job_id: int, result: dict[str, Any] | None = None, error: str | None = None
) -> models.Job:
    """Mark a running job ``succeeded`` (with ``result``) or ``failed`` (with ``error``)."""
    job = db.get(models.Job, job_id)
    if job is None:
        raise NotFoundError(f"no job {job_id}")
    if job.status != "running":
        raise ConflictError(f"job {job_id} is {job.status}, not running")
    job.status = "failed" if error is not None else "succeeded"
    job.result = result
    job.error = error
    job.finished_at = utcnow()
    db.commit()
    return job
