"""A study as the dashboard reads it: its links, its tasks against their targets (the
accepted demonstrations of its own sessions), the list, the detail page and progress
per task, fold and day. What a study *is* and how it changes: :mod:`.studies`."""

from __future__ import annotations

import datetime as dt
import statistics
from collections import defaultdict
from collections.abc import Sequence
from urllib.parse import urlencode

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from server import models, schemas
from server.config import Settings
from server.services.studies import (
    PROLIFIC_PARAMETERS,
    _as_utc,
    completion_code_of,
    get_study,
    serving_rules,
    utcnow,
)


def link_url(link: models.StudyLink) -> str:
    if link.kind == "invite":
        return f"/?{urlencode({'invite': link.code or ''})}"
    if link.kind == "prolific":
        return f"/?{urlencode({'link': link.token})}&{PROLIFIC_PARAMETERS}"
    return f"/?{urlencode({'link': link.token})}"


def link_public(
    *, db: Session, settings: Settings, link: models.StudyLink
) -> schemas.StudyLinkPublic:
    """One link as the dashboard lists it."""
    sessions = db.scalar(
        select(func.count())
        .select_from(models.WorkSession)
        .where(models.WorkSession.link_id == link.id)
    )
    return _link_public(settings, link, int(sessions or 0), utcnow())


def _link_public(
    settings: Settings, link: models.StudyLink, sessions: int, now: dt.datetime
) -> schemas.StudyLinkPublic:
    expired = link.expires_at is not None and _as_utc(link.expires_at) <= now
    code = completion_code_of(settings=settings, study=link.study)
    prolific = link.kind == "prolific"
    return schemas.StudyLinkPublic(
        id=link.id,
        kind=link.kind,  # type: ignore[arg-type]
        label=link.label,
        url=link_url(link),
        active=link.revoked_at is None and not expired,
        created_at=link.created_at,
        expires_at=link.expires_at,
        revoked_at=link.revoked_at,
        sessions=sessions,
        completion_code=code if prolific else None,
        completion_url=(
            f"{settings.prolific_completion_url}?{urlencode({'cc': code})}" if prolific else None
        ),
    )


def _study_demos(
    db: Session, study_ids: Sequence[int]
) -> list[tuple[int, int, str, float | None, dt.datetime]]:
    """(study, step, review, duration, created) of the crowd demonstrations submitted in
    the studies' sessions (task assignments only)."""
    rows = db.execute(
        select(
            models.WorkSession.study_id,
            models.CrowdDemonstration.step_id,
            models.CrowdDemonstration.review,
            models.CrowdDemonstration.duration_s,
            models.CrowdDemonstration.created_at,
        )
        .join(models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id)
        .join(models.WorkSession, models.Assignment.session_id == models.WorkSession.id)
        .where(models.WorkSession.study_id.in_(study_ids), models.Assignment.kind == "task")
    ).all()
    return [(int(a or 0), int(b or 0), c, d, e) for a, b, c, d, e in rows]


def accepted_counts(*, db: Session, study_id: int) -> dict[int, int]:
    """Accepted demonstrations per step submitted in the study's sessions."""
    counts: dict[int, int] = defaultdict(int)
    for _, step, review, _, _ in _study_demos(db, [study_id]):
        if review == "accepted":
            counts[step] += 1
    return counts


def _sessions(
    db: Session, study_ids: Sequence[int]
) -> list[tuple[int, dt.datetime, dt.datetime | None, int | None]]:
    rows = db.execute(
        select(
            models.WorkSession.study_id,
            models.WorkSession.created_at,
            models.WorkSession.completed_at,
            models.WorkSession.link_id,
        ).where(models.WorkSession.study_id.in_(study_ids))
    ).all()
    return [(int(s or 0), c, d, link) for s, c, d, link in rows]


def _task_rows(
    db: Session, settings: Settings, study: models.Study
) -> list[tuple[models.ManualStep, int]]:
    """(step, target) of the study's tasks (every served step for a study without)."""
    rules = serving_rules(settings=settings, study=study)
    query = (
        select(models.ManualStep)
        .join(models.Manual, models.ManualStep.manual_id == models.Manual.id)
        .join(models.Object, models.Manual.object_id == models.Object.id)
        .options(
            selectinload(models.ManualStep.part),
            selectinload(models.ManualStep.manual).selectinload(models.Manual.object),
        )
    )
    if rules.targets is None:
        steps = db.scalars(
            query.where(models.Manual.retired.is_(False)).order_by(
                models.Object.position, models.Manual.position, models.ManualStep.position
            )
        ).all()
        return [(s, rules.default_target) for s in steps]
    by_id = {s.id: s for s in db.scalars(query.where(models.ManualStep.id.in_(rules.targets)))}
    return [(by_id[t.step_id], rules.targets[t.step_id]) for t in study.tasks]


def _tasks_public(
    db: Session, settings: Settings, study: models.Study, now: dt.datetime
) -> list[schemas.StudyTaskPublic]:
    accepted: dict[int, int] = defaultdict(int)
    rejected: dict[int, int] = defaultdict(int)
    for _, step, review, _, _ in _study_demos(db, [study.id]):
        (accepted if review == "accepted" else rejected)[step] += 1
    open_ = dict(
        db.execute(
            select(models.Assignment.step_id, func.count())
            .join(models.WorkSession, models.Assignment.session_id == models.WorkSession.id)
            .where(
                models.WorkSession.study_id == study.id,
                models.Assignment.status == "open",
                models.Assignment.kind == "task",
                models.Assignment.reserved_until > now,
            )
            .group_by(models.Assignment.step_id)
        ).all()
    )
    return [
        schemas.StudyTaskPublic(
            step_id=step.id,
            object_id=step.manual.object.id,
            object=step.manual.object.name,
            manual=step.manual.name,
            step=step.position,
            part=step.part.name,
            part_label=step.part.label,
            instruction=step.instruction,
            fold=step.manual.object.fold_id,
            target=target,
            demonstrations=accepted.get(step.id, 0),
            rejected=rejected.get(step.id, 0),
            open_assignments=int(open_.get(step.id, 0)),
        )
        for step, target in _task_rows(db, settings, study)
    ]


def _study_public(
    settings: Settings,
    study: models.Study,
    tasks: Sequence[schemas.StudyTaskPublic] | None,
    demonstrations: int,
    started: int,
    completed: int,
) -> dict[str, object]:
    rules = serving_rules(settings=settings, study=study)
    return {
        "id": study.id,
        "name": study.name,
        "title": study.title,
        "status": study.status,
        "every_task": rules.targets is None,
        "tasks": len(tasks) if tasks is not None else len(study.tasks),
        "session_size": rules.session_size,
        "target_per_task": rules.default_target,
        "tutorial_step_id": study.tutorial_step_id,
        "tutorial": None if study.tutorial_step is None else study.tutorial_step.instruction,
        "completion_code": completion_code_of(settings=settings, study=study),
        "min_demonstrated_share": rules.min_demonstrated_share,
        "min_demonstrations": rules.min_demonstrations(rules.session_size),
        "demonstrations": demonstrations,
        "target": (
            sum(t.target for t in tasks)
            if tasks is not None
            else sum((rules.targets or {}).values())
        ),
        "sessions_started": started,
        "sessions_completed": completed,
        "created_at": study.created_at,
    }


def list_studies(*, db: Session, settings: Settings) -> list[schemas.StudyPublic]:
    """Every study, newest first, with its counts (a study without tasks: its target is
    the platform's per task, shown on its page)."""
    studies = db.scalars(
        select(models.Study)
        .options(selectinload(models.Study.tasks), selectinload(models.Study.tutorial_step))
        .order_by(models.Study.id.desc())
    ).all()
    ids = [s.id for s in studies]
    demos: dict[int, int] = defaultdict(int)
    for study_id, _, review, _, _ in _study_demos(db, ids):
        demos[study_id] += review == "accepted"
    started: dict[int, int] = defaultdict(int)
    completed: dict[int, int] = defaultdict(int)
    for study_id, _, done, _ in _sessions(db, ids):
        started[study_id] += 1
        completed[study_id] += done is not None
    return [
        schemas.StudyPublic.model_validate(
            _study_public(settings, s, None, demos[s.id], started[s.id], completed[s.id])
        )
        for s in studies
    ]


def study_detail(*, db: Session, settings: Settings, study_id: int) -> schemas.StudyDetail:
    study = get_study(db=db, study_id=study_id)
    now = utcnow()
    tasks = _tasks_public(db, settings, study, now)
    sessions = _sessions(db, [study.id])
    per_link: dict[int, int] = defaultdict(int)
    for _, _, _, link_id in sessions:
        if link_id is not None:
            per_link[link_id] += 1
    fields = _study_public(
        settings,
        study,
        tasks,
        sum(t.demonstrations for t in tasks),
        len(sessions),
        sum(1 for s in sessions if s[2] is not None),
    )
    links = [_link_public(settings, link, per_link[link.id], now) for link in study.links]
    return schemas.StudyDetail.model_validate({**fields, "task_list": tasks, "links": links})


def study_progress(*, db: Session, settings: Settings, study_id: int) -> schemas.StudyProgress:
    """Per task against target, per fold, per day (UTC); sessions; median time."""
    study = get_study(db=db, study_id=study_id)
    tasks = _tasks_public(db, settings, study, utcnow())
    folds: dict[int | None, list[int]] = defaultdict(lambda: [0, 0, 0])
    for t in tasks:
        entry = folds[t.fold]
        entry[0] += 1
        entry[1] += t.demonstrations
        entry[2] += t.target
    days: dict[dt.date, list[int]] = defaultdict(lambda: [0, 0, 0])
    durations = []
    for _, _, review, duration, created in _study_demos(db, [study.id]):
        if review == "accepted":
            days[_as_utc(created).date()][0] += 1
            if duration is not None:
                durations.append(duration)
    sessions = _sessions(db, [study.id])
    for _, created, completed, _ in sessions:
        days[_as_utc(created).date()][1] += 1
        if completed is not None:
            days[_as_utc(completed).date()][2] += 1
    return schemas.StudyProgress(
        study_id=study.id,
        demonstrations=sum(t.demonstrations for t in tasks),
        target=sum(t.target for t in tasks),
        sessions_started=len(sessions),
        sessions_completed=sum(1 for s in sessions if s[2] is not None),
        median_duration_s=statistics.median(durations) if durations else None,
        tasks=tasks,
        folds=[
            schemas.FoldProgress(fold=f, tasks=n, demonstrations=d, target=t)
            for f, (n, d, t) in sorted(folds.items(), key=lambda kv: (kv[0] is None, kv[0] or 0))
        ],
        days=[
            schemas.DayProgress(day=d, demonstrations=a, sessions_started=b, sessions_completed=c)
            for d, (a, b, c) in sorted(days.items())
        ],
    )
