"""Marketplace entry, sessions, assignment selection and completion.

A worker's first session starts with the tutorial; every session then holds up to
``assignments_per_session`` steps that the worker never had (a unique constraint holds
it), below the target of *stored* demonstrations, least loaded first (stored plus
reserved). An open assignment reserves its task only for a short lease that the
editor's activity renews (``renew_lease``); when every slot is reserved a task is
over-assigned rather than refused, so no pattern of reservations (a flood of entries)
leaves a real worker without work. Resuming a session does not renew its leases.

Identity: a worker is a marketplace identity as held by one browser (``Entry.browser``,
the fingerprint of the id in its cookie); the same ids from another browser are
another worker with its own session. A personal invite's code is itself what its
participant holds. An MTurk assignmentId (a Prolific SESSION_ID) belongs to one
workerId (PID) and one HIT (study). An invite's worker has one session per study:
the link reopened (a new tab, the browser closed and opened again: the same cookie)
resumes it, and once completed gives its completion code again.
"""

from __future__ import annotations

import datetime as dt
import secrets
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from urllib.parse import urlencode, urlsplit

from sqlalchemy import Select, func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, selectinload

from server import models
from server.config import Settings
from server.errors import (
    ConflictError,
    FieldError,
    InvalidInputError,
    NotFoundError,
)
from server.security import prolific_completion_code, read_invite
from server.services import studies, study_progress
from server.services.seeding import seed_candidates, seed_trajectory_for, seed_waypoints

MTURK_PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


def as_utc(moment: dt.datetime) -> dt.datetime:
    """SQLite gives naive datetimes back; they were stored as UTC."""
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=dt.UTC)


@dataclass(frozen=True)
class Entry:
    """Who arrives, from where: a marketplace identity, the visit's id, and the browser.

    ``browser``: the fingerprint of the browser's cookie id ("" when the identity is a
    code the worker holds, a personal invite). ``external_session``: the marketplace's
    id of the visit (MTurk assignmentId, Prolific SESSION_ID), which belongs to one
    ``external_worker`` and one ``study`` (MTurk hitId, Prolific STUDY_ID).
    """

    marketplace: str
    external_worker: str
    external_session: str | None
    study: str | None
    submit_to: str | None = None
    browser: str = ""
    #: The invite code (an invite) or the study link's token (MTurk, Prolific), by which
    #: :func:`server.services.studies.entry_study` finds the study and link.
    invite: str | None = None
    link: str | None = None


#: The entry parameter that names a marketplace's visit, for error messages.
VISIT_PARAMETER = {"mturk": ("assignmentId", "workerId", "hitId"),
                   "prolific": ("SESSION_ID", "PROLIFIC_PID", "STUDY_ID")}  # fmt: skip


def invite_entry(*, settings: Settings, invite: str, browser: str, now: dt.datetime) -> Entry:
    """A plain invite: an anonymous worker per browser; a personal invite: its
    participant, whichever browser opens it."""
    decoded = read_invite(settings=settings, code=invite)
    if decoded is None:
        raise InvalidInputError([FieldError(("body", "invite"), "unknown or tampered invite code")])
    if decoded.expires_at <= now:
        raise InvalidInputError(
            [
                FieldError(
                    ("body", "invite"),
                    f"this invite link expired on {decoded.expires_at:%Y-%m-%d %H:%M} UTC; "
                    "ask the study's organisers for a new one",
                )
            ]
        )
    if decoded.participant is not None:
        return Entry(
            "invite", f"{decoded.study}:{decoded.participant}", None, decoded.study, invite=invite
        )
    return Entry(
        "invite", f"{decoded.study}:anonymous", None, decoded.study, browser=browser, invite=invite
    )


def mturk_entry(
    *,
    settings: Settings,
    worker_id: str | None,
    assignment_id: str,
    hit_id: str,
    turk_submit_to: str | None,
    browser: str,
    link: str | None = None,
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
    return Entry("mturk", worker_id, assignment_id, hit_id, submit_to, browser=browser, link=link)


def prolific_entry(
    *, pid: str, study_id: str, session_id: str, browser: str, link: str | None = None
) -> Entry:
    return Entry("prolific", pid, session_id, study_id, browser=browser, link=link)


def _check_visit(db: Session, entry: Entry) -> None:
    """An assignmentId (SESSION_ID) belongs to one workerId (PID) and one HIT (study)."""
    if entry.external_session is None:
        return
    visit, worker_name, study_name = VISIT_PARAMETER.get(entry.marketplace, ("visit", "", ""))
    claims = db.execute(
        select(models.Worker.external_id, models.WorkSession.study)
        .join(models.Worker, models.WorkSession.worker_id == models.Worker.id)
        .where(
            models.WorkSession.marketplace == entry.marketplace,
            models.WorkSession.external_session == entry.external_session,
        )
        .limit(20)
    ).all()
    for external_worker, study in claims:
        if external_worker != entry.external_worker:
            raise ConflictError(
                f"{visit} {entry.external_session!r} belongs to another {worker_name}"
            )
        if study != entry.study:
            raise ConflictError(
                f"{visit} {entry.external_session!r} belongs to another {study_name}"
            )


def _worker_query(entry: Entry) -> Select[models.Worker]:
    return select(models.Worker).where(
        models.Worker.marketplace == entry.marketplace,
        models.Worker.external_id == entry.external_worker,
        models.Worker.browser == entry.browser,
    )


def _worker_for(db: Session, entry: Entry) -> models.Worker:
    """The entry's worker, created if new (in a savepoint: a concurrent twin may win)."""
    worker = db.scalar(_worker_query(entry))
    if worker is not None:
        return worker
    try:
        with db.begin_nested():
            worker = models.Worker(
                marketplace=entry.marketplace,
                external_id=entry.external_worker,
                browser=entry.browser,
                public_name=f"{entry.marketplace}-{secrets.token_hex(6)}",
            )
            db.add(worker)
    except IntegrityError:  # created meanwhile by a concurrent request
        worker = db.scalar(_worker_query(entry))
        assert worker is not None
    return worker


def tutorial_step(*, db: Session, step_id: int | None = None) -> models.ManualStep | None:
    """The tutorial's step: ``step_id`` (a study's choice) while its manual is served,
    else the first step (in dataset order) with an expert demonstration."""
    order = (models.Object.position, models.Manual.position, models.ManualStep.position)
    base = (
        select(models.ManualStep)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .join(models.Object, models.Manual.object_id == models.Object.id)
        .where(models.Manual.retired.is_(False))
    )
    chosen = None if step_id is None else db.scalar(base.where(models.ManualStep.id == step_id))
    if chosen is not None:
        return chosen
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
    targets: Mapping[int, int] | None = None,
    study_id: int | None = None,
) -> list[models.ManualStep]:
    """Up to ``count`` steps for the worker, none it already had: steps below ``target``
    stored demonstrations, least loaded first (stored + reserved, ties by id).

    A study's ``targets`` (step → target) limit the choice to its tasks, counting the
    accepted demonstrations of its own sessions (``study_id``); without, every served
    step counts every stored demonstration.

    Reservations only order the choice: a step whose slots are all reserved is still
    given (over-assigned) when nothing less loaded is left, so reservations alone never
    refuse a worker.
    """
    if targets is not None and study_id is not None:
        demos: dict[int, int] = dict(study_progress.accepted_counts(db=db, study_id=study_id))
    else:
        demos = dict(
            db.execute(  # type: ignore[arg-type]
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
    reserved = reservations(db=db, now=now)
    had = set(
        db.scalars(
            select(models.Assignment.step_id).where(models.Assignment.worker_id == worker_id)
        )
    )
    served = (
        select(models.ManualStep.id)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .where(models.Manual.retired.is_(False))  # a retired manual's steps are not served
    )
    if targets is not None:
        served = served.where(models.ManualStep.id.in_(targets))
    step_ids = db.scalars(served).all()
    wanted = targets or {}
    eligible = [
        i
        for i in step_ids
        if i not in had and i not in exclude and demos.get(i, 0) < wanted.get(i, target)
    ]
    chosen = sorted(eligible, key=lambda i: (demos.get(i, 0) + reserved.get(i, 0), i))[:count]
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


def reservations(*, db: Session, now: dt.datetime) -> dict[int, int]:
    """Per step: open task assignments whose lease has not lapsed."""
    return {
        int(step): int(n)
        for step, n in db.execute(
            select(models.Assignment.step_id, func.count())
            .where(models.Assignment.status == "open", models.Assignment.kind == "task")
            .where(models.Assignment.reserved_until > now)
            .group_by(models.Assignment.step_id)
        ).all()
    }


def _open_session(db: Session, worker: models.Worker, entry: Entry) -> models.WorkSession | None:
    query = select(models.WorkSession).where(models.WorkSession.worker_id == worker.id)
    if entry.external_session is not None:
        return db.scalar(
            query.where(
                models.WorkSession.external_session == entry.external_session,
                models.WorkSession.study == entry.study,
            )
        )
    # An invite's worker has one session per study: reopening the link, in another tab
    # or after the browser was closed, resumes it, with its completion code once done.
    return db.scalar(
        query.where(
            models.WorkSession.external_session.is_(None),
            models.WorkSession.study == entry.study,
        ).order_by(models.WorkSession.id.desc())
    )


def start_session(
    *,
    db: Session,
    settings: Settings,
    entry: Entry,
    admit: Callable[[], None] | None = None,
) -> models.WorkSession:
    """The worker's session for this visit: resumed if it exists, else created. Commits.

    ``admit`` is called before a session is created (not when one is resumed) and may
    refuse by raising (the routes count new sessions per client address). Resuming
    leaves the leases as they are: an abandoned reservation is not renewed by a visit.
    """
    _check_visit(db, entry)
    known = db.scalar(_worker_query(entry))
    existing = None if known is None else _open_session(db, known, entry)
    if existing is not None:
        return existing
    study, link = studies.entry_study(
        db=db,
        study_name=entry.study,
        invite=entry.invite,
        link_token=entry.link,
        kind=entry.marketplace,
    )
    studies.admit(study, link)  # a paused study, a revoked link: no new session
    if study is None and entry.marketplace == "invite" and entry.study is not None:
        study = studies.ensure_study(db=db, name=entry.study, admin=None)  # a signed name
    if admit is not None:
        admit()  # before anything is written
    rules = studies.serving_rules(settings=settings, study=study)
    worker = _worker_for(db, entry)
    now = utcnow()
    reserved_until = now + dt.timedelta(seconds=settings.assignment_lease_s)
    had_tutorial = db.scalar(
        select(func.count())
        .select_from(models.Assignment)
        .where(models.Assignment.worker_id == worker.id, models.Assignment.kind == "tutorial")
    )
    tutorial = None if had_tutorial else tutorial_step(db=db, step_id=rules.tutorial_step_id)
    steps = select_steps(
        db=db,
        worker_id=worker.id,
        count=rules.session_size,
        target=rules.default_target,
        now=now,
        exclude={tutorial.id} if tutorial is not None else set(),
        targets=rules.targets,
        study_id=rules.study_id,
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
                reserved_until=reserved_until,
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
        study_id=None if study is None else study.id,
        link_id=None if link is None else link.id,
        submit_to=entry.submit_to,
        status="open",
        min_demonstrations=rules.min_demonstrations(len(steps)),
        completion_code=(
            (
                studies.completion_code_of(settings=settings, study=study)
                if study is not None
                else prolific_completion_code(settings=settings, study=entry.study or "")
            )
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


def renew_lease(*, db: Session, settings: Settings, assignment: models.Assignment) -> None:
    """The editor is working on ``assignment``: its task stays reserved for another
    lease. Writes only once half the lease has passed (most calls write nothing).
    Commits when it writes."""
    if assignment.status != "open":
        return
    now = utcnow()
    lease = dt.timedelta(seconds=settings.assignment_lease_s)
    if as_utc(assignment.reserved_until) - now < lease / 2:
        assignment.reserved_until = now + lease
        db.commit()


def get_session(*, db: Session, worker_id: int, session_id: int) -> models.WorkSession:
    """The worker's session; another worker's is "not found", exactly like a missing one."""
    session = db.get(models.WorkSession, session_id)
    if session is None or session.worker_id != worker_id:
        raise NotFoundError(f"no session {session_id}")
    return session


@dataclass(frozen=True)
class Completion:
    code: str
    redirect_url: str | None
    submit_action: str | None
    submit_fields: dict[str, str]


@dataclass(frozen=True)
class Terms:
    """How far a session is from its completion: of its ``tasks`` (the tutorial is not
    one), ``submitted`` have a stored demonstration, ``skipped`` were skipped; it needs
    ``needed`` demonstrations, so at most ``tasks - needed`` skips count."""

    tasks: int
    needed: int
    submitted: int
    skipped: int

    @property
    def more_needed(self) -> int:
        return max(0, self.needed - self.submitted)

    @property
    def skips_left(self) -> int:
        return max(0, self.tasks - self.needed - self.skipped)

    def words(self) -> str:
        """The rule and where the session stands, as the worker reads it."""
        return (
            f"this study asks for a demonstration of at least {self.needed} of the "
            f"{self.tasks} tasks ({self.submitted} submitted, {self.skipped} skipped)"
        )


def session_terms(session: models.WorkSession) -> Terms:
    tasks = [a for a in session.assignments if a.kind == "task"]
    return Terms(
        tasks=len(tasks),
        needed=min(len(tasks), session.min_demonstrations or 0),
        submitted=sum(1 for a in tasks if a.status == "submitted"),
        skipped=sum(1 for a in tasks if a.status == "skipped"),
    )


def skip_assignment(*, db: Session, assignment: models.Assignment) -> None:
    """Mark a task skipped (flushed, not committed), or refuse (409, rolled back) a skip
    that would leave its session short of the demonstrations it needs.

    Counted after the change, in the database, under the session's row lock
    (PostgreSQL; SQLite has one writer): two skips at once cannot both pass.
    """
    session_id = assignment.session_id
    db.execute(
        select(models.WorkSession.id).where(models.WorkSession.id == session_id).with_for_update()
    )
    assignment.status = "skipped"
    db.flush()
    counts = dict(
        db.execute(
            select(models.Assignment.status, func.count())
            .where(models.Assignment.session_id == session_id, models.Assignment.kind == "task")
            .group_by(models.Assignment.status)
        ).all()
    )
    tasks = sum(counts.values())
    terms = Terms(
        tasks=tasks,
        needed=min(tasks, assignment.session.min_demonstrations or 0),
        submitted=counts.get("submitted", 0),
        skipped=counts.get("skipped", 0) - 1,
    )
    if terms.skips_left == 0:
        db.rollback()
        raise ConflictError(
            f"this task cannot be skipped: {terms.words()}, so at most "
            f"{terms.tasks - terms.needed} may be skipped. Give it your best try and submit "
            "it; if something is wrong with the task, report the problem as well"
        )


def complete_session(
    *, db: Session, settings: Settings, worker_id: int, session_id: int
) -> Completion:
    """Close a session whose assignments are all submitted or skipped and whose tasks
    have the demonstrations it needs; its code (idempotent). Else 409 saying how many
    more tasks need a demonstration."""
    session = get_session(db=db, worker_id=worker_id, session_id=session_id)
    left = [a for a in session.assignments if a.status == "open"]
    terms = session_terms(session)
    if session.status != "completed" and (left or terms.more_needed):
        more = terms.more_needed
        need = (
            f"{more} more task{'s' if more != 1 else ''} need{'' if more != 1 else 's'} "
            f"a demonstration: {terms.words()}"
            if more
            else ""
        )
        if left:
            still = (
                f"{len(left)} assignment(s) of session {session_id} are not submitted yet "
                f"(first: {left[0].id})"
            )
            raise ConflictError(f"{still}; {need}" if need else still)
        raise ConflictError(f"{need[0].upper()}{need[1:]}")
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
