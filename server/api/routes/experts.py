from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from server import schemas
from server.api.deps import AdminUser, BlobsDep, QualityCacheDep, RowId, SessionDep, SettingsDep
from server.api.responses import answered_before
from server.services import experts

router = APIRouter(prefix="/admin/expert/tasks", tags=["expert"])


@router.get("/{step_id}")
def read_expert_task(
    step_id: RowId,
    db: SessionDep,
    blobs: BlobsDep,
    settings: SettingsDep,
    cache: QualityCacheDep,
    _admin: AdminUser,
    start: Annotated[schemas.ExpertStart, Query()] = "consensus",
) -> schemas.ExpertTaskPayload:
    """A task for the editor's expert mode (no session, no tutorial), starting from the
    crowd consensus τ* (or a neutral approach: asked for, or no consensus yet)."""
    return experts.expert_task(
        db=db, blobs=blobs, settings=settings, cache=cache, step_id=step_id, start=start
    )


@router.post("/{step_id}/demonstrations", status_code=status.HTTP_201_CREATED)
def record_expert_demonstration(
    step_id: RowId,
    body: schemas.ExpertDemonstrationCreate,
    response: Response,
    db: SessionDep,
    settings: SettingsDep,
    admin: AdminUser,
) -> schemas.ExpertPublic:
    """Store an expert demonstration of the task (exported under ``objNNN/expert/``);
    a retry with the same idempotency key and waypoints answers 200 with the same one."""
    recorded = experts.record_expert(
        db=db, settings=settings, step_id=step_id, body=body, admin=admin
    )
    answered_before(response, created=recorded.created)
    demo = recorded.demonstration
    return schemas.ExpertPublic(
        id=demo.id,
        uuid=demo.uuid,
        expert=demo.expert_name,
        waypoints=experts.waypoints_public(demo.waypoints),
    )
