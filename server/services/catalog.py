"""The dashboard's read views: folds, objects, scenes, demonstrations (paginated, filtered)."""

from __future__ import annotations

import datetime as dt
from typing import Any, Literal

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from server import models, schemas
from server.services.folds import crowd_counts, not_practice, pinned_objects
from server.services.payloads import waypoints_public
from server.services.rows import get_row
from server.services.studies import study_filter


def list_folds(*, db: Session) -> list[schemas.FoldPublic]:
    counts = crowd_counts(db=db)
    rows = db.execute(
        select(models.Fold.id, models.Object.id)
        .outerjoin(models.Object, models.Object.fold_id == models.Fold.id)
        .order_by(models.Fold.id)
    ).all()
    objects: dict[int, list[int]] = {}
    for fold, obj in rows:
        objects.setdefault(fold, [])
        if obj is not None:
            objects[fold].append(obj)
    return [
        schemas.FoldPublic(id=f, objects=len(o), demonstrations=sum(counts.get(i, 0) for i in o))
        for f, o in objects.items()
    ]


def _object_public(
    obj: models.Object, counts: dict[int, int], pinned: dict[int, set[int]]
) -> schemas.ObjectPublic:
    return schemas.ObjectPublic(
        id=obj.id,
        name=obj.name,
        fold=obj.fold_id,
        kind=obj.kind,
        scene_id=obj.scene_id,
        parts=len(obj.parts),
        manuals=len(obj.manuals),
        demonstrations=counts.get(obj.id, 0),
        fold_locked=obj.id in pinned,
    )


def object_public(*, db: Session, obj: models.Object) -> schemas.ObjectPublic:
    return _object_public(obj, crowd_counts(db=db), pinned_objects(db=db))


def list_objects(
    *, db: Session, fold: int | None, skip: int, limit: int
) -> tuple[list[schemas.ObjectPublic], int]:
    query = select(models.Object)
    if fold is not None:
        query = query.where(models.Object.fold_id == fold)
    count = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.scalars(query.order_by(models.Object.position).offset(skip).limit(limit)).all()
    counts, pinned = crowd_counts(db=db), pinned_objects(db=db)
    return [_object_public(o, counts, pinned) for o in rows], count


def _per(db: Session, column: Any, *conditions: Any) -> dict[int, int]:
    rows = db.execute(select(column, func.count()).where(*conditions).group_by(column)).all()
    return {int(k): int(n) for k, n in rows if k is not None}


def _add(*counts: dict[int, int]) -> dict[int, int]:
    total: dict[int, int] = {}
    for c in counts:
        for k, n in c.items():
            total[k] = total.get(k, 0) + n
    return total


def get_object(*, db: Session, object_id: int) -> models.Object:
    return get_row(db, models.Object, object_id, "object")


def part_public(part: models.Part, demonstrations: int) -> schemas.PartPublic:
    return schemas.PartPublic(
        id=part.id,
        name=part.name,
        label=part.label,
        n_points=part.n_points,
        frame=schemas.PartFramePublic(origin=part.frame_origin, rotation=part.frame_rotation),
        joint=part.joint,
        supervoxels=part.supervoxels,
        demonstrations=demonstrations,
    )


def manual_detail(
    manual: models.Manual, step_demonstrations: dict[int, int], names: dict[int, str]
) -> schemas.ManualDetail:
    return schemas.ManualDetail(
        id=manual.id,
        name=manual.name,
        version=manual.version,
        retired=manual.retired,
        replaces=None if manual.replaces_id is None else names.get(manual.replaces_id),
        steps=[
            schemas.ManualStepDetail(
                id=s.id,
                position=s.position,
                part_id=s.part_id,
                part=s.part.name,
                instruction=s.instruction,
                demonstrations=step_demonstrations.get(s.id, 0),
            )
            for s in manual.steps
        ],
    )


def step_demonstration_counts(*, db: Session, object_id: int) -> dict[int, int]:
    """Crowd and expert demonstrations per manual step of an object."""
    return _add(
        _per(
            db,
            models.CrowdDemonstration.step_id,
            models.CrowdDemonstration.object_id == object_id,
        ),
        _per(
            db,
            models.ExpertDemonstration.step_id,
            models.ExpertDemonstration.object_id == object_id,
        ),
    )


def object_detail(*, db: Session, object_id: int) -> schemas.ObjectDetail:
    obj = get_object(db=db, object_id=object_id)
    part_counts = _add(
        _per(db, models.CrowdDemonstration.part_id, models.CrowdDemonstration.object_id == obj.id),
        _per(
            db, models.ExpertDemonstration.part_id, models.ExpertDemonstration.object_id == obj.id
        ),
    )
    step_counts = step_demonstration_counts(db=db, object_id=obj.id)
    names = {m.id: m.name for m in obj.manuals}
    return schemas.ObjectDetail(
        **object_public(db=db, obj=obj).model_dump(),
        part_list=[part_public(p, part_counts.get(p.id, 0)) for p in obj.parts],
        manual_list=[manual_detail(m, step_counts, names) for m in obj.manuals],
    )


def list_demonstrations(
    *,
    db: Session,
    source: Literal["crowd", "expert"],
    fold: int | None = None,
    object_name: str | None = None,
    since: dt.datetime | None = None,
    until: dt.datetime | None = None,
    include_rejected: bool = False,
    study_id: int | None = None,
    skip: int = 0,
    limit: int = 100,
) -> tuple[list[schemas.DemonstrationRecord], int]:
    """Demonstrations (tutorial practice left out, rejected ones unless asked), oldest
    first, filtered and paginated, with their instruction, seed and study. ``study_id``:
    the crowd demonstrations submitted in that study's sessions, the expert ones of its
    tasks (see :func:`server.services.studies.study_filter`)."""
    table: type[models.CrowdDemonstration] | type[models.ExpertDemonstration] = (
        models.CrowdDemonstration if source == "crowd" else models.ExpertDemonstration
    )
    query: Select[int] = select(table.id).join(models.Object, table.object_id == models.Object.id)
    if source == "crowd":
        query = query.outerjoin(
            models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id
        ).where(not_practice())
        if not include_rejected:
            query = query.where(models.CrowdDemonstration.review == "accepted")
    if study_id is not None:
        query = query.where(study_filter(db=db, study_id=study_id, source=source))
    if fold is not None:
        query = query.where(models.Object.fold_id == fold)
    if object_name is not None:
        query = query.where(models.Object.name == object_name)
    if since is not None:
        query = query.where(table.created_at >= since)
    if until is not None:
        query = query.where(table.created_at < until)
    count = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    ids = db.scalars(query.order_by(table.id).offset(skip).limit(limit)).all()
    demos: list[models.CrowdDemonstration | models.ExpertDemonstration] = []
    if source == "crowd":
        demos += db.scalars(
            select(models.CrowdDemonstration).where(models.CrowdDemonstration.id.in_(ids))
        ).all()
    else:
        demos += db.scalars(
            select(models.ExpertDemonstration).where(models.ExpertDemonstration.id.in_(ids))
        ).all()
    demos.sort(key=lambda d: d.id)
    seeds = _seed_uuids(db, demos)
    records = []
    for demo in demos:
        step = demo.step if demo.names_step else None
        crowd = demo if isinstance(demo, models.CrowdDemonstration) else None
        assignment = None if crowd is None or crowd.assignment_id is None else crowd.assignment
        if crowd is not None:
            worker = None if crowd.worker is None else crowd.worker.public_name
        else:
            worker = getattr(demo, "expert_name", None)
        records.append(
            schemas.DemonstrationRecord(
                id=demo.id,
                source=source,
                uuid=demo.uuid,
                object_id=demo.object_id,
                object=demo.object.name,
                fold=demo.object.fold_id,
                part=demo.part.name,
                manual=None if step is None else step.manual.name,
                step=None if step is None else step.position,
                instruction=None if demo.step is None else demo.step.instruction,
                worker=worker,
                study=None if assignment is None else _study_name(assignment.session),
                study_id=None if assignment is None else assignment.session.study_id,
                seed=None if assignment is None else _seed_ref(assignment, seeds),
                review=crowd.review if crowd is not None else "accepted",  # type: ignore[arg-type]
                review_reason=None if crowd is None else crowd.review_reason,
                created_at=demo.created_at,
                waypoints=waypoints_public(demo.waypoints),
                duration_s=None if crowd is None else crowd.duration_s,
                edit_count=None if crowd is None else crowd.edit_count,
            )
        )
    return records, count


def _study_name(session: models.WorkSession) -> str | None:
    return session.study if session.study_row is None else session.study_row.name


def _seed_uuids(
    db: Session, demos: list[models.CrowdDemonstration | models.ExpertDemonstration]
) -> dict[tuple[str, int], str]:
    """(source, id) → uuid of the trajectories that seeded ``demos``' assignments."""
    wanted: dict[str, set[int]] = {"crowd": set(), "expert": set()}
    for demo in demos:
        a = demo.assignment if isinstance(demo, models.CrowdDemonstration) else None
        if a is not None and a.seed_source in wanted and a.seed_demonstration_id is not None:
            wanted[a.seed_source].add(a.seed_demonstration_id)
    found: dict[tuple[str, int], str] = {}
    tables: tuple[tuple[str, type[models.CrowdDemonstration | models.ExpertDemonstration]], ...]
    tables = (("crowd", models.CrowdDemonstration), ("expert", models.ExpertDemonstration))
    for source, table in tables:
        if wanted[source]:
            rows = db.execute(select(table.id, table.uuid).where(table.id.in_(wanted[source])))
            found.update({(source, int(i)): u for i, u in rows})
    return found


def _seed_ref(assignment: models.Assignment, uuids: dict[tuple[str, int], str]) -> schemas.SeedRef:
    source, seed_id = assignment.seed_source, assignment.seed_demonstration_id
    return schemas.SeedRef(
        case=assignment.seed_case,  # type: ignore[arg-type]
        source=source,  # type: ignore[arg-type]
        demonstration_id=seed_id,
        trajectory=None if source is None or seed_id is None else uuids.get((source, seed_id)),
    )
