"""Marketplace entry, sessions, assignment selection and completion.

A worker's first session starts with the tutorial; every session then holds up to
``assignments_per_session`` steps, least-demonstrated first, only steps below the
target count, never a step the worker already had (a unique constraint holds it).
"""

from __future__ import annotations

import datetime as dt
import secrets
import uuid
from dataclasses import dataclass
from urllib.parse import urlencode, urlsplit

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, selectinload

from server import models
from server.config import Settings
from server.errors import (
    ConflictError,
    FieldError,
    ForbiddenError,
    InvalidInputError,
    NotFoundError,
)
from server.security import read_invite
from server.services.seeding import seed_candidates, seed_trajectory_for, seed_waypoints

MTURK_PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


def as_utc(moment: dt.datetime) -> dt.datetime:
    """SQLite gives naive datetimes back; they were stored as UTC."""
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=dt.UTC)


@dataclass(frozen=True)
class Entry:
    """Who arrives, from where: a marketplace identity and the visit's id."""

    marketplace: str
    external_worker: str
    external_session: str | None
    study: str | None
    submit_to: str | None = None


def invite_entry(*, settings: Settings, invite: str, participant: str | None) -> Entry:
    study = read_invite(settings=settings, code=invite)
    if study is None:
        raise InvalidInputError([FieldError(("body", "invite"), "unknown or tampered invite code")])
    worker = f"{study}:{participant}" if participant else f"{study}:anon-{uuid.uuid4().hex}"
    return Entry("invite", worker, None, study)


def mturk_entry(
    *,
    settings: Settings,
    worker_id: str | None,
    assignment_id: str,
    hit_id: str,
    turk_submit_to: str | None,
) -> Entry:
    errors = []
    if worker_id is None:
        errors.append(FieldError(("body", "workerId"), "required unless previewing"))
    submit_to = (turk_submit_to or "").rstrip("/")
    allowed = [host.rstrip("/") for host in settings.mturk_submit_hosts]
    if submit_to not in allowed:
        errors.append(FieldError(("body", "turkSubmitTo"), f"must be one of {', '.join(allowed)}"))
    if errors:
        raise InvalidInputError(errors)
    assert worker_id is not None
    return Entry("mturk", worker_id, assignment_id, hit_id, submit_to)


def prolific_entry(*, pid: str, study_id: str, session_id: str) -> Entry:
    return Entry("prolific", pid, session_id, study_id)


def _worker_for(db: Session, entry: Entry) -> models.Worker:
    query = select(models.Worker).where(
        models.Worker.marketplace == entry.marketplace,
        models.Worker.external_id == entry.external_worker,
    )
    worker = db.scalar(query)
    if worker is not None:
        return worker
    try:
        with db.begin_nested():
            worker = models.Worker(
                marketplace=entry.marketplace,
                external_id=entry.external_worker,
                public_name=f"{entry.marketplace}-{secrets.token_hex(6)}",
            )
            db.add(worker)
    except IntegrityError:  # created meanwhile by a concurrent request
        worker = db.scalar(query)
        assert worker is not None
    return worker


def tutorial_step(*, db: Session) -> models.ManualStep | None:
    """The tutorial's step: the first step (in dataset order) with an expert demonstration."""
    order = (models.Object.position, models.Manual.position, models.ManualStep.position)
    base = (
        select(models.ManualStep)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .join(models.Object, models.Manual.object_id == models.Object.id)
        .where(models.Manual.retired.is_(False))
    )
    with_expert = base.where(
        models.ManualStep.id.in_(select(models.ExpertDemonstration.step_id))
    ).order_by(*order)
    return db.scalars(with_expert.limit(1)).first() or db.scalars(base.order_by(*order)).first()


def select_steps(
    *,
    db: Session,
    worker_id: int,
    count: int,
    target: int,
    now: dt.datetime,
    exclude: set[int] = frozenset(),  # type: ignore[assignment]
) -> list[models.ManualStep]:
    """Up to ``count`` steps for the worker: below ``target`` demonstrations + open
    assignments, least first (ties by id), none the worker already had."""
    demos = dict(
        db.execute(
            select(models.CrowdDemonstration.step_id, func.count())
            .outerjoin(
                models.Assignment,
                models.CrowdDemonstration.assignment_id == models.Assignment.id,
            )
            .where(models.CrowdDemonstration.step_id.is_not(None))
            .where(models.Assignment.kind.is_(None) | (models.Assignment.kind != "tutorial"))
            .group_by(models.CrowdDemonstration.step_id)
        ).all()
    )
    pending = dict(
        db.execute(
            select(models.Assignment.step_id, func.count())
            .where(models.Assignment.status == "open", models.Assignment.kind == "task")
            .where(models.Assignment.expires_at > now)
            .group_by(models.Assignment.step_id)
        ).all()
    )
    had = set(
        db.scalars(
            select(models.Assignment.step_id).where(models.Assignment.worker_id == worker_id)
        )
    )
    step_ids = db.scalars(
        select(models.ManualStep.id)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .where(models.Manual.retired.is_(False))  # a retired manual's steps are not served
    ).all()
    load = {i: demos.get(i, 0) + pending.get(i, 0) for i in step_ids}
    eligible = [i for i in step_ids if i not in had and i not in exclude and load[i] < target]
    chosen = sorted(eligible, key=lambda i: (load[i], i))[:count]
    by_id = {
        step.id: step
        for step in db.scalars(
            select(models.ManualStep)
            .where(models.ManualStep.id.in_(chosen))
            .options(
                selectinload(models.ManualStep.part),
                selectinload(models.ManualStep.manual).selectinload(models.Manual.object),
            )
        )
    }
    return [by_id[i] for i in chosen]


def _open_session(db: Session, worker: models.Worker, entry: Entry) -> models.WorkSession | None:
    query = select(models.WorkSession).where(models.WorkSession.worker_id == worker.id)
    if entry.external_session is not None:
        return db.scalar(query.where(models.WorkSession.external_session == entry.external_session))
    return db.scalar(
        query.where(
            models.WorkSession.external_session.is_(None), models.WorkSession.status == "open"
        ).order_by(models.WorkSession.id.desc())
    )


def start_session(*, db: Session, settings: Settings, entry: Entry) -> models.WorkSession:
    """The worker's session for this visit: resumed if it exists, else created. Commits."""
    worker = _worker_for(db, entry)
    now = utcnow()
    expires = now + dt.timedelta(seconds=settings.assignment_ttl_s)
    existing = _open_session(db, worker, entry)
    if existing is not None:
        return _renewed(db, existing, now=now, expires=expires)
    had_tutorial = db.scalar(
        select(func.count())
        .select_from(models.Assignment)
        .where(models.Assignment.worker_id == worker.id, models.Assignment.kind == "tutorial")
    )
    tutorial = None if had_tutorial else tutorial_step(db=db)
    steps = select_steps(
        db=db,
        worker_id=worker.id,
        count=settings.assignments_per_session,
        target=settings.target_demonstrations_per_task,
        now=now,
        exclude={tutorial.id} if tutorial is not None else set(),
    )
    if not steps:
        raise ConflictError(
            "no task is left for this worker: every (part, instruction) has its target number "
            "of demonstrations or was already done by this worker"
        )
    plan = ([("tutorial", tutorial)] if tutorial is not None else []) + [("task", s) for s in steps]
    objects = {s.manual.object for _, s in plan}
    candidates = seed_candidates(
        db=db,
        folds={o.fold_id for o in objects if o.fold_id is not None},
        object_ids={o.id for o in objects},
    )
    rows = []
    for position, (kind, step) in enumerate(plan):
        obj = step.manual.object
        choice = seed_trajectory_for(
            object_id=obj.id,
            fold=obj.fold_id,
            step_id=step.id,
            part_label=step.part.label,
            candidates=candidates,
            key=f"{worker.id}/{step.id}",
        )
        rows.append(
            models.Assignment(
                worker_id=worker.id,
                step_id=step.id,
                position=position,
                kind=kind,
                status="open",
                expires_at=expires,
                seed_case=choice.case,
                seed_source=None if choice.candidate is None else choice.candidate.source,
                seed_demonstration_id=(
                    None if choice.candidate is None else choice.candidate.demonstration_id
                ),
                seed_trajectory=seed_waypoints(db=db, choice=choice),
            )
        )
    worker_id = worker.id
    session = models.WorkSession(
        worker=worker,
        marketplace=entry.marketplace,
        external_session=entry.external_session,
        study=entry.study,
        submit_to=entry.submit_to,
        status="open",
        completion_code=(
            settings.prolific_completion_code
            if entry.marketplace == "prolific"
            else secrets.token_hex(5).upper()
        ),
        assignments=rows,
    )
    db.add(session)
    try:
        db.commit()
    except IntegrityError:
        # A concurrent request for the same visit (a double click, a reload) won.
        db.rollback()
        worker = db.get(models.Worker, worker_id) or worker
        existing = _open_session(db, worker, entry)
        if existing is not None:
            return existing
        raise ConflictError("this session was created by a concurrent request; retry") from None
    return session


def _renewed(
    db: Session, session: models.WorkSession, *, now: dt.datetime, expires: dt.datetime
) -> models.WorkSession:
    """A resumed session: its open assignments that expired are the worker's again.

    Expiry frees an abandoned assignment's place in the coverage count; a worker who
    comes back (an MTurk assignment reopened hours later) must still be able to finish.
    """
    lapsed = [a for a in session.assignments if a.status == "open" and as_utc(a.expires_at) <= now]
    for assignment in lapsed:
        assignment.expires_at = expires
    if lapsed:
        db.commit()
    return session


def get_session(*, db: Session, worker_id: int, session_id: int) -> models.WorkSession:
    session = db.get(models.WorkSession, session_id)
    if session is None:
        raise NotFoundError(f"no session {session_id}")
    if session.worker_id != worker_id:
        raise ForbiddenError(f"session {session_id} belongs to another worker")
    return session


@dataclass(frozen=True)
class Completion:
    code: str
    redirect_url: str | None
    submit_action: str | None
    submit_fields: dict[str, str]


def complete_session(
    *, db: Session, settings: Settings, worker_id: int, session_id: int
) -> Completion:
    """Close a session whose assignments are all submitted; its code (idempotent)."""
    session = get_session(db=db, worker_id=worker_id, session_id=session_id)
    left = [a for a in session.assignments if a.status != "submitted"]
    if left:
        raise ConflictError(
            f"{len(left)} assignment(s) of session {session_id} are not submitted yet "
            f"(first: {left[0].id})"
        )
    if session.status != "completed":
        session.status = "completed"
        session.completed_at = utcnow()
        db.commit()
    return completion_of(settings=settings, session=session)


def completion_of(*, settings: Settings, session: models.WorkSession) -> Completion:
    if session.marketplace == "prolific":
        url = f"{settings.prolific_completion_url}?{urlencode({'cc': session.completion_code})}"
        return Completion(session.completion_code, url, None, {})
    if session.marketplace == "mturk" and session.submit_to:
        parts = urlsplit(session.submit_to)
        action = f"{parts.scheme}://{parts.netloc}/mturk/externalSubmit"
        fields = {
            "assignmentId": session.external_session or "",
            "completion_code": session.completion_code,
        }
        return Completion(session.completion_code, None, action, fields)
    return Completion(session.completion_code, None, None, {})
