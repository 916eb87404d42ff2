"""A worker's skip and problem reports on an assignment, and the admins' list of them.

Skipping moves the worker on: the assignment becomes "skipped", frees its task's
reservation and is never served to that worker again; no demonstration is stored, so
coverage (which counts stored demonstrations) is unchanged. The tutorial cannot be
skipped, and only as many tasks as the session may leave without a demonstration
(:func:`server.services.sessions.skip_assignment`). A problem report leaves the
assignment open. Both keep a reason (``schemas.ReportReason``) and an optional comment
for the admins; sending the same report again (a retried request) stores nothing new.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypeVar

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session, selectinload

from server import models, schemas
from server.errors import ConflictError
from server.services.payloads import get_assignment
from server.services.sessions import skip_assignment


@dataclass(frozen=True)
class Reported:
    report: models.TaskReport
    created: bool


def _same(
    db: Session, assignment_id: int, kind: str, reason: str, comment: str | None
) -> models.TaskReport | None:
    return db.scalar(
        select(models.TaskReport)
        .where(
            models.TaskReport.assignment_id == assignment_id,
            models.TaskReport.kind == kind,
            models.TaskReport.reason == reason,
            models.TaskReport.comment.is_(None)
            if comment is None
            else models.TaskReport.comment == comment,
        )
        .limit(1)
    )


def report_task(
    *,
    db: Session,
    worker_id: int,
    assignment_id: int,
    kind: schemas.TaskReportKind,
    reason: schemas.ReportReason,
    comment: str | None,
) -> Reported:
    """Store a skip (the assignment becomes "skipped") or a problem report. Commits.

    Refused (409): skipping the tutorial, and anything but the same skip again on an
    assignment that is no longer open. Another worker's assignment is "not found".
    """
    assignment = get_assignment(db=db, worker_id=worker_id, assignment_id=assignment_id)
    text = comment.strip() or None if comment is not None else None
    again = _same(db, assignment.id, kind, reason, text)
    if again is not None and (kind == "problem" or assignment.status == "skipped"):
        return Reported(again, created=False)
    if kind == "skip":
        if assignment.kind == "tutorial":
            raise ConflictError("the tutorial cannot be skipped: it shows how the editor works")
        if assignment.status != "open":
            raise ConflictError(f"assignment {assignment.id} is already {assignment.status}")
        skip_assignment(db=db, assignment=assignment)
    report = models.TaskReport(
        assignment_id=assignment.id,
        worker_id=worker_id,
        step_id=assignment.step_id,
        kind=kind,
        reason=reason,
        comment=text,
    )
    db.add(report)
    db.commit()
    return Reported(report, created=True)


Q = TypeVar("Q", bound=Select[Any])


def _filtered(query: Q, kind: str | None) -> Q:
    return query if kind is None else query.where(models.TaskReport.kind == kind)


def list_reports(
    *, db: Session, kind: schemas.TaskReportKind | None, skip: int, limit: int
) -> tuple[list[schemas.TaskReportRecord], int]:
    """Reports newest first (``kind`` "skip" or "problem", or both), and how many match."""
    count = db.scalar(_filtered(select(func.count()).select_from(models.TaskReport), kind)) or 0
    rows = db.scalars(
        _filtered(select(models.TaskReport), kind)
        .options(
            selectinload(models.TaskReport.worker),
            selectinload(models.TaskReport.step).selectinload(models.ManualStep.part),
            selectinload(models.TaskReport.step)
            .selectinload(models.ManualStep.manual)
            .selectinload(models.Manual.object),
        )
        .order_by(models.TaskReport.created_at.desc(), models.TaskReport.id.desc())
        .offset(skip)
        .limit(limit)
    ).all()
    data = [
        schemas.TaskReportRecord(
            id=r.id,
            created_at=r.created_at,
            kind=r.kind,  # type: ignore[arg-type]
            reason=r.reason,  # type: ignore[arg-type]
            comment=r.comment,
            assignment_id=r.assignment_id,
            worker=r.worker.public_name,
            object=r.step.manual.object.name,
            manual=r.step.manual.name,
            step=r.step.position,
            part=r.step.part.name,
            instruction=r.step.instruction,
        )
        for r in rows
    ]
    return data, int(count)
