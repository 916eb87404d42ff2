"""The dashboard's read views: folds, objects, scenes, demonstrations (paginated, filtered)."""

from __future__ import annotations

import datetime as dt
from typing import Literal

import numpy as np
from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import NotFoundError
from server.pointcloud import decode_array
from server.services.payloads import waypoints_public


def list_folds(*, db: Session) -> list[schemas.FoldPublic]:
    rows = db.execute(
        select(models.Fold.id, func.count(models.Object.id))
        .outerjoin(models.Object, models.Object.fold_id == models.Fold.id)
        .group_by(models.Fold.id)
        .order_by(models.Fold.id)
    ).all()
    return [schemas.FoldPublic(id=f, objects=n) for f, n in rows]


def _object_public(obj: models.Object) -> schemas.ObjectPublic:
    return schemas.ObjectPublic(
        id=obj.id,
        name=obj.name,
        fold=obj.fold_id,
        kind=obj.kind,
        scene_id=obj.scene_id,
        parts=len(obj.parts),
        manuals=len(obj.manuals),
    )


def list_objects(
    *, db: Session, fold: int | None, skip: int, limit: int
) -> tuple[list[schemas.ObjectPublic], int]:
    query = select(models.Object)
    if fold is not None:
        query = query.where(models.Object.fold_id == fold)
    count = db.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = db.scalars(query.order_by(models.Object.position).offset(skip).limit(limit)).all()
    return [_object_public(o) for o in rows], count


def get_scene(*, db: Session, scene_id: int) -> models.Scene:
    scene = db.get(models.Scene, scene_id)
    if scene is None:
        raise NotFoundError(f"no scene {scene_id}")
    return scene


def scene_detail(
    *, db: Session, blobs: BlobStore, settings: Settings, scene_id: int
) -> schemas.SceneDetail:
    scene = get_scene(db=db, scene_id=scene_id)
    xyz = np.asarray(decode_array(blobs.get(scene.points_hash)), dtype=np.float64)
    names = db.scalars(
        select(models.Object.name)
        .where(models.Object.scene_id == scene_id)
        .order_by(models.Object.position)
    ).all()
    return schemas.SceneDetail(
        id=scene.id,
        n_points=scene.n_points,
        has_colours=scene.colours_hash is not None,
        bounds=[xyz.min(axis=0).tolist(), xyz.max(axis=0).tolist()],
        levels_of_detail=list(settings.scene_lod_points),
        objects=list(names),
    )


def object_detail(*, db: Session, object_id: int) -> schemas.ObjectDetail:
    obj = db.get(models.Object, object_id)
    if obj is None:
        raise NotFoundError(f"no object {object_id}")
    return schemas.ObjectDetail(
        **_object_public(obj).model_dump(),
        part_list=[
            schemas.PartPublic(
                id=p.id,
                name=p.name,
                label=p.label,
                n_points=p.n_points,
                frame=schemas.PartFramePublic(origin=p.frame_origin, rotation=p.frame_rotation),
                joint=p.joint,
            )
            for p in obj.parts
        ],
        manual_list=[
            schemas.ManualDetail(
                id=m.id,
                name=m.name,
                steps=[
                    schemas.ManualStepPublic(part=s.part.name, instruction=s.instruction)
                    for s in m.steps
                ],
            )
            for m in obj.manuals
        ],
    )


def list_demonstrations(
    *,
    db: Session,
    source: Literal["crowd", "expert"],
    fold: int | None = None,
    object_name: str | None = None,
    since: dt.datetime | None = None,
    until: dt.datetime | None = None,
    skip: int = 0,
    limit: int = 100,
) -> tuple[list[schemas.DemonstrationRecord], int]:
    """Demonstrations (tutorial practice left out), oldest first, filtered and paginated."""
    table: type[models.CrowdDemonstration] | type[models.ExpertDemonstration] = (
        models.CrowdDemonstration if source == "crowd" else models.ExpertDemonstration
    )
    query: Select[int] = select(table.id).join(models.Object, table.object_id == models.Object.id)
    if source == "crowd":
        query = query.outerjoin(
            models.Assignment, models.CrowdDemonstration.assignment_id == models.Assignment.id
        ).where(models.Assignment.kind.is_(None) | (models.Assignment.kind != "tutorial"))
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
    records = []
    for demo in demos:
        step = demo.step if demo.names_step else None
        worker = (
            demo.worker.public_name
            if isinstance(demo, models.CrowdDemonstration) and demo.worker is not None
            else getattr(demo, "expert_name", None)
        )
        records.append(
            schemas.DemonstrationRecord(
                id=demo.id,
                source=source,
                uuid=demo.uuid,
                object=demo.object.name,
                fold=demo.object.fold_id,
                part=demo.part.name,
                manual=None if step is None else step.manual.name,
                step=None if step is None else step.position,
                worker=worker,
                created_at=demo.created_at,
                waypoints=waypoints_public(demo.waypoints),
                duration_s=getattr(demo, "duration_s", None),
                edit_count=getattr(demo, "edit_count", None),
            )
        )
    return records, count
