"""Expert demonstrations recorded on the platform: the editor's expert mode opens a task
(no session, no tutorial) from the crowd consensus τ* or a neutral approach, and its
submission is stored as an :class:`~server.models.ExpertDemonstration` (exported under
``objNNN/expert/``, the gold standard of the quality views and the evaluation).

The same checks as a worker's submission (``demonstrations.validate_waypoints``). A
retry with the same idempotency key and the same waypoints gives the stored one back:
the key makes the uuid (one per admin and key), so the table's unique (object, uuid)
holds it.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server import models, schemas
from server.blobstore import BlobStore
from server.config import Settings
from server.errors import ConflictError
from server.services import audit
from server.services.demonstrations import validate_waypoints
from server.services.payloads import (
    limits_public,
    manual_public,
    part_payload,
    scene_ref,
    waypoints_public,
)
from server.services.quality import QualityCache, task_quality
from server.services.rows import get_row, next_position
from server.services.seeding import DEFAULT_SEED
from server.services.trajectories import trajectory_rows

#: The namespace of expert demonstrations' uuids (uuid5 of "admin id/idempotency key").
EXPERT_NAMESPACE = uuid.UUID("6f1c53a4-8f0e-4b8e-9d8e-2d7b1c0e5a11")


def _served_step(db: Session, step_id: int) -> models.ManualStep:
    return get_row(db, models.ManualStep, step_id, "task (manual step)")


def expert_task(
    *,
    db: Session,
    blobs: BlobStore,
    settings: Settings,
    cache: QualityCache,
    step_id: int,
    start: schemas.ExpertStart,
) -> schemas.ExpertTaskPayload:
    """What the editor's expert mode opens for ``step_id``; ``start`` "consensus" falls
    back to "neutral" when no accepted crowd demonstration exists yet."""
    step = _served_step(db, step_id)
    quality = task_quality(db=db, blobs=blobs, settings=settings, cache=cache, step_id=step_id)
    consensus = next((d for d in quality.demonstrations if d.consensus), None)
    if start == "consensus" and consensus is not None:
        seed = schemas.SeedPublic(
            case="crowd_same_object", source="crowd", waypoints=consensus.waypoints
        )
        started: schemas.ExpertStart = "consensus"
    else:
        seed = schemas.SeedPublic(
            case="default", source=None, waypoints=waypoints_public([list(r) for r in DEFAULT_SEED])
        )
        started = "neutral"
    obj = step.manual.object
    return schemas.ExpertTaskPayload(
        step_id=step.id,
        object_id=obj.id,
        object=obj.name,
        instruction=step.instruction,
        scene_id=obj.scene_id,
        scene=scene_ref(
            settings=settings, scene=obj.scene, url=f"/api/v1/admin/scenes/{obj.scene_id}/scene.ply"
        ),
        part=part_payload(blobs=blobs, settings=settings, part=step.part),
        manual=manual_public(step),
        start=started,
        start_demonstration_id=consensus.id if started == "consensus" and consensus else None,
        seed=seed,
        limits=limits_public(settings),
        experts=quality.experts,
    )


@dataclass(frozen=True)
class Recorded:
    demonstration: models.ExpertDemonstration
    created: bool


def record_expert(
    *,
    db: Session,
    settings: Settings,
    step_id: int,
    body: schemas.ExpertDemonstrationCreate,
    admin: models.Admin,
) -> Recorded:
    """Store the admin's expert demonstration of ``step_id`` (commits, audited), or
    give back the one stored under the same idempotency key."""
    step = _served_step(db, step_id)
    trajectory = validate_waypoints(settings=settings, waypoints=body.waypoints)
    rows = trajectory_rows(trajectory)
    name = uuid.uuid5(EXPERT_NAMESPACE, f"{admin.id}/{body.idempotency_key}").hex
    object_id = step.manual.object_id
    again = _by_uuid(db, object_id, name, rows, body.idempotency_key)
    if again is not None:
        return again
    demo = models.ExpertDemonstration(
        uuid=name,
        object_id=object_id,
        part_id=step.part_id,
        step_id=step.id,
        names_step=True,
        position=next_position(
            db,
            models.ExpertDemonstration.position,
            models.ExpertDemonstration.object_id == object_id,
        ),
        expert_name=admin.username,
        waypoints=rows,
        extra={},
    )
    db.add(demo)
    db.flush()
    audit.record(
        db=db,
        admin=admin,
        action="expert.create",
        target=f"expert_demonstration:{demo.id}",
        after={"step_id": step.id, "uuid": name, "start": body.start, "waypoints": len(rows)},
    )
    try:
        db.commit()
    except IntegrityError:  # a concurrent retry stored it first
        db.rollback()
        again = _by_uuid(db, object_id, name, rows, body.idempotency_key)
        if again is None:
            raise
        return again
    return Recorded(demo, created=True)


def _by_uuid(
    db: Session, object_id: int, name: str, rows: list[list[float]], key: str
) -> Recorded | None:
    demo = db.scalar(
        select(models.ExpertDemonstration).where(
            models.ExpertDemonstration.object_id == object_id,
            models.ExpertDemonstration.uuid == name,
        )
    )
    if demo is None:
        return None
    if demo.waypoints != rows:
        raise ConflictError(
            f"idempotency key {key!r} was already used with other waypoints: the stored "
            "expert demonstration is unchanged; a new one needs a new key"
        )
    return Recorded(demo, created=False)
