"""Studies: which tasks a study collects and how many demonstrations of each, its session
size and tutorial, its entry links (plain invite, MTurk ExternalQuestion, Prolific), pause
and resume, and its progress.

Entry (``server.services.sessions``) asks :func:`entry_study` which study a visit counts
for, :func:`admit` whether it may open a new session, and :func:`serving_rules` what to
serve. A study without tasks serves every task with the platform's target: the studies
that sessions named before studies were rows (migration 0007), and those that invites
name without a study set up (``robobarista invite NAME`` creates one).

The target counts the *accepted* demonstrations submitted in the study's own sessions
(tutorial practice left out): rejecting one reopens its place.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import math
import secrets
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from sqlalchemy import ColumnElement, Select, select, union
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server import models, schemas
from server.config import Settings
from server.errors import (
    ConflictError,
    FieldError,
    ForbiddenError,
    InvalidInputError,
    NotFoundError,
)
from server.security import prolific_completion_code
from server.services import audit
from server.services.invites import IssuedInvite, issue_invite
from server.services.rows import get_row

ACTIVE, PAUSED = "active", "paused"
#: Prolific's URL parameters as its study set-up writes them (it fills them in per visit).
PROLIFIC_PARAMETERS = (
    "PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}"
)


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


def _as_utc(moment: dt.datetime) -> dt.datetime:
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=dt.UTC)


def code_hash(code: str) -> str:
    return hashlib.sha256(code.encode()).hexdigest()


def get_study(*, db: Session, study_id: int) -> models.Study:
    return get_row(db, models.Study, study_id, "study")


def study_by_name(*, db: Session, name: str) -> models.Study | None:
    return db.scalar(select(models.Study).where(models.Study.name == name))


def ensure_study(*, db: Session, name: str, admin: models.Admin | None) -> models.Study:
    """The study ``name``, made without tasks (every task) if new; not committed.

    An owner's invite records it in the audit log; the first entry through a signed
    invite of a study that has no row yet (``robobarista invite NAME``) makes it
    silently (``admin`` None: no admin wrote it). Safe against a concurrent twin.
    """
    study = study_by_name(db=db, name=name)
    if study is not None:
        return study
    try:
        with db.begin_nested():
            study = models.Study(
                name=name, status=ACTIVE, created_by=None if admin is None else admin.id
            )
            db.add(study)
    except IntegrityError:  # made meanwhile by a concurrent request
        found = study_by_name(db=db, name=name)
        assert found is not None
        return found
    if admin is not None:
        audit.record(
            db=db, admin=admin, action="study.create", target=f"study:{study.id}",
            after={"name": name, "tasks": []},
        )  # fmt: skip
    return study


def create_invite(
    *,
    db: Session,
    settings: Settings,
    actor: models.Admin | None,
    study: str,
    participant: str | None = None,
    expires_in_days: float | None = None,
) -> IssuedInvite:
    """An invite code of ``study`` (personal when ``participant`` is given), the study
    made if new; recorded in the audit log (commits)."""
    issued = issue_invite(
        settings=settings, study=study, participant=participant, expires_in_days=expires_in_days
    )
    row = ensure_study(db=db, name=issued.study, admin=actor)
    audit.record(
        db=db,
        admin=actor,
        action="invite.create",
        target=f"study:{issued.study}",
        after={
            "study_id": row.id,
            "participant": issued.participant,
            "expires_at": issued.expires_at.isoformat(),
        },
    )
    db.commit()
    return issued


# -- writing -------------------------------------------------------------------------------------
def _served_steps(db: Session, ids: Iterable[int]) -> dict[int, models.ManualStep]:
    return {
        s.id: s
        for s in db.scalars(
            select(models.ManualStep)
            .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
            .where(models.ManualStep.id.in_(set(ids)), models.Manual.retired.is_(False))
        )
    }


def _check_tasks(
    db: Session, tasks: Sequence[schemas.StudyTaskIn], tutorial_step_id: int | None
) -> None:
    served = _served_steps(db, [t.step_id for t in tasks] + [tutorial_step_id or 0])
    errors: list[FieldError] = []
    seen: set[int] = set()
    for i, task in enumerate(tasks):
        if task.step_id not in served:
            errors.append(
                FieldError(
                    ("body", "tasks", i, "step_id"),
                    f"no served task {task.step_id} (a manual step of a current manual)",
                )
            )
        elif task.step_id in seen:
            errors.append(FieldError(("body", "tasks", i, "step_id"), "listed twice"))
        elif task.step_id == tutorial_step_id:
            errors.append(
                FieldError(
                    ("body", "tasks", i, "step_id"),
                    "is the study's tutorial: the tutorial is practice, not one of its tasks",
                )
            )
        seen.add(task.step_id)
    if tutorial_step_id is not None and tutorial_step_id not in served:
        errors.append(
            FieldError(("body", "tutorial_step_id"), f"no served task {tutorial_step_id}")
        )
    if errors:
        raise InvalidInputError(errors)


def _set_tasks(study: models.Study, tasks: Sequence[schemas.StudyTaskIn]) -> None:
    old = {t.step_id: t for t in study.tasks}
    study.tasks = [_task_row(old.get(t.step_id), t, position) for position, t in enumerate(tasks)]


def _task_row(
    row: models.StudyTask | None, task: schemas.StudyTaskIn, position: int
) -> models.StudyTask:
    row = row or models.StudyTask(step_id=task.step_id)
    row.position, row.target = position, task.target
    return row


def _snapshot(study: models.Study) -> dict[str, object]:
    return {
        "name": study.name,
        "title": study.title,
        "status": study.status,
        "tasks": [[t.step_id, t.target] for t in study.tasks],
        "target_per_task": study.target_per_task,
        "session_size": study.session_size,
        "tutorial_step_id": study.tutorial_step_id,
        "completion_code": study.completion_code is not None,
        "min_demonstrated_share": study.min_demonstrated_share,
    }


def create_study(
    *, db: Session, body: schemas.StudyCreate, admin: models.Admin | None
) -> models.Study:
    """A new study with its tasks (commits); 409 if the name is taken."""
    if study_by_name(db=db, name=body.name) is not None:
        raise ConflictError(f"a study named {body.name!r} exists already")
    _check_tasks(db, body.tasks, body.tutorial_step_id)
    study = models.Study(
        name=body.name,
        title=body.title,
        status=ACTIVE,
        session_size=body.session_size,
        target_per_task=body.target_per_task,
        tutorial_step_id=body.tutorial_step_id,
        completion_code=body.completion_code,
        min_demonstrated_share=body.min_demonstrated_share,
        created_by=None if admin is None else admin.id,
    )
    _set_tasks(study, body.tasks)
    db.add(study)
    db.flush()
    audit.record(
        db=db, admin=admin, action="study.create", target=f"study:{study.id}",
        after=_snapshot(study),
    )  # fmt: skip
    db.commit()
    return study


def update_study(
    *, db: Session, study_id: int, body: schemas.StudyUpdate, admin: models.Admin | None
) -> models.Study:
    """Change what is given (commits). Tasks may change while sessions run: a removed
    task is no longer served; its demonstrations stay."""
    study = get_study(db=db, study_id=study_id)
    given = body.model_fields_set
    before = _snapshot(study)
    tutorial = body.tutorial_step_id if "tutorial_step_id" in given else study.tutorial_step_id
    tasks = (
        body.tasks
        if body.tasks is not None
        else [schemas.StudyTaskIn(step_id=t.step_id, target=t.target) for t in study.tasks]
    )
    if "tasks" in given and body.tasks is None:
        raise InvalidInputError([FieldError(("body", "tasks"), "a study needs its tasks")])
    _check_tasks(db, tasks, tutorial)
    if body.tasks is not None:
        _set_tasks(study, body.tasks)
    if "title" in given:
        study.title = body.title or ""
    for name in (
        "target_per_task",
        "session_size",
        "tutorial_step_id",
        "completion_code",
        "min_demonstrated_share",
    ):
        if name in given:
            setattr(study, name, getattr(body, name))
    audit.record(
        db=db, admin=admin, action="study.update", target=f"study:{study.id}",
        before=before, after=_snapshot(study),
    )  # fmt: skip
    db.commit()
    return study


def set_status(
    *, db: Session, study_id: int, status: schemas.StudyStatus, admin: models.Admin | None
) -> models.Study:
    """Pause (no new sessions through its links) or resume (commits)."""
    study = get_study(db=db, study_id=study_id)
    if study.status != status:
        before = study.status
        study.status = status
        audit.record(
            db=db, admin=admin, action="study.pause" if status == PAUSED else "study.resume",
            target=f"study:{study.id}", before={"status": before}, after={"status": status},
        )  # fmt: skip
        db.commit()
    return study


def create_link(
    *,
    db: Session,
    settings: Settings,
    study_id: int,
    body: schemas.StudyLinkCreate,
    admin: models.Admin | None,
) -> models.StudyLink:
    """A new entry link (commits). Invite links carry a signed, expiring invite code."""
    study = get_study(db=db, study_id=study_id)
    if body.kind != "invite" and body.expires_in_days is not None:
        raise InvalidInputError(
            [
                FieldError(
                    ("body", "expires_in_days"),
                    "only invite links expire (a marketplace ends its HIT or study itself)",
                )
            ]
        )
    link = models.StudyLink(
        study=study,
        kind=body.kind,
        label=body.label,
        token=secrets.token_urlsafe(12),
        created_by=None if admin is None else admin.id,
    )
    if body.kind == "invite":
        issued = issue_invite(
            settings=settings,
            study=study.name,
            expires_in_days=body.expires_in_days,
            link=link.token,
        )
        link.code, link.code_hash, link.expires_at = (
            issued.code,
            code_hash(issued.code),
            issued.expires_at,
        )
    db.add(link)
    db.flush()
    audit.record(
        db=db, admin=admin, action="study.link.create", target=f"study:{study.id}",
        after={"link": link.id, "kind": link.kind, "label": link.label},
    )  # fmt: skip
    db.commit()
    return link


def revoke_link(
    *, db: Session, study_id: int, link_id: int, admin: models.Admin | None
) -> models.StudyLink:
    """The link opens no new session from now on (commits; it stays listed, revoked)."""
    link = db.get(models.StudyLink, link_id)
    if link is None or link.study_id != study_id:
        raise NotFoundError(f"no link {link_id} of study {study_id}")
    if link.revoked_at is None:
        link.revoked_at = utcnow()
        audit.record(
            db=db, admin=admin, action="study.link.revoke", target=f"study:{study_id}",
            before={"link": link.id, "revoked": False}, after={"link": link.id, "revoked": True},
        )  # fmt: skip
        db.commit()
    return link


# -- data out ------------------------------------------------------------------------------------
def study_steps(*, db: Session, study_id: int) -> Select[tuple[int]]:
    """The steps of a study (a query): its tasks and every step its sessions were given
    as tasks (all a study without a task list served). 404 for no such study."""
    get_study(db=db, study_id=study_id)
    given = (
        select(models.Assignment.step_id)
        .join(models.WorkSession, models.Assignment.session_id == models.WorkSession.id)
        .where(models.WorkSession.study_id == study_id, models.Assignment.kind == "task")
    )
    listed = select(models.StudyTask.step_id).where(models.StudyTask.study_id == study_id)
    return select(union(given, listed).subquery().c.step_id)


def study_filter(
    *, db: Session, study_id: int, source: Literal["crowd", "expert"]
) -> ColumnElement[bool]:
    """A condition on demonstrations: crowd ones submitted in the study's sessions, expert
    ones of its steps (:func:`study_steps`). 404 for no such study."""
    steps = study_steps(db=db, study_id=study_id)
    if source == "expert":
        return models.ExpertDemonstration.step_id.in_(steps)
    submitted = (
        select(models.Assignment.id)
        .join(models.WorkSession, models.Assignment.session_id == models.WorkSession.id)
        .where(models.WorkSession.study_id == study_id)
    )
    return models.CrowdDemonstration.assignment_id.in_(submitted)


# -- entry ---------------------------------------------------------------------------------------
def entry_study(
    *, db: Session, study_name: str | None, invite: str | None, link_token: str | None, kind: str
) -> tuple[models.Study | None, models.StudyLink | None]:
    """The study (and link) a visit counts for: the link it came through, else the study
    its invite or marketplace names, if that is a study row."""
    link = None
    if link_token is not None:
        link = db.scalar(select(models.StudyLink).where(models.StudyLink.token == link_token))
        if link is None or link.kind != kind:
            raise InvalidInputError(
                [FieldError(("body", "link"), "no such study link: open the link exactly as given")]
            )
        return link.study, link
    if invite is not None:
        link = db.scalar(
            select(models.StudyLink).where(models.StudyLink.code_hash == code_hash(invite))
        )
        if link is not None:
            return link.study, link
    return (None if study_name is None else study_by_name(db=db, name=study_name)), None


def admit(study: models.Study | None, link: models.StudyLink | None) -> None:
    """Refuse a new session when the study is paused or the link revoked (403)."""
    if link is not None and link.revoked_at is not None:
        raise ForbiddenError(
            "this study link was withdrawn by the study's organisers: it opens no new session"
        )
    if study is not None and study.status == PAUSED:
        raise ForbiddenError(
            f"the study {study.title or study.name!r} is paused: it takes no new participants "
            "right now; try again later or ask its organisers"
        )


@dataclass(frozen=True)
class ServingRules:
    """What a new session of a study gets: ``targets`` per task (None: every task, with
    ``default_target``, counted over all sessions as before studies), the session size,
    the tutorial's step (None: the platform's default), and the share of its tasks that
    need a stored demonstration before it completes."""

    study_id: int | None
    session_size: int
    default_target: int
    targets: dict[int, int] | None
    tutorial_step_id: int | None
    min_demonstrated_share: float

    def min_demonstrations(self, tasks: int) -> int:
        """Demonstrations a session of ``tasks`` tasks needs: the share, rounded up."""
        return min(tasks, math.ceil(self.min_demonstrated_share * tasks - SHARE_ROUNDING))


#: Absorbs the binary error of a share times a count (0.7 × 10 is 7.000000000000001).
SHARE_ROUNDING = 1e-9


def serving_rules(*, settings: Settings, study: models.Study | None) -> ServingRules:
    share = settings.completion_min_demonstrated_share
    if study is None:
        return ServingRules(
            None, settings.assignments_per_session, settings.target_demonstrations_per_task,
            None, None, share,
        )  # fmt: skip
    default = study.target_per_task or settings.target_demonstrations_per_task
    targets = {t.step_id: t.target or default for t in study.tasks} if study.tasks else None
    return ServingRules(
        study.id,
        study.session_size or settings.assignments_per_session,
        default,
        targets,
        study.tutorial_step_id,
        share if study.min_demonstrated_share is None else study.min_demonstrated_share,
    )


def completion_code_of(*, settings: Settings, study: models.Study) -> str:
    return study.completion_code or prolific_completion_code(settings=settings, study=study.name)
